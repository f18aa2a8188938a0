// Surface classes of orthophoto cells: the default colour+depth model and classification
// of an uploaded orthophoto with the flight's heights above ground.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/grid/layer.h"
#include "core/sim/site_simulator.h"
#include "core/surface/colour_depth.h"

namespace digmap::pipeline {

// Surface class names by index: sim::Surface's values ("soil", "road", "vegetation",
// "building", "vehicle", "material", "sediment", "other").
[[nodiscard]] const std::vector<std::string>& SurfaceClassNames();
inline constexpr int kRoadSurface = static_cast<int>(sim::Surface::kRoad);
inline constexpr int kBuildingSurface = static_cast<int>(sim::Surface::kBuilding);

// The simulated site the default surface model learns from: the default site with
// orthophotos, 4 days.
[[nodiscard]] sim::SimConfig DefaultSurfaceSimConfig();

// Trains a colour+depth model on every day of `config` (which must render orthophotos),
// with heights above the true ground. Deterministic; ~0.5 s on the default config.
[[nodiscard]] absl::StatusOr<surface::ColourDepthClassifier> TrainDefaultSurfaceModel(
    const sim::SimConfig& config = DefaultSurfaceSimConfig(),
    const surface::ColourDepthParams& params = {});

// Surface class per cell (as float; NaN where undefined or not covered) of an orthophoto
// (rows x cols x 3 bytes, `covered` rows x cols) given the heights above ground.
[[nodiscard]] absl::StatusOr<Layer> ClassifySurface(const surface::ColourDepthClassifier& model,
                                                    std::span<const std::uint8_t> rgb,
                                                    std::span<const std::uint8_t> covered,
                                                    const Layer& height_above_ground);

}  // namespace digmap::pipeline
