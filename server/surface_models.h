// The surface (colour+depth) model of every site: the site's own, trained from its
// operators' surface labels, else the default one, read from the default surface model file
// (digmap-train-default writes it at build time). Thread-safe after Init.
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
  // Reads the default model from `file`. Call before serving. NOT_FOUND / INVALID_ARGUMENT
  // for a missing or unreadable file.
  [[nodiscard]] absl::Status Init(const std::string& file);
  // The default model (FAILED_PRECONDITION before Init).
  [[nodiscard]] absl::StatusOr<ActiveSurfaceModel> Default() const;
  // Stores `model` as the site's; later Get calls return it.
  [[nodiscard]] absl::StatusOr<ActiveSurfaceModel> SetSiteModel(
      std::int64_t site_id, surface::ColourDepthClassifier model, const std::string& description);

 private:
  Store& store_;
  absl::StatusOr<ActiveSurfaceModel> default_ =
      absl::FailedPreconditionError("the default surface model is not loaded");
};

}  // namespace digmap::server
