// The surface (colour+depth) model of every site: the site's own, trained from its
// operators' surface labels, else the default one, trained on the simulator on first use.
// Thread-safe.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>

#include "absl/status/statusor.h"
#include "core/surface/colour_depth.h"
#include "server/store/store.h"

namespace digmap::server {

struct ActiveSurfaceModel {
  std::shared_ptr<const surface::ColourDepthClassifier> model;
  bool site_model = false;
  std::string description;
};

class SurfaceModels {
 public:
  explicit SurfaceModels(Store& store) : store_(store) {}

  // The site's newest stored model (read from the store on every call: uploads and info
  // calls are rare next to its size), else the default. DATA_LOSS for a corrupt stored one.
  [[nodiscard]] absl::StatusOr<ActiveSurfaceModel> Get(std::int64_t site_id);
  // The default model (trained on the simulator on the first call, ~0.2 s, then kept).
  [[nodiscard]] absl::StatusOr<ActiveSurfaceModel> Default();
  // Stores `model` as the site's; later Get calls return it.
  [[nodiscard]] absl::StatusOr<ActiveSurfaceModel> SetSiteModel(
      std::int64_t site_id, surface::ColourDepthClassifier model, const std::string& description);

 private:
  Store& store_;
  std::once_flag default_once_;
  absl::StatusOr<ActiveSurfaceModel> default_ = absl::UnavailableError("not trained yet");
};

}  // namespace digmap::server
