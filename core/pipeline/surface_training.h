// Surface classes of orthophoto cells: classification of an uploaded orthophoto with the
// flight's heights above ground (the default model is trained in clients/simdata).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/grid/layer.h"
#include "core/common/surface_class.h"
#include "core/surface/colour_depth.h"

namespace digmap::pipeline {

// Surface class names by index: SurfaceClass's values ("soil", "road", "vegetation",
// "building", "vehicle", "material", "sediment", "other").
[[nodiscard]] const std::vector<std::string>& SurfaceClassNames();
inline constexpr int kRoadSurface = ToIndex(SurfaceClass::kRoad);
inline constexpr int kBuildingSurface = ToIndex(SurfaceClass::kBuilding);

// Surface class per cell (as float; NaN where undefined or not covered) of an orthophoto
// (rows x cols x 3 bytes, `covered` rows x cols) given the heights above ground.
[[nodiscard]] absl::StatusOr<Layer> ClassifySurface(const surface::ColourDepthClassifier& model,
                                                    std::span<const std::uint8_t> rgb,
                                                    std::span<const std::uint8_t> covered,
                                                    const Layer& height_above_ground);

}  // namespace digmap::pipeline
