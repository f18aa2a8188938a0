// The active perception model of every site: the site's own (trained from its labels) or the
// default one, read from the default model file (digmap-train-default writes it at build
// time) and recorded in the store. Thread-safe.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "core/pipeline/perception.h"
#include "server/store/store.h"

namespace digmap::server {

struct ActiveModel {
  std::shared_ptr<const pipeline::PerceptionModel> model;
  ModelRecord record;  // bytes cleared
};

class ModelProvider {
 public:
  explicit ModelProvider(Store& store) : store_(store) {}

  // Loads the default model from `default_model_file`; stores it as a new default record
  // when its bytes differ from the stored default. Call before serving. Errors of the file
  // (NOT_FOUND, DATA_LOSS, FAILED_PRECONDITION for another feature version) and the store.
  [[nodiscard]] absl::Status Init(const std::string& default_model_file);

  // The model uploads of `site_id` are classified with.
  [[nodiscard]] absl::StatusOr<ActiveModel> Get(std::int64_t site_id);

  // Stores `model` as the site's model and makes it active.
  [[nodiscard]] absl::StatusOr<ActiveModel> SetSiteModel(std::int64_t site_id,
                                                         const pipeline::PerceptionModel& model,
                                                         const std::string& description);

 private:
  Store& store_;
  std::mutex mu_;
  std::map<std::int64_t, ActiveModel> active_ ABSL_GUARDED_BY(mu_);  // by site; 0 = default
};

}  // namespace digmap::server
