// The planning costmap of one flight and vehicle: lethal cells, soft semantic cost,
// clearance, reachability components.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/cancel.h"
#include "core/common/object_class.h"
#include "core/fuse/semantic_regions.h"
#include "core/grid/layer.h"
#include "core/grid/site_grid.h"

namespace digmap::plan {

inline constexpr float kLethalCost = std::numeric_limits<float>::infinity();

// What the latest flight says about the ground.
struct ObstacleInputs {
  // Required: a cell is an object when its value is >= object_threshold (NaN = free). A
  // height-above-ground layer with threshold 0.5 m, or a label layer (class index, NaN where
  // no object) with threshold 0, both work.
  const Layer* objects = nullptr;
  float object_threshold = 0.5f;
  // Optional: ground inclination [deg]; cells steeper than max_slope_deg are obstacles.
  // NaN = unknown = not steep.
  const Layer* slope_deg = nullptr;
  // Optional: surface classes of the orthophoto (a class per cell, NaN unknown); cells of
  // class road_class are road, cells of another class are known not to be road and, when
  // free, cost off_road_cost more (semantic cost).
  const Layer* surface = nullptr;
  float road_class = 1.0f;
};

struct CostmapParams {
  double inflation_radius_m = 1.5;  // vehicle half-width: lethal within this of an obstacle [m]
  double max_slope_deg = 15.0;      // steeper ground is an obstacle [deg]
  // Soft cost of a free cell = 1 + semantic_weight * sum_c class_weights[c] * F_c (F_c the
  // fused potential of class c). Edge cost = step [m] x mean of the two cells' costs.
  double semantic_weight = 4.0;
  // Classes that occupy space (default all but noise). Indexed by ToIndex(ObjectClass).
  std::array<float, kNumObjectClasses> class_weights = {1, 1, 1, 1, 1, 1, 0};
  // A cell is in a "frequently occupied area" when max over weighted classes of F_c >= this.
  float occupied_threshold = fuse::kDefaultRegionThreshold;
  // Extra soft cost of a free cell known not to be road (ObstacleInputs::road), so paths
  // keep to the site roads where they can. Added, not a road discount: the least cell cost
  // stays 1 and the A* heuristic admissible.
  double off_road_cost = 0.5;

  // INVALID_ARGUMENT naming the first bad field.
  [[nodiscard]] absl::Status Validate() const;
};

// Per-cell planning state. Arrays are padded by one lethal cell on every side so the
// planner needs no bounds checks: padded index = (row + 1) * stride() + (col + 1).
// Immutable after Build; safe to share between threads.
class Costmap {
 public:
  enum Flag : std::uint8_t {
    kObject = 1,    // object cell of the latest flight
    kSteep = 2,     // steeper than max_slope_deg
    kLethal = 4,    // within inflation_radius_m of an object or steep cell (or one itself)
    kOccupied = 8,  // frequently occupied area (semantic)
    kRoad = 16,     // a road in the orthophoto (ObstacleInputs::road)
  };

  // `semantic` may be null (obstacle-only costs). INVALID_ARGUMENT when layers do not match
  // the grid or params are bad; CANCELLED / DEADLINE_EXCEEDED.
  [[nodiscard]] static absl::StatusOr<Costmap> Build(const SiteGrid& grid,
                                                     const ObstacleInputs& obstacles,
                                                     const fuse::SemanticMap* semantic,
                                                     const CostmapParams& params = {},
                                                     const CancelToken& cancel = {});

  [[nodiscard]] const SiteGrid& grid() const { return grid_; }
  [[nodiscard]] const CostmapParams& params() const { return params_; }
  [[nodiscard]] int stride() const { return grid_.cols + 2; }
  [[nodiscard]] std::int64_t Padded(CellIndex c) const {
    return static_cast<std::int64_t>(c.row + 1) * stride() + (c.col + 1);
  }
  [[nodiscard]] CellIndex FromPadded(std::int64_t i) const {
    return {static_cast<int>(i / stride()) - 1, static_cast<int>(i % stride()) - 1};
  }

  // Cell accessors; the cell must be inside the grid.
  [[nodiscard]] std::uint8_t flags(CellIndex c) const { return flags_[Padded(c)]; }
  [[nodiscard]] bool IsLethal(CellIndex c) const { return flags(c) & kLethal; }
  [[nodiscard]] bool IsObstacle(CellIndex c) const { return flags(c) & (kObject | kSteep); }
  [[nodiscard]] bool IsOccupiedArea(CellIndex c) const { return flags(c) & kOccupied; }
  [[nodiscard]] bool IsRoad(CellIndex c) const { return flags(c) & kRoad; }
  // Semantic cell cost (>= 1, kLethalCost when lethal).
  [[nodiscard]] float Cost(CellIndex c) const { return cost_[Padded(c)]; }
  // Obstacle-only cell cost: 1 or kLethalCost.
  [[nodiscard]] float PlainCost(CellIndex c) const { return IsLethal(c) ? kLethalCost : 1.0f; }
  // Distance [m] from the cell centre to the nearest obstacle cell centre (large if none).
  [[nodiscard]] float Clearance(CellIndex c) const {
    return clearance_[static_cast<std::size_t>(grid_.LinearIndex(c))];
  }
  // 8-connected component of non-lethal cells (>= 1), 0 for lethal cells. Two free cells
  // are mutually reachable iff their components are equal.
  [[nodiscard]] std::int32_t Component(CellIndex c) const {
    return component_[static_cast<std::size_t>(grid_.LinearIndex(c))];
  }

  // Largest finite semantic cell cost (>= 1).
  [[nodiscard]] float max_cost() const { return max_cost_; }

  // Padded raw arrays for the search.
  [[nodiscard]] const float* padded_cost() const { return cost_.data(); }
  [[nodiscard]] const std::uint8_t* padded_flags() const { return flags_.data(); }

  // The cell cost raster (unpadded, row-major, inf where lethal): semantic or plain.
  [[nodiscard]] Layer CostLayer(bool semantic) const;

 private:
  SiteGrid grid_;
  CostmapParams params_;
  std::vector<float> cost_;              // padded
  std::vector<std::uint8_t> flags_;      // padded
  std::vector<float> clearance_;         // unpadded [m]
  std::vector<std::int32_t> component_;  // unpadded
  float max_cost_ = 1.0f;
};

// Ground inclination [deg] from a height layer by central differences (one-sided at edges
// and next to NaN; NaN where no neighbour pair exists).
[[nodiscard]] Layer SlopeDegrees(const Layer& height, double cell_size);

// SlopeDegrees of `height` after a NaN-aware box mean over `window_m` [m] (odd cell count,
// at least 3): the inclination a vehicle footprint sees, without the per-cell LiDAR noise
// (3 cm over 0.25 m cells alone reads as ~10 deg).
[[nodiscard]] Layer SmoothedSlopeDegrees(const Layer& height, double cell_size,
                                         double window_m = 1.25);

}  // namespace digmap::plan
