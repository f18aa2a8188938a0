// ModelProvider.
#include "server/model_provider.h"

#include <spdlog/spdlog.h>

#include <algorithm>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "core/common/status_macros.h"
#include "server/sync.h"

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

std::string EncodeModelEvaluation(const pipeline::ClassCounts& counts) {
  std::string out;
  for (int k = 0; k < kNumObjectClasses; ++k) {
    absl::StrAppend(&out, k == 0 ? "" : " ", counts.tp[k], " ", counts.fp[k], " ", counts.fn[k]);
  }
  return out;
}

std::optional<pipeline::ClassCounts> DecodeModelEvaluation(const std::string& text) {
  const std::vector<std::string> parts = absl::StrSplit(text, ' ', absl::SkipEmpty());
  if (parts.size() != 3 * kNumObjectClasses) return std::nullopt;
  pipeline::ClassCounts counts;
  for (int k = 0; k < kNumObjectClasses; ++k) {
    if (!absl::SimpleAtoi(parts[3 * k], &counts.tp[k]) ||
        !absl::SimpleAtoi(parts[3 * k + 1], &counts.fp[k]) ||
        !absl::SimpleAtoi(parts[3 * k + 2], &counts.fn[k])) {
      return std::nullopt;
    }
  }
  return counts;
}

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
    MutexLock lock(&mu_);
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
  MutexLock lock(&mu_);
  active_[0] = {std::make_shared<const pipeline::PerceptionModel>(std::move(model)), rec};
  return absl::OkStatus();
}

absl::StatusOr<ActiveModel> ModelProvider::Get(std::int64_t site_id) {
  {
    MutexLock lock(&mu_);
    if (auto it = active_.find(site_id); it != active_.end()) return it->second;
  }
  auto stored = store_.LoadActiveModel(site_id);
  MutexLock lock(&mu_);
  auto def = active_.find(0);
  // The site's own model, or a global one it activated (an older default: a roll back);
  // the default in use is shared, not decoded again.
  if (stored.ok() && (stored->site_id == site_id ||
                      (def != active_.end() && stored->id != def->second.record.id))) {
    DIGMAP_ASSIGN_OR_RETURN(auto active, Decode(std::move(*stored)));
    active_[site_id] = active;
    return active;
  }
  if (def == active_.end()) return absl::FailedPreconditionError("no default model loaded");
  return def->second;
}

void ModelProvider::Cache(std::int64_t site_id, const ActiveModel& active) {
  MutexLock lock(&mu_);
  active_[site_id] = active;
}

absl::StatusOr<ActiveModel> ModelProvider::Activate(std::int64_t site_id,
                                                    std::int64_t model_id) {
  DIGMAP_ASSIGN_OR_RETURN(ModelRecord record, store_.GetModel(model_id));
  if (record.site_id != 0 && record.site_id != site_id) {
    return absl::InvalidArgumentError(
        absl::StrCat("model ", model_id, " belongs to site ", record.site_id, ", not site ",
                     site_id, " (export it and import it there)"));
  }
  DIGMAP_ASSIGN_OR_RETURN(ActiveModel active, Decode(std::move(record)));
  DIGMAP_RETURN_IF_ERROR(store_.SetActiveModel(site_id, model_id));
  Cache(site_id, active);
  return active;
}

absl::StatusOr<ActiveModel> ModelProvider::Import(std::int64_t site_id, const std::string& bytes,
                                                  const std::string& description) {
  if (bytes.empty()) return absl::InvalidArgumentError("the model file is empty");
  if (bytes.size() > kMaxModelBytes) {
    return absl::InvalidArgumentError(absl::StrCat("the model file has ", bytes.size(),
                                                   " bytes, more than the limit of ",
                                                   kMaxModelBytes));
  }
  auto model = pipeline::PerceptionModel::FromBytes(bytes);
  if (!model.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("not a model this build can use: ", model.status().message()));
  }
  // A forest that parses may still be unusable (a tree of another shape): one prediction
  // here, so that a bad file fails its import, not a later upload.
  try {
    const classify::FeatureVector zeros{};
    (void)model->forest.Predict(zeros);
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("the model does not predict: ", e.what()));
  }
  DIGMAP_ASSIGN_OR_RETURN(const std::string canonical, model->ToBytes());
  ModelRecord rec;
  rec.site_id = site_id;
  rec.description = description;
  rec.bytes.assign(canonical.begin(), canonical.end());
  DIGMAP_ASSIGN_OR_RETURN(rec, store_.SaveModel(std::move(rec)));
  rec.bytes.clear();
  DIGMAP_RETURN_IF_ERROR(store_.SetActiveModel(site_id, rec.id));
  ActiveModel active{std::make_shared<const pipeline::PerceptionModel>(*std::move(model)), rec};
  Cache(site_id, active);
  return active;
}

absl::StatusOr<ActiveModel> ModelProvider::SetSiteModel(std::int64_t site_id,
                                                        const pipeline::PerceptionModel& model,
                                                        const std::string& description,
                                                        const pipeline::ClassCounts* evaluation) {
  DIGMAP_ASSIGN_OR_RETURN(const std::string bytes, model.ToBytes());
  ModelRecord rec;
  rec.site_id = site_id;
  rec.description = description;
  rec.bytes.assign(bytes.begin(), bytes.end());
  if (evaluation) rec.evaluation = EncodeModelEvaluation(*evaluation);
  DIGMAP_ASSIGN_OR_RETURN(rec, store_.SaveModel(std::move(rec)));
  rec.bytes.clear();
  DIGMAP_RETURN_IF_ERROR(store_.SetActiveModel(site_id, rec.id));
  ActiveModel active{std::make_shared<const pipeline::PerceptionModel>(model), rec};
  Cache(site_id, active);
  return active;
}

void ModelProvider::Forget(std::int64_t site_id) {
  if (site_id == 0) return;  // the default
  MutexLock lock(&mu_);
  active_.erase(site_id);
}

}  // namespace digmap::server
