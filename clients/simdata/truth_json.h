// Text exports of the simulator's ground truth: site and day JSON, drive CSV.
#pragma once

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "core/sim/site_simulator.h"

namespace digmap::exporting {

// site.json: {"format": "digmap-sim-site/1", "config": {...}, "grid": {crs, origin_x,
// origin_y, cell_size, rows, cols, geotransform}, "entrance": {x, y, yaw}, "dates": [...],
// "change_day": k, "road_width": w, "roads": [[[x, y], ...], ...], "areas": [{class,
// first_day, last_day (null = open), polygon: [[x, y], ...]}], "landmarks": [{index,
// category, x, y}], "class_height_ranges": {class: [min, max]}}. World coordinates [m].
[[nodiscard]] std::string SiteJson(const sim::SimConfig& config, const sim::SiteTruth& site);

// day_XX_truth.json: {"format": "digmap-sim-day/1", "day", "date", "objects": [{id, class,
// kind, in_usual_area, height, box: {cx, cy, length, width, yaw}, footprint: [[x, y], ...],
// num_cells, cells_rle: [[row, first_col, last_col], ...]}]} (cells as row runs).
[[nodiscard]] std::string DayTruthJson(const sim::DayTruth& truth, const std::string& date);

// drive.csv with a header line: step, x, y, yaw, odom_forward, odom_left, odom_yaw,
// left_landmark, left_category, left_distance, right_landmark, right_category,
// right_distance (landmark -1 and empty category when none).
[[nodiscard]] std::string DriveCsv(const std::vector<sim::DriveStep>& steps,
                                   const std::vector<sim::Landmark>& landmarks);

// Writes `content` to `path` (truncating). INTERNAL on failure.
[[nodiscard]] absl::Status WriteTextFile(const std::string& path, const std::string& content);

}  // namespace digmap::exporting
