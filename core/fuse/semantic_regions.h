// Semantic regions: connected areas of a fused field above a threshold, as world polygons.
#pragma once

#include <array>
#include <vector>

#include "absl/status/statusor.h"
#include "core/common/cancel.h"
#include "core/common/object_class.h"
#include "core/fuse/fused_map.h"
#include "core/grid/geometry.h"
#include "core/grid/site_grid.h"

namespace digmap::fuse {

// Default region threshold, chosen on the simulator (docs/semantic-map.md).
inline constexpr float kDefaultRegionThreshold = 0.2f;

struct RegionParams {
  float threshold = kDefaultRegionThreshold;  // cells with potential >= threshold [0, 1]
  double min_area_m2 = 2.0;  // smaller components are dropped [m^2]

  // INVALID_ARGUMENT unless 0 < threshold <= 1 and min_area_m2 >= 0.
  [[nodiscard]] absl::Status Validate() const;
};

struct SemanticRegion {
  ObjectClass object_class = ObjectClass::kNoise;
  // Outer boundary through the centres of the component's boundary cells (OpenCV
  // findContours, 8-connected), world coordinates; holes likewise.
  Polygon outline;
  std::vector<Polygon> holes;
  std::vector<CellIndex> cells;  // the component's cells, row-major order
  // Parallel to `cells`: distance [m] from each cell centre to the nearest cell centre
  // outside the region (exact EDT), e.g. for keeping footprints away from the edge.
  std::vector<float> edge_distance_m;
  double area_m2 = 0.0;          // cells x cell_size^2 [m^2]
  float mean_potential = 0.0f;
  float max_potential = 0.0f;
  int days_observed = 0;        // active days with a positive field in the region
  WorldPoint centroid;          // mean of the cell centres
  double main_axis_yaw = 0.0;   // PCA main axis of the cells, (-pi/2, pi/2] [rad]
  double main_axis_length = 0.0;   // 4 sigma along the main axis [m]
  double minor_axis_length = 0.0;  // 4 sigma across [m]

  // Cell-accurate membership (the cell's centre is in a region cell).
  [[nodiscard]] bool ContainsCell(CellIndex c) const;
};

// Regions of one class from a field snapshot; days_observed is left 0.
// CANCELLED / DEADLINE_EXCEEDED; INTERNAL if OpenCV throws.
[[nodiscard]] absl::StatusOr<std::vector<SemanticRegion>> ExtractRegions(
    const SiteGrid& grid, const FusedField& field, ObjectClass object_class,
    const RegionParams& params = {}, const CancelToken& cancel = {});

// Regions of one class of a fused map, with days_observed filled in.
[[nodiscard]] absl::StatusOr<std::vector<SemanticRegion>> ExtractRegions(
    const FusedMap& map, ObjectClass object_class, const RegionParams& params = {},
    const CancelToken& cancel = {});

// The semantic map snapshot that queries read: the fused field and regions of every class.
struct SemanticMap {
  SiteGrid grid;
  std::array<FusedField, kNumObjectClasses> fields;
  std::vector<SemanticRegion> regions;  // all classes
  RegionParams region_params;
  int num_days = 0;  // active days fused

  [[nodiscard]] const FusedField& field(ObjectClass c) const { return fields[ToIndex(c)]; }
  // Regions of one class, largest first.
  [[nodiscard]] std::vector<const SemanticRegion*> RegionsOf(ObjectClass c) const;
};

[[nodiscard]] absl::StatusOr<SemanticMap> BuildSemanticMap(const FusedMap& map,
                                                           const RegionParams& params = {},
                                                           const CancelToken& cancel = {});

}  // namespace digmap::fuse
