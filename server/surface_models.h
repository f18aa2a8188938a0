// The surface (colour+depth) model of every site: the site's own, trained from its
// operators' surface labels, else the default one, read from the default surface model file
// (digmap-train-default writes it at build time). Thread-safe after Init.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "core/grid/layer.h"
#include "core/io/dem_reader.h"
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
  // Reads the default model from `file`. Call before serving. NOT_FOUND / INVALID_ARGUMENT
  // for a missing or unreadable file.
  [[nodiscard]] absl::Status Init(const std::string& file);
  // The default model (FAILED_PRECONDITION before Init).
  [[nodiscard]] absl::StatusOr<ActiveSurfaceModel> Default() const;
  // Stores `model` as the site's; later Get calls return it.
  [[nodiscard]] absl::StatusOr<ActiveSurfaceModel> SetSiteModel(
      std::int64_t site_id, surface::ColourDepthClassifier model, const std::string& description);

  // The surface classes of an orthophoto on the site grid (pipeline::ClassifySurface with
  // the flight's heights above ground) by the site's model. A corrupt stored site model
  // does not stop uploads: the default classifies until the site's model is trained again
  // (logged; GetSurfaceModelInfo reports the corruption). The one place uploads and
  // re-classifications classify orthophotos.
  [[nodiscard]] absl::StatusOr<Layer> Classify(std::int64_t site_id,
                                               const io::OrthophotoRaster& ortho,
                                               const Layer& height_above_ground);

 private:
  Store& store_;
  absl::StatusOr<ActiveSurfaceModel> default_ =
      absl::FailedPreconditionError("the default surface model is not loaded");
};

}  // namespace digmap::server
