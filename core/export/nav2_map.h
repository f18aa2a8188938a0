// nav2 map_server exports: occupancy maps and costmap-filter masks as YAML + PGM (P5).
//
// Format (nav2_map_server map_io, loadMapYaml / loadMapFromFile, negate 0):
//  - the YAML names `image` (relative to the YAML's folder), `mode` (trinary | scale),
//    `resolution` [m/pixel], `origin` [x, y, yaw]: the pose of the lower-left corner of the
//    lower-left (south-west) pixel, `negate`, `occupied_thresh`, `free_thresh`;
//  - the image is 8-bit grey, rows top to bottom: image row 0 is the northern edge (the
//    site's raster order), so no flip; map_server puts image row y into OccupancyGrid row
//    height - 1 - y;
//  - a pixel x in [0, 255] reads as occ = 1 - x / 255. trinary: occ > occupied_thresh ->
//    100, occ < free_thresh -> 0, otherwise -1 (unknown). scale: the same two ends and
//    rint(100 (occ - free_thresh) / (occupied_thresh - free_thresh)) between; PGM has no
//    alpha, so scale mode has no unknown cells.
//
// Encodings chosen here:
//  - trinary maps (costmap occupancy, keepout mask): occupied 0 (black), free 254, unknown
//    205, as nav2's map_saver writes them, with free_thresh 0.1 and occupied_thresh 0.65:
//    205 reads as occ 0.196, between the thresholds, so unknown stays unknown (map_saver's
//    default free_thresh 0.25 would read 205 back as free).
//  - scale maps (speed mask): free_thresh 0, occupied_thresh 1, pixel
//    round(255 (100 - v) / 100) for a value v in [0, 100]; map_server reads back exactly v
//    (the rounding error of 0.2 per step stays below rint's 0.5).
//  - coordinates: origin in the site CRS [m] (e.g. x ~ 4e5, y ~ 4e6 in UTM), or relative to
//    Nav2MapOptions::frame_origin when the robot's map frame sits elsewhere.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/object_class.h"
#include "core/export/window.h"
#include "core/fuse/semantic_regions.h"
#include "core/grid/layer.h"
#include "core/grid/site_grid.h"
#include "core/plan/costmap.h"

namespace digmap::exporting {

// nav_msgs/OccupancyGrid values on the site grid: -1 unknown, 0 free .. 100 occupied;
// row-major, row 0 north (unlike the ROS message, whose row 0 is south).
struct OccupancyMap {
  SiteGrid grid;
  std::vector<std::int8_t> data;  // grid.rows x grid.cols

  [[nodiscard]] std::int8_t at(CellIndex c) const {
    return data[static_cast<std::size_t>(grid.LinearIndex(c))];
  }
};

inline constexpr std::int8_t kOccupancyUnknown = -1;
inline constexpr std::int8_t kOccupancyFree = 0;
inline constexpr std::int8_t kOccupancyOccupied = 100;

enum class Nav2Mode { kTrinary, kScale };

struct Nav2MapOptions {
  Nav2Mode mode = Nav2Mode::kTrinary;
  double occupied_thresh = 0.65;  // (free_thresh, 1]
  double free_thresh = 0.1;       // [0, occupied_thresh)
  // World point [m] (site CRS) that is (0, 0) of the robot's map frame; nullopt: the YAML
  // origin is in site coordinates.
  std::optional<WorldPoint> frame_origin;
  std::optional<CellWindow> window;  // only these cells; nullopt = the whole map

  // INVALID_ARGUMENT naming the first bad field. Scale mode needs occupied_thresh -
  // free_thresh >= 0.4 so that every value 0..100 survives the 8-bit pixel.
  [[nodiscard]] absl::Status Validate() const;
};

// The YAML text and the PGM bytes of one map.
struct Nav2MapFiles {
  std::string yaml;
  std::vector<std::uint8_t> pgm;
};

// Encodes `map` (its window) as nav2 map_server files; the YAML's image is `image_name`
// (a file name next to the YAML, e.g. "site_map.pgm"). INVALID_ARGUMENT for bad options, a
// data size that differs from the grid, a value outside [-1, 100], or an unknown (-1) cell
// in scale mode.
[[nodiscard]] absl::StatusOr<Nav2MapFiles> EncodeNav2Map(const OccupancyMap& map,
                                                         const std::string& image_name,
                                                         const Nav2MapOptions& options = {});

// EncodeNav2Map written to `yaml_path` and, next to it, the PGM named after it
// ("dir/site.yaml" -> "dir/site.pgm"). INTERNAL on I/O failure.
[[nodiscard]] absl::Status WriteNav2Map(const OccupancyMap& map, const std::string& yaml_path,
                                        const Nav2MapOptions& options = {});

// Occupancy from a planning costmap: 100 on obstacle cells (an object or too-steep ground
// of the flight; with `inflated`, every lethal cell, i.e. also within the vehicle's
// inflation radius), 0 elsewhere, -1 where `known` is given and NaN (no LiDAR data, e.g.
// the DEM's mean layer). nav2's own inflation layer inflates a static map, so the default
// exports the obstacles themselves. INVALID_ARGUMENT when `known` differs from the grid.
[[nodiscard]] absl::StatusOr<OccupancyMap> OccupancyFromCostmap(const plan::Costmap& costmap,
                                                                const Layer* known = nullptr,
                                                                bool inflated = false);

// How a semantic map becomes nav2 costmap-filter masks. F(cell) = max over classes of
// class_weights[c] x F_c(cell), F_c the fused potential of class c in [0, 1].
struct FilterMaskParams {
  std::array<float, kNumObjectClasses> class_weights = {1, 1, 1, 1, 1, 1, 0};  // noise: 0
  float keepout_threshold = 0.5f;                         // keepout where F >= this, (0, 1]
  float speed_threshold = fuse::kDefaultRegionThreshold;  // speed-limited where F >= this
  double max_speed_percent = 60.0;  // limit at F = speed_threshold [% of max speed]
  double min_speed_percent = 20.0;  // limit at F = 1 [%], in [1, max_speed_percent]

  [[nodiscard]] absl::Status Validate() const;
};

// Keepout mask (nav2 KeepoutFilter, filter type 0): 100 (occupied: the robot stays out)
// where F >= keepout_threshold, 0 elsewhere. Write it in trinary mode.
[[nodiscard]] absl::StatusOr<OccupancyMap> KeepoutMask(const fuse::SemanticMap& semantic,
                                                       const FilterMaskParams& params = {});

// Speed mask (nav2 SpeedFilter, filter type 1 = percent of the maximum speed, base 0,
// multiplier 1, so a mask value is the limit in percent): 0 (no limit) where
// F < speed_threshold, else rint(max - (max - min) (F - threshold) / (1 - threshold))
// percent, in [1, 100]. Write it with Nav2MaskOptions(kSpeedPercent) (scale mode).
[[nodiscard]] absl::StatusOr<OccupancyMap> SpeedMask(const fuse::SemanticMap& semantic,
                                                     const FilterMaskParams& params = {});

enum class Nav2Mask { kKeepout, kSpeedPercent };

// The map options a mask is written with: trinary (0.65 / 0.1) for keepout, scale (1 / 0)
// for speed.
[[nodiscard]] Nav2MapOptions Nav2MaskOptions(Nav2Mask mask);

// Parameters of nav2's costmap_filter_info_server for a mask, as a ROS 2 params YAML:
// type (0 keepout, 1 speed in percent), filter_info_topic, mask_topic, base 0.0,
// multiplier 1.0.
[[nodiscard]] std::string CostmapFilterInfoParams(Nav2Mask mask, std::string_view mask_topic,
                                                  std::string_view filter_info_topic);

}  // namespace digmap::exporting
