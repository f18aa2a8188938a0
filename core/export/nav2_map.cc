// nav2 map_server YAML + PGM encoding, and the maps and masks it is fed.
#include "core/export/nav2_map.h"

#include <algorithm>
#include <cmath>
#include <fstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace digmap::exporting {
namespace {

// The 8-bit pixel of an occupancy value (see the header's encodings).
std::uint8_t Pixel(std::int8_t v, const Nav2MapOptions& o) {
  if (o.mode == Nav2Mode::kTrinary) {
    // As nav2's map_saver: thresholds in percent, unknown grey.
    const int free_pct = static_cast<int>(std::rint(o.free_thresh * 100.0));
    const int occ_pct = static_cast<int>(std::rint(o.occupied_thresh * 100.0));
    if (v < 0) return 205;
    if (v <= free_pct) return 254;
    if (v >= occ_pct) return 0;
    return 205;
  }
  const double occ = o.free_thresh + (o.occupied_thresh - o.free_thresh) * v / 100.0;
  return static_cast<std::uint8_t>(std::lround(255.0 * (1.0 - occ)));
}

// Fixed-point decimals (to the micrometre), never an exponent, for YAML readers.
std::string Num(double v) { return absl::StrFormat("%.6f", v); }

// Potential F of the weighted classes at every cell (row-major).
std::vector<float> WeightedPotential(const fuse::SemanticMap& semantic, const FilterMaskParams& p) {
  const SiteGrid& g = semantic.grid;
  std::vector<float> f(static_cast<std::size_t>(g.num_cells()), 0.0f);
  for (ObjectClass c : kAllObjectClasses) {
    const float w = p.class_weights[ToIndex(c)];
    const fuse::FusedField& field = semantic.field(c);
    if (w <= 0.0f || field.empty() || field.rows() != g.rows || field.cols() != g.cols) continue;
    for (int r = 0; r < g.rows; ++r) {
      float* row = f.data() + static_cast<std::size_t>(r) * g.cols;
      for (int col = 0; col < g.cols; ++col) row[col] = std::max(row[col], w * field.At(r, col));
    }
  }
  return f;
}

// The mask of `value(F)` over the weighted potential F of every cell.
template <typename Value>
absl::StatusOr<OccupancyMap> MaskOf(const fuse::SemanticMap& semantic,
                                    const FilterMaskParams& params, Value value) {
  if (absl::Status st = params.Validate(); !st.ok()) return st;
  if (absl::Status st = semantic.grid.Validate(); !st.ok()) return st;
  const std::vector<float> f = WeightedPotential(semantic, params);
  OccupancyMap map{semantic.grid, std::vector<std::int8_t>(f.size())};
  for (std::size_t i = 0; i < f.size(); ++i) map.data[i] = value(f[i]);
  return map;
}

}  // namespace

absl::Status Nav2MapOptions::Validate() const {
  if (!(free_thresh >= 0.0) || !(occupied_thresh <= 1.0) || !(free_thresh < occupied_thresh))
    return absl::InvalidArgumentError(absl::StrCat(
        "Nav2MapOptions: need 0 <= free_thresh < occupied_thresh <= 1, got free_thresh ",
        free_thresh, ", occupied_thresh ", occupied_thresh));
  if (mode == Nav2Mode::kScale && occupied_thresh - free_thresh < 0.4)
    return absl::InvalidArgumentError(
        "Nav2MapOptions: scale mode needs occupied_thresh - free_thresh >= 0.4 (8-bit pixels)");
  if (frame_origin && (!std::isfinite(frame_origin->x) || !std::isfinite(frame_origin->y)))
    return absl::InvalidArgumentError("Nav2MapOptions.frame_origin is not finite");
  return absl::OkStatus();
}

absl::Status FilterMaskParams::Validate() const {
  for (float w : class_weights) {
    if (!(w >= 0.0f) || !std::isfinite(w))
      return absl::InvalidArgumentError("FilterMaskParams.class_weights must be finite and >= 0");
  }
  if (!(keepout_threshold > 0.0f && keepout_threshold <= 1.0f))
    return absl::InvalidArgumentError("FilterMaskParams.keepout_threshold must be in (0, 1]");
  if (!(speed_threshold > 0.0f && speed_threshold < 1.0f))
    return absl::InvalidArgumentError("FilterMaskParams.speed_threshold must be in (0, 1)");
  if (!(min_speed_percent >= 1.0 && min_speed_percent <= max_speed_percent &&
        max_speed_percent <= 100.0))
    return absl::InvalidArgumentError(
        "FilterMaskParams: need 1 <= min_speed_percent <= max_speed_percent <= 100");
  return absl::OkStatus();
}

absl::StatusOr<Nav2MapFiles> EncodeNav2Map(const OccupancyMap& map, const std::string& image_name,
                                           const Nav2MapOptions& options) {
  if (absl::Status st = options.Validate(); !st.ok()) return st;
  if (absl::Status st = map.grid.Validate(); !st.ok()) return st;
  if (static_cast<std::int64_t>(map.data.size()) != map.grid.num_cells())
    return absl::InvalidArgumentError(
        absl::StrCat("occupancy has ", map.data.size(), " cells, the grid ", map.grid.num_cells()));
  if (image_name.empty() || image_name.find_first_of("\n\r\"'") != std::string::npos)
    return absl::InvalidArgumentError("image name is empty or holds quotes or line breaks");
  const CellWindow w = options.window.value_or(FullWindow(map.grid));
  absl::StatusOr<SiteGrid> out = WindowGrid(map.grid, w);
  if (!out.ok()) return out.status();

  Nav2MapFiles files;
  const std::string header =
      absl::StrCat("P5\n# digmap ", out->cols, " x ", out->rows, " cells of ", Num(out->cell_size),
                   " m\n", out->cols, " ", out->rows, "\n255\n");
  files.pgm.reserve(header.size() + static_cast<std::size_t>(out->num_cells()));
  files.pgm.assign(header.begin(), header.end());
  for (int r = w.row; r < w.row + w.rows; ++r) {
    for (int c = w.col; c < w.col + w.cols; ++c) {
      const std::int8_t v = map.at({r, c});
      if (v < kOccupancyUnknown || v > kOccupancyOccupied)
        return absl::InvalidArgumentError(absl::StrCat("occupancy value ", v, " at row ", r,
                                                       ", col ", c, " is not in [-1, 100]"));
      if (v == kOccupancyUnknown && options.mode == Nav2Mode::kScale)
        return absl::InvalidArgumentError(absl::StrCat("unknown cell at row ", r, ", col ", c,
                                                       ": a scale-mode PGM has no alpha for it"));
      files.pgm.push_back(Pixel(v, options));
    }
  }

  const WorldPoint frame = options.frame_origin.value_or(WorldPoint{0.0, 0.0});
  files.yaml = absl::StrCat(
      "# nav2 map_server map written by digmap: ", out->cols, " x ", out->rows, " cells",
      "; site CRS ", map.grid.crs.substr(0, map.grid.crs.find('\n')),
      options.frame_origin
          ? absl::StrCat("; map frame origin at site x ", Num(frame.x), ", y ", Num(frame.y))
          : std::string("; origin in site coordinates"),
      "\nimage: \"", image_name,
      "\"\nmode: ", options.mode == Nav2Mode::kTrinary ? "trinary" : "scale",
      "\nresolution: ", Num(out->cell_size), "\norigin: [", Num(out->origin_x - frame.x), ", ",
      Num(out->origin_y - frame.y),
      ", 0.0]\nnegate: 0\noccupied_thresh: ", Num(options.occupied_thresh),
      "\nfree_thresh: ", Num(options.free_thresh), "\n");
  return files;
}

absl::Status WriteNav2Map(const OccupancyMap& map, const std::string& yaml_path,
                          const Nav2MapOptions& options) {
  const std::size_t slash = yaml_path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "" : yaml_path.substr(0, slash + 1);
  std::string stem = yaml_path.substr(dir.size());
  if (const std::size_t dot = stem.rfind('.'); dot != std::string::npos && dot > 0)
    stem.resize(dot);
  const std::string image = stem + ".pgm";
  absl::StatusOr<Nav2MapFiles> files = EncodeNav2Map(map, image, options);
  if (!files.ok()) return files.status();
  {
    std::ofstream pgm(dir + image, std::ios::binary | std::ios::trunc);
    pgm.write(reinterpret_cast<const char*>(files->pgm.data()),
              static_cast<std::streamsize>(files->pgm.size()));
    if (!pgm.good()) return absl::InternalError(absl::StrCat("cannot write '", dir + image, "'"));
  }
  std::ofstream yaml(yaml_path, std::ios::trunc);
  yaml << files->yaml;
  if (!yaml.good()) return absl::InternalError(absl::StrCat("cannot write '", yaml_path, "'"));
  return absl::OkStatus();
}

absl::StatusOr<OccupancyMap> OccupancyFromCostmap(const plan::Costmap& costmap, const Layer* known,
                                                  bool inflated) {
  const SiteGrid& g = costmap.grid();
  if (known != nullptr && (known->rows() != g.rows || known->cols() != g.cols))
    return absl::InvalidArgumentError(absl::StrCat("known layer is ", known->rows(), " x ",
                                                   known->cols(), ", the costmap ", g.rows, " x ",
                                                   g.cols));
  OccupancyMap map{g, std::vector<std::int8_t>(static_cast<std::size_t>(g.num_cells()))};
  for (int r = 0; r < g.rows; ++r) {
    for (int c = 0; c < g.cols; ++c) {
      const CellIndex cell{r, c};
      std::int8_t v = kOccupancyFree;
      if (inflated ? costmap.IsLethal(cell) : costmap.IsObstacle(cell))
        v = kOccupancyOccupied;
      else if (known != nullptr && IsMissing(known->at(cell)))
        v = kOccupancyUnknown;
      map.data[static_cast<std::size_t>(g.LinearIndex(cell))] = v;
    }
  }
  return map;
}

absl::StatusOr<OccupancyMap> KeepoutMask(const fuse::SemanticMap& semantic,
                                         const FilterMaskParams& params) {
  return MaskOf(semantic, params, [&](float f) {
    return f >= params.keepout_threshold ? kOccupancyOccupied : kOccupancyFree;
  });
}

absl::StatusOr<OccupancyMap> SpeedMask(const fuse::SemanticMap& semantic,
                                       const FilterMaskParams& params) {
  const double t = params.speed_threshold;
  return MaskOf(semantic, params, [&](float f) -> std::int8_t {
    if (!(f >= t)) return 0;  // no limit
    const double s = std::min((f - t) / (1.0 - t), 1.0);
    const double pct =
        params.max_speed_percent - (params.max_speed_percent - params.min_speed_percent) * s;
    return static_cast<std::int8_t>(std::clamp(std::rint(pct), 1.0, 100.0));
  });
}

Nav2MapOptions Nav2MaskOptions(Nav2Mask mask) {
  Nav2MapOptions o;
  if (mask == Nav2Mask::kSpeedPercent) {
    o.mode = Nav2Mode::kScale;
    o.free_thresh = 0.0;
    o.occupied_thresh = 1.0;
  }
  return o;
}

std::string CostmapFilterInfoParams(Nav2Mask mask, std::string_view mask_topic,
                                    std::string_view filter_info_topic) {
  return absl::StrCat("# nav2 costmap_filter_info_server parameters for a digmap ",
                      mask == Nav2Mask::kKeepout ? "keepout" : "speed (percent)", " mask\n",
                      "costmap_filter_info_server:\n  ros__parameters:\n    type: ",
                      mask == Nav2Mask::kKeepout ? 0 : 1, "\n    filter_info_topic: \"",
                      std::string(filter_info_topic), "\"\n    mask_topic: \"",
                      std::string(mask_topic), "\"\n    base: 0.0\n    multiplier: 1.0\n");
}

}  // namespace digmap::exporting
