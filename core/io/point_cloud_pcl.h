// Internal to core/io: the one translation unit that includes PCL.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/io/point_cloud.h"

namespace digmap::io::internal {

// Loads x/y/z of a PCD or PLY file as float64 (fields of type float32 or float64).
[[nodiscard]] absl::StatusOr<std::vector<Point3d>> LoadPclPoints(const std::string& path,
                                                                 PointCloudFormat format,
                                                                 std::int64_t max_points);

}  // namespace digmap::io::internal
