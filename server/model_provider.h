// The active perception model of every site: the site's own (trained from its labels) or the
// default one, read from the default model file (digmap-train-default writes it at build
// time) and recorded in the store. Thread-safe.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "core/pipeline/evaluation.h"
#include "core/pipeline/perception.h"
#include "server/store/store.h"

namespace digmap::server {

struct ActiveModel {
  std::shared_ptr<const pipeline::PerceptionModel> model;
  ModelRecord record;  // bytes cleared
};

// Imported model files larger than this are refused before they are parsed (the default
// model is about 4 MB; a site model of 100 trees on a few thousand samples is smaller).
inline constexpr std::size_t kMaxModelBytes = std::size_t{64} << 20;

// A training's held-out counts as ModelRecord::evaluation stores them ("tp fp fn" per class,
// in class index order) and back; nullopt for an empty or unreadable text.
[[nodiscard]] std::string EncodeModelEvaluation(const pipeline::ClassCounts& counts);
[[nodiscard]] std::optional<pipeline::ClassCounts> DecodeModelEvaluation(const std::string& text);

class ModelProvider {
 public:
  explicit ModelProvider(Store& store) : store_(store) {}

  // Loads the default model from `default_model_file`; stores it as a new default record
  // when its bytes differ from the stored default. Call before serving. Errors of the file
  // (NOT_FOUND, DATA_LOSS, FAILED_PRECONDITION for another feature version) and the store.
  [[nodiscard]] absl::Status Init(const std::string& default_model_file);

  // The model uploads of `site_id` are classified with.
  [[nodiscard]] absl::StatusOr<ActiveModel> Get(std::int64_t site_id);

  // Stores `model` as the site's model (with the counts of its evaluation, when given) and
  // makes it active: Store::SetActiveModel, which also marks the site's stored detections
  // for re-classification.
  [[nodiscard]] absl::StatusOr<ActiveModel> SetSiteModel(
      std::int64_t site_id, const pipeline::PerceptionModel& model,
      const std::string& description, const pipeline::ClassCounts* evaluation = nullptr);

  // Makes a stored model -- one of the site's own versions or a global (default) one -- the
  // site's active model (activate, roll back). NOT_FOUND for an unknown model;
  // INVALID_ARGUMENT for a model of another site (export and import it instead);
  // FAILED_PRECONDITION / DATA_LOSS for bytes this build cannot load.
  [[nodiscard]] absl::StatusOr<ActiveModel> Activate(std::int64_t site_id,
                                                     std::int64_t model_id);

  // Validates a model file's bytes (kMaxModelBytes, PerceptionModel::FromBytes, one
  // prediction) and stores them as a new model of the site, active. INVALID_ARGUMENT for
  // bytes that are no model this build can use (naming why).
  [[nodiscard]] absl::StatusOr<ActiveModel> Import(std::int64_t site_id,
                                                   const std::string& bytes,
                                                   const std::string& description);

  // Drops what is cached for `site_id` (its site was deleted).
  void Forget(std::int64_t site_id);

 private:
  // Caches `active` as the site's model.
  void Cache(std::int64_t site_id, const ActiveModel& active) ABSL_LOCKS_EXCLUDED(mu_);

  Store& store_;
  absl::Mutex mu_;
  std::map<std::int64_t, ActiveModel> active_ ABSL_GUARDED_BY(mu_);  // by site; 0 = default
};

}  // namespace digmap::server
