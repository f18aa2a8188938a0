// Site and default surface models.
#include "server/surface_models.h"

#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "spdlog/spdlog.h"

namespace digmap::server {

absl::Status SurfaceModels::Init(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open '", file, "'"));
  std::stringstream bytes;
  bytes << in.rdbuf();
  auto model = surface::ColourDepthClassifier::Deserialize(bytes.str());
  if (!model.ok()) {
    return absl::Status(model.status().code(),
                        absl::StrCat("'", file, "': ", model.status().message()));
  }
  default_ = ActiveSurfaceModel{
      std::make_shared<const surface::ColourDepthClassifier>(std::move(*model)), false,
      absl::StrCat("default (", file, ")")};
  spdlog::info("default surface model read from {}", file);
  return absl::OkStatus();
}

absl::StatusOr<ActiveSurfaceModel> SurfaceModels::Default() const { return default_; }

absl::StatusOr<ActiveSurfaceModel> SurfaceModels::Get(std::int64_t site_id) {
  DIGMAP_ASSIGN_OR_RETURN(auto stored, store_.LoadSurfaceModel(site_id));
  if (!stored) return Default();
  auto model = surface::ColourDepthClassifier::Deserialize(
      std::string_view(reinterpret_cast<const char*>(stored->bytes.data()), stored->bytes.size()));
  if (!model.ok()) {
    return absl::DataLossError(absl::StrCat("stored surface model ", stored->id, " of site ",
                                            site_id, ": ", model.status().message()));
  }
  return ActiveSurfaceModel{
      std::make_shared<const surface::ColourDepthClassifier>(std::move(*model)), true,
      stored->description};
}

absl::StatusOr<ActiveSurfaceModel> SurfaceModels::SetSiteModel(std::int64_t site_id,
                                                               surface::ColourDepthClassifier model,
                                                               const std::string& description) {
  const std::string bytes = model.Serialize();
  ModelRecord rec;
  rec.site_id = site_id;
  rec.description = description;
  rec.bytes.assign(bytes.begin(), bytes.end());
  DIGMAP_RETURN_IF_ERROR(store_.SaveSurfaceModel(std::move(rec)).status());
  return ActiveSurfaceModel{
      std::make_shared<const surface::ColourDepthClassifier>(std::move(model)), true, description};
}

}  // namespace digmap::server
