// ModelProvider.
#include "server/model_provider.h"

#include <spdlog/spdlog.h>

#include <chrono>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/pipeline/training.h"

namespace digmap::server {
namespace {

absl::StatusOr<ActiveModel> Decode(ModelRecord record) {
  const std::string bytes(record.bytes.begin(), record.bytes.end());
  DIGMAP_ASSIGN_OR_RETURN(auto model, pipeline::PerceptionModel::FromBytes(bytes));
  record.bytes.clear();
  return ActiveModel{std::make_shared<const pipeline::PerceptionModel>(std::move(model)),
                     std::move(record)};
}

}  // namespace

absl::Status ModelProvider::Init(const std::string& default_model_file) {
  auto stored = store_.LoadActiveModel(0);
  if (stored.ok() && stored->site_id == 0) {
    auto active = Decode(std::move(*stored));
    if (active.ok()) {
      std::lock_guard lock(mu_);
      active_[0] = std::move(*active);
      spdlog::info("default model {} loaded from the store", active_[0].record.id);
      return absl::OkStatus();
    }
    // A model from an older build (feature version): train a new default.
    spdlog::warn("stored default model unusable ({}); training a new one",
                 active.status().ToString());
  } else if (!stored.ok() && !absl::IsNotFound(stored.status())) {
    return stored.status();
  }
  const auto t0 = std::chrono::steady_clock::now();
  absl::StatusOr<pipeline::PerceptionModel> trained;
  std::string description = "default model trained on the simulated site (SimConfig::Default)";
  if (!default_model_file.empty()) {
    trained = pipeline::PerceptionModel::LoadFile(default_model_file);
    if (!trained.ok()) {
      return absl::Status(trained.status().code(),
                          absl::StrCat("default model file '", default_model_file,
                                       "': ", trained.status().message()));
    }
    description += " (from " + default_model_file + ")";
  } else {
    spdlog::info("training the default model on the simulated site (first start)...");
    trained = pipeline::TrainDefaultModel();
    if (!trained.ok()) return trained.status();
  }
  pipeline::PerceptionModel model = std::move(*trained);
  DIGMAP_ASSIGN_OR_RETURN(const std::string bytes, model.ToBytes());
  ModelRecord rec;
  rec.site_id = 0;
  rec.description = description;
  rec.bytes.assign(bytes.begin(), bytes.end());
  DIGMAP_ASSIGN_OR_RETURN(rec, store_.SaveModel(std::move(rec)));
  rec.bytes.clear();
  spdlog::info("default model {} ready in {:.1f} s", rec.id,
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  std::lock_guard lock(mu_);
  active_[0] = {std::make_shared<const pipeline::PerceptionModel>(std::move(model)), rec};
  return absl::OkStatus();
}

absl::StatusOr<ActiveModel> ModelProvider::Get(std::int64_t site_id) {
  {
    std::lock_guard lock(mu_);
    if (auto it = active_.find(site_id); it != active_.end()) return it->second;
  }
  auto stored = store_.LoadActiveModel(site_id);
  std::lock_guard lock(mu_);
  if (stored.ok() && stored->site_id == site_id) {
    DIGMAP_ASSIGN_OR_RETURN(auto active, Decode(std::move(*stored)));
    active_[site_id] = active;
    return active;
  }
  auto it = active_.find(0);
  if (it == active_.end()) return absl::FailedPreconditionError("no default model loaded");
  return it->second;
}

absl::StatusOr<ActiveModel> ModelProvider::SetSiteModel(std::int64_t site_id,
                                                        const pipeline::PerceptionModel& model,
                                                        const std::string& description) {
  DIGMAP_ASSIGN_OR_RETURN(const std::string bytes, model.ToBytes());
  ModelRecord rec;
  rec.site_id = site_id;
  rec.description = description;
  rec.bytes.assign(bytes.begin(), bytes.end());
  DIGMAP_ASSIGN_OR_RETURN(rec, store_.SaveModel(std::move(rec)));
  rec.bytes.clear();
  ActiveModel active{std::make_shared<const pipeline::PerceptionModel>(model), rec};
  std::lock_guard lock(mu_);
  active_[site_id] = active;
  return active;
}

}  // namespace digmap::server
