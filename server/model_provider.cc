// ModelProvider.
#include "server/model_provider.h"

#include <spdlog/spdlog.h>

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"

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
  if (default_model_file.empty()) {
    return absl::InvalidArgumentError("no default model file given");
  }
  DIGMAP_ASSIGN_OR_RETURN(pipeline::PerceptionModel model,
                          pipeline::PerceptionModel::LoadFile(default_model_file));
  DIGMAP_ASSIGN_OR_RETURN(const std::string bytes, model.ToBytes());
  // The file is the default; the store keeps the one in use so that detections name it. A
  // file with other bytes than the stored default (a new build) becomes the new default.
  auto stored = store_.LoadActiveModel(0);
  if (!stored.ok() && !absl::IsNotFound(stored.status())) return stored.status();
  if (stored.ok() && stored->site_id == 0 &&
      std::equal(stored->bytes.begin(), stored->bytes.end(), bytes.begin(), bytes.end())) {
    ModelRecord rec = std::move(*stored);
    rec.bytes.clear();
    spdlog::info("default model {} ({}) as stored", rec.id, default_model_file);
    std::lock_guard lock(mu_);
    active_[0] = {std::make_shared<const pipeline::PerceptionModel>(std::move(model)), rec};
    return absl::OkStatus();
  }
  ModelRecord rec;
  rec.site_id = 0;
  rec.description = absl::StrCat("default model (", default_model_file, ")");
  rec.bytes.assign(bytes.begin(), bytes.end());
  DIGMAP_ASSIGN_OR_RETURN(rec, store_.SaveModel(std::move(rec)));
  rec.bytes.clear();
  spdlog::info("default model {} stored from {}", rec.id, default_model_file);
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
