// Point-cloud export of DEMs: PLY (ASCII or binary) and LAS 1.2 (formats 0 and 1), by hand.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "core/grid/layer.h"
#include "core/grid/raster.h"

namespace digmap::exporting {

// Points in world coordinates (float64 x, y; float32 z), optional colour and label.
struct PointCloud {
  std::string crs;                  // copied into the files (PLY comment, LAS GeoKey VLR)
  std::vector<double> x, y;         // [m]
  std::vector<float> z;             // [m]
  std::vector<std::uint8_t> rgb;    // empty or 3 bytes per point
  std::vector<std::uint8_t> label;  // empty or one per point: ObjectClass index, 255 = none

  [[nodiscard]] std::size_t size() const { return x.size(); }
};

// One point per height value, as in the paper: 3 points (max, min, mean) for a cell with
// three distinct values, one point otherwise (NaN cells give none). Points lie inside their
// cell, jittered deterministically by `seed` (at most 0.4 cell from the centre), so
// rasterizing them back reproduces the max and min layers exactly. `labels` (NaN = none)
// and `rgb` (rows x cols x 3) are optional (nullptr / empty).
[[nodiscard]] PointCloud PointCloudFromDem(const LayeredRaster& dem, const Layer* labels,
                                           const std::vector<std::uint8_t>& rgb,
                                           std::uint64_t seed = 1);

enum class PlyFormat { kAscii, kBinaryLittleEndian };

// PLY with vertex properties double x, double y, float z [, uchar red green blue]
// [, uchar label]; the CRS in a "comment crs ..." line. INTERNAL on I/O failure.
[[nodiscard]] absl::Status WritePly(const PointCloud& cloud, const std::string& path,
                                    PlyFormat format = PlyFormat::kBinaryLittleEndian);

struct LasOptions {
  int point_format = 1;   // 0 (20 bytes) or 1 (28 bytes, with GPS time)
  double scale = 0.001;   // [m] per integer step, all axes
  double gps_time = 0.0;  // [s], written into every point of format 1
  int year = 2026;        // file creation date
  int day_of_year = 1;
  [[nodiscard]] absl::Status Validate() const;
};

// LAS 1.2, uncompressed. Offsets are the floor of the minimum coordinates (to 1 m);
// classification 2 (ground) for unlabelled points and 1 for object points; the user-data
// byte holds label + 1 (0 = ground). An "EPSG:n" CRS goes into a GeoKeyDirectory VLR.
// INVALID_ARGUMENT when a coordinate does not fit the int32 range at `scale`.
[[nodiscard]] absl::Status WriteLas(const PointCloud& cloud, const std::string& path,
                                    const LasOptions& options = {});

}  // namespace digmap::exporting
