// Site and default surface models.
#include "server/surface_models.h"

#include <chrono>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/pipeline/surface_training.h"
#include "spdlog/spdlog.h"

namespace digmap::server {

absl::StatusOr<ActiveSurfaceModel> SurfaceModels::Default() {
  std::call_once(default_once_, [&] {
    const auto t0 = std::chrono::steady_clock::now();
    auto trained = pipeline::TrainDefaultSurfaceModel();
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    spdlog::info("default surface model trained on the simulator in {:.2f} s: {}", secs,
                 trained.ok() ? "ok" : trained.status().ToString());
    if (!trained.ok()) {
      default_ = trained.status();
      return;
    }
    default_ = ActiveSurfaceModel{
        std::make_shared<const surface::ColourDepthClassifier>(std::move(*trained)), false,
        "default: trained on the simulated site's orthophotos"};
  });
  return default_;
}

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
