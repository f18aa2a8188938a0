// Surface classes of orthophoto cells from colour and height (kNN colour+depth paper).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/grid/layer.h"
#include "core/grid/site_grid.h"

namespace digmap::surface {

// The label of a cell whose grid cell holds no training cell, or whose highest count is
// shared by two classes (the paper's "undefined").
inline constexpr std::uint8_t kUndefined = 255;

// How the height enters the space (the paper filters its depth maps with a Laplacian).
enum class DepthFeature {
  kHeight,     // height above ground itself
  kLaplacian,  // |Laplacian| of the height above ground (edges of objects)
};

struct ColourDepthParams {
  int grid_cells = 16;       // t: cells per axis of the (r, g, b, d) space, 2..256
  double max_depth_m = 6.0;  // d axis spans [0, max_depth_m]; beyond it, the last cell
  int blur_kernel = 3;       // box blur of the colour image before discretizing (odd; 1: none)
  DepthFeature depth = DepthFeature::kHeight;

  // INVALID_ARGUMENT naming the first bad field.
  [[nodiscard]] absl::Status Validate() const;
};

// An orthophoto on a grid and the heights above ground of its cells.
struct ColourDepthImage {
  int rows = 0;
  int cols = 0;
  std::span<const std::uint8_t> rgb;  // rows x cols x 3 (r, g, b), row-major
  const Layer* height = nullptr;      // rows x cols [m]; NaN (unknown) counts as 0
};

// Per-class counts over a t^4 grid of (r, g, b, d) (the paper's per-class spatial hash
// tables, one map from the grid cell's key to the counts of all classes here: the same
// weights, one lookup). A cell is labelled with the class of highest count in its grid
// cell; ties and empty grid cells give kUndefined. Training adds counts, so new labelled
// days (or new classes' cells) extend a model without retraining the rest.
class ColourDepthClassifier {
 public:
  // INVALID_ARGUMENT for bad params, no class names or more than 254 classes.
  [[nodiscard]] static absl::StatusOr<ColourDepthClassifier> Create(
      const ColourDepthParams& params, std::vector<std::string> class_names);

  // Adds every cell of `image` whose label (rows x cols) is a class index; other values
  // (kUndefined, for one) are skipped. INVALID_ARGUMENT for mismatched sizes.
  [[nodiscard]] absl::Status Train(const ColourDepthImage& image,
                                   std::span<const std::uint8_t> labels);

  // A class index or kUndefined per cell, rows x cols. INVALID_ARGUMENT for mismatched sizes.
  [[nodiscard]] absl::StatusOr<std::vector<std::uint8_t>> Classify(
      const ColourDepthImage& image) const;

  // The discretized key of every cell after the preprocessing (for tests and tools).
  [[nodiscard]] absl::StatusOr<std::vector<std::uint32_t>> Keys(
      const ColourDepthImage& image) const;

  // Versioned bytes; Deserialize gives INVALID_ARGUMENT for anything else (truncated,
  // other magic or version, inconsistent counts).
  [[nodiscard]] std::string Serialize() const;
  [[nodiscard]] static absl::StatusOr<ColourDepthClassifier> Deserialize(std::string_view bytes);

  [[nodiscard]] const ColourDepthParams& params() const { return params_; }
  [[nodiscard]] const std::vector<std::string>& class_names() const { return class_names_; }
  [[nodiscard]] int num_classes() const { return static_cast<int>(class_names_.size()); }
  [[nodiscard]] std::int64_t trained_cells() const { return trained_cells_; }
  [[nodiscard]] std::size_t occupied_grid_cells() const { return slot_of_.size(); }
  // The class counts of a grid cell (zeros for an empty one).
  [[nodiscard]] std::vector<std::uint32_t> CountsAt(std::uint32_t key) const;

 private:
  ColourDepthClassifier(const ColourDepthParams& params, std::vector<std::string> names)
      : params_(params), class_names_(std::move(names)) {}
  [[nodiscard]] std::uint8_t Decide(std::uint32_t key) const;
  void RebuildDecisions();

  ColourDepthParams params_;
  std::vector<std::string> class_names_;
  absl::flat_hash_map<std::uint32_t, std::uint32_t> slot_of_;  // key -> row of counts_
  std::vector<std::uint32_t> counts_;                          // slots x classes
  std::int64_t trained_cells_ = 0;
  // The decision per key for t^4 <= 2^24 keys (a dense table), else empty (the map).
  std::vector<std::uint8_t> dense_;
};

// A connected area (8-connected) of one class in a label layer.
struct ClassArea {
  WorldPoint centroid;  // world coordinates of the cells' mean
  double area_m2 = 0.0;
};

// The areas of cells whose value equals `value` in `labels` (rows x cols of `grid`; NaN
// and other values are background), at least `min_area_m2` large, largest first.
// INVALID_ARGUMENT when the layer does not match the grid.
[[nodiscard]] absl::StatusOr<std::vector<ClassArea>> ClassAreas(const Layer& labels,
                                                                const SiteGrid& grid, float value,
                                                                double min_area_m2);

}  // namespace digmap::surface
