// The object feature vector of the random forest: the paper's 80 values (Table I, DESIGN.md
// step 5) and shape statistics that do not depend on the sensor (docs/evaluation.md).
#pragma once

#include <array>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/grid/layer.h"
#include "core/grid/raster.h"
#include "core/grid/site_grid.h"

namespace digmap::classify {

// Bump whenever the meaning, order or count of the features changes: models carry it and
// refuse to load into a build with another version.
// Version 2: one point per cell (its top value), 9 shape statistics after the paper's 80.
inline constexpr int kFeatureVersion = 2;

inline constexpr int kNumEigenvalues = 3;    // [m^2]
inline constexpr int kNumDimensions = 3;     // height, width, length [m]
inline constexpr int kNumHeightBins = 19;    // 0.25 m bins from 0.5 m, sum 1
inline constexpr int kNumYawBins = 5;        // 36 deg each over [0, 180)
inline constexpr int kNumPitchBins = 5;      // 18 deg each over [0, 90]
inline constexpr int kNumSlices = 5;         // along the length
inline constexpr int kNumPaperFeatures = kNumEigenvalues + kNumDimensions + kNumHeightBins +
                                         kNumYawBins * kNumPitchBins + 2 * 3 * kNumSlices;
static_assert(kNumPaperFeatures == 80);
inline constexpr int kNumShapeFeatures = 25;
inline constexpr int kNumFeatures = kNumPaperFeatures + kNumShapeFeatures;

// Offsets of each block in the vector.
inline constexpr int kEigenvalueOffset = 0;   // descending: l1 >= l2 >= l3
inline constexpr int kHeightOffset = 3;       // max height above ground
inline constexpr int kWidthOffset = 4;        // extent across the main axis
inline constexpr int kLengthOffset = 5;       // extent along the main axis
inline constexpr int kHeightBinOffset = 6;    // 19 values
inline constexpr int kAngleBinOffset = 25;    // 25 values, index yaw_bin * 5 + pitch_bin
inline constexpr int kSliceHeightOffset = 50; // slice s: [max, mean, var] at 50 + 3 s
inline constexpr int kSliceWidthOffset = 65;  // slice s: [max, mean, var] at 65 + 3 s
// Shape statistics (not in the paper).
inline constexpr int kAreaOffset = 80;        // footprint area: cells with a point [m^2]
inline constexpr int kFillOffset = 81;        // area / (length * width)
inline constexpr int kVolumeOffset = 82;      // sum of heights * cell area [m^3]
inline constexpr int kMeanHeightOffset = 83;  // [m]
inline constexpr int kStdHeightOffset = 84;   // [m]
inline constexpr int kMedianHeightOffset = 85;  // [m]
inline constexpr int kP90HeightOffset = 86;   // 90th percentile of the heights [m]
inline constexpr int kElongationOffset = 87;  // length / width
inline constexpr int kTopShareOffset = 88;    // share of points within 20 % of max height
// Scale-free profiles: the same shape at another size gives the same values.
inline constexpr int kSliceHeightRatioOffset = 89;  // 5: slice max height / max height
inline constexpr int kSliceWidthRatioOffset = 94;   // 5: slice mean strip width / width
inline constexpr int kEigenRatioOffset = 99;        // 2: l2 / l1, l3 / l1
inline constexpr int kHeightToLengthOffset = 101;   // height / length
inline constexpr int kWidthToLengthOffset = 102;    // width / length
// Structure of the top surface, from the cells' 4-neighbours inside the object.
inline constexpr int kTroughOffset = 103;  // share of cells >= 0.15 m below the cells two
                                           // steps away on both sides along a grid axis
inline constexpr int kEdgeOffset = 104;    // share of cells with a 4-neighbour outside it

using FeatureVector = std::array<float, kNumFeatures>;

// Name of feature `i` ("eigenvalue_1", "height_bin_3", "angle_bin_y2_p4", ...).
[[nodiscard]] std::string FeatureName(int i);

// Parameters that do not change the meaning of the vector (those are constants above).
struct FeatureParams {
  float min_height_m = 0.5f;   // points at or below this height above ground are ignored [m]
  float height_bin_m = 0.25f;  // height bin size [m] (fixed by kFeatureVersion; checked)
  int normal_radius_cells = 1; // plane fit over a (2r+1)^2 neighbourhood of the surface

  [[nodiscard]] absl::Status Validate() const;
};

// One flight's DEM as the classifier reads it. Borrowed pointers: the raster and the ground
// layer must outlive the view.
//
// Points: one per cell with a valid top value ("max" of a 3-band DEM, "elevation" of a
// 1-band one) at the cell centre. (Feature version 1 took every distinct value of a cell as
// a point, as the paper does; but how many values a cell has - three on the full rows of
// the alternate-row format, one on the others, one for a 1-band product, fewer where
// returns are sparse - is the sensor's convention, not the object's, and a model trained on
// one convention misread the others.) The surface used for normals is the same top layer.
// Heights are taken above `ground` (NaN ground: the cell gives no point).
class DemView {
 public:
  // INVALID_ARGUMENT when the raster has neither all of max/min/mean nor elevation, or the
  // ground layer's size differs from the grid's.
  [[nodiscard]] static absl::StatusOr<DemView> Create(const LayeredRaster& dem,
                                                      const Layer& ground);

  [[nodiscard]] const SiteGrid& grid() const { return *grid_; }
  [[nodiscard]] const Layer& surface() const { return *values_[0]; }
  [[nodiscard]] const Layer& ground() const { return *ground_; }
  [[nodiscard]] int num_value_layers() const { return num_values_; }
  [[nodiscard]] const Layer& value_layer(int i) const { return *values_[i]; }

 private:
  DemView() = default;
  const SiteGrid* grid_ = nullptr;
  std::array<const Layer*, 3> values_{};
  int num_values_ = 0;
  const Layer* ground_ = nullptr;
};

// The points of one object in its aligned frame.
struct ObjectPoints {
  struct Point {
    float u = 0.0f;   // along the main axis, from the centroid [m]
    float v = 0.0f;   // across (u rotated +90 deg) [m]
    float h = 0.0f;   // height above ground [m]
    float nu = 0.0f;  // surface normal in the aligned frame (unit, nz >= 0)
    float nv = 0.0f;
    float nz = 1.0f;
    int cell = 0;     // index into the object's cell span
    int row = 0;      // grid row and column of the cell, relative to the span's first cell
    int col = 0;
  };
  std::vector<Point> points;
  double centroid_x = 0.0;  // world centroid of the points' xy [m]
  double centroid_y = 0.0;
  double axis_yaw = 0.0;    // direction of +u, counter-clockwise from east [rad]
  float cell_size = 0.25f;  // [m]
  // Per cell of the span: highest and lowest point heights (NaN when the cell gave none).
  std::vector<float> cell_max;
  std::vector<float> cell_min;
};

// Collects the object's points, normals and the alignment. Cells outside the grid are
// ignored. INVALID_ARGUMENT for invalid params. An object with no point above
// min_height_m gives an empty point list (features of zeros).
//
// Alignment: u is the main eigenvector of the 2D covariance of the points' xy, signed so
// that sum(h * u) >= 0 (the heavier end is +u). Normals: least-squares plane
// z = a x + b y + c over the valid surface values in the (2r+1)^2 neighbourhood of the cell
// (all cells, not only the object's), normal (-a, -b, 1) normalised; fewer than 3 valid
// values or a degenerate fit gives the vertical normal.
[[nodiscard]] absl::StatusOr<ObjectPoints> CollectObjectPoints(
    const DemView& view, std::span<const CellIndex> cells, const FeatureParams& params = {});

// The feature vector of collected points (see the offsets above). Definitions:
// - eigenvalues of the 3D covariance of (u, v, h) (population covariance), descending;
// - height = max h; length = max u - min u + cell size; width = max v - min v + cell size;
// - height bins: floor((h - 0.5) / 0.25), clamped to [0, 18], normalised to sum 1;
// - angle bins: yaw = atan2(nv, nu) folded into [0, 180) deg, bin floor(yaw / 36);
//   pitch = asin(nz) in [0, 90] deg (90 = flat top), bin min(4, floor(pitch / 18));
//   normalised to sum 1;
// - slices: the extent [min u - cs/2, max u + cs/2) (cs = cell size) cut into 5 equal
//   parts along u (a point at the far end goes to the last); height stats over the points
//   of the slice: max, mean and population variance of h; width stats over the slice's
//   strips, a strip being the points whose u falls in one cs step of that extent (a strip
//   belongs to the slice holding its centre): strip width = max v - min v + cs; max, mean
//   and population variance of the strip widths. An empty slice gives zeros.
// - shape statistics (offsets kAreaOffset...): area = points * cs^2; fill = area /
//   (length * width); volume = sum(h) * cs^2; mean, population standard deviation, median
//   and 90th percentile (nearest rank) of h; elongation = length / width; top share = share
//   of points with h >= 0.8 * max h; the scale-free ratios above; trough share: cells whose
//   top is at least 0.15 m below the tops two cells away on both sides (along the rows or
//   the columns; a truck bed, a trough between stacks); edge share: cells with a
//   4-neighbour that is not a point of the object.
[[nodiscard]] FeatureVector ComputeFeatures(const ObjectPoints& points);

// CollectObjectPoints + ComputeFeatures.
[[nodiscard]] absl::StatusOr<FeatureVector> ComputeObjectFeatures(
    const DemView& view, std::span<const CellIndex> cells, const FeatureParams& params = {});

}  // namespace digmap::classify
