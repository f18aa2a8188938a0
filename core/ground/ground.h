// Ground estimation (paper III-A): inclination, region growing, multi-day consistency,
// hole filling, fused ground and height above ground.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/cancel.h"
#include "core/grid/layer.h"
#include "core/grid/raster.h"

namespace digmap::ground {

// How cells of an open gap (no ground, touching the grid border, so not a hole) are filled.
enum class OpenGapFill {
  kNone,     // left NaN
  kNearest,  // propagated inwards from the nearest ground, each cell the mean of its
             // already known 8-neighbours (breadth-first layers); the default
};

struct GroundParams {
  // Region growing (step 1).
  double max_inclination_deg = 30.0;  // [deg] a cell is flat below this (paper: 30)
  int min_fit_cells = 4;              // valid cells of the 3x3 window needed for the plane fit
  // Two flat 8-neighbours join when |dz| <= dist * tan(max_inclination) + step_margin_m, so
  // an object's flat roof does not join the ground through a mixed edge cell.
  double step_margin_m = 0.10;  // [m]

  // Multi-day consistency (step 2).
  double consistency_sigmas = 3.0;           // drop a cell off by more than this many sigma
  double min_sigma_m = 0.02;                 // [m] floor on the robust sigma (noise-free input)
  int min_days_for_consistency = 2;          // cells seen as ground on fewer days are kept as is
  std::int64_t max_sigma_samples = 1 << 20;  // differences sampled for the MAD

  // Hole filling (step 4).
  int ring_width = 2;               // [cells] ground ring around a hole for the plane
  std::int64_t max_hole_cells = 0;  // larger holes use the open-gap fill; 0 = no limit
  OpenGapFill open_gap_fill = OpenGapFill::kNearest;

  // INVALID_ARGUMENT naming the first bad field.
  [[nodiscard]] absl::Status Validate() const;
};

// Reusable buffers for the ground functions. Repeated calls on grids of the same size reuse
// the allocations (no fresh page faults). Not thread-safe: one workspace per thread.
struct GroundWorkspace {
  // Bytes held (for memory accounting).
  [[nodiscard]] std::size_t BytesHeld() const;

  // Internal to the ground functions; contents are meaningless between calls.
  std::vector<std::int32_t> parent;  // union-find forest, one entry per cell
  std::vector<std::uint8_t> mask;    // per-cell flags
  std::vector<std::int32_t> list;    // cell lists (holes, frontiers)
  std::vector<std::int32_t> offsets;
  std::vector<float> samples;
  std::vector<float> values;
};

// Step 1. The day's ground: cells of `surface` (a DEM's lowest layer, see DemLayers) in the
// largest 8-connected region of flat cells (local least-squares plane over the valid cells
// of the 3x3 window inclined less than max_inclination_deg, neighbours joined under the step
// bound). `ground` gets the surface's size (its allocation is reused) and every cell is
// written: surface height on ground, NaN elsewhere.
// Returns the number of ground cells (0 when no cell is flat).
// INVALID_ARGUMENT for bad params or cell size; CANCELLED / DEADLINE_EXCEEDED from `cancel`.
[[nodiscard]] absl::StatusOr<std::int64_t> ExtractDayGround(
    const Layer& surface, double cell_size, const GroundParams& params, GroundWorkspace& workspace,
    Layer& ground, const CancelToken& cancel = CancelToken());

// Per-cell inclination [deg] of the local plane fit (NaN where it cannot be fitted), for
// inspection and tests. Same fit as ExtractDayGround.
[[nodiscard]] absl::StatusOr<Layer> ComputeInclination(const Layer& surface, double cell_size,
                                                       const GroundParams& params);

struct ConsistencyStats {
  double sigma_m = 0.0;             // robust spread used (MAD * 1.4826, floored) [m]
  std::int64_t compared_cells = 0;  // cells seen as ground on >= min_days_for_consistency
  std::vector<std::int64_t> dropped_per_day;
};

// Step 2. The multi-day estimate of a cell is the median of its days' ground heights; a
// day's ground cell whose height differs from it by more than consistency_sigmas * sigma is
// set to NaN, sigma being 1.4826 * MAD of all those differences site-wide. With only two
// days the median is the mean, so a one-day pile drops both days' cells there (the cell
// then becomes a hole and is filled by the plane); with three or more days only the odd day
// is dropped. All layers must have the same size. INVALID_ARGUMENT otherwise.
[[nodiscard]] absl::StatusOr<ConsistencyStats> ApplyMultiDayConsistency(
    std::span<Layer* const> day_grounds, const GroundParams& params, GroundWorkspace& workspace,
    const CancelToken& cancel = CancelToken());

// Step 3. `fused` = per-cell mean of the non-NaN day grounds (NaN where none has one).
[[nodiscard]] absl::Status FuseGrounds(std::span<const Layer* const> day_grounds, Layer& fused);

struct HoleFillStats {
  std::int64_t holes = 0;  // enclosed holes filled by a ring plane
  std::int64_t hole_cells = 0;
  std::int64_t open_gap_cells = 0;  // cells filled by the open-gap fill
  std::int64_t unfilled_cells = 0;  // NaN after the call
};

// Step 4, in place on `ground` (normally the fused ground). A hole is an 8-connected set of
// NaN cells that were measured (non-NaN in at least one of `measured`; every cell when
// `measured` is empty) and does not touch the grid border, so it is enclosed by ground or
// by unmeasured cells (LiDAR shadows, dropouts); it is filled by the least-squares plane
// z = a x + b y + c through the ground cells within ring_width (8-neighbour steps) of it, or
// by their mean when the ring is degenerate. All other NaN cells (open gaps at the border,
// unmeasured cells, holes above max_hole_cells) are then filled per open_gap_fill.
// FAILED_PRECONDITION when `ground` has no valid cell; INVALID_ARGUMENT for sizes.
[[nodiscard]] absl::StatusOr<HoleFillStats> FillGroundHoles(
    Layer& ground, double cell_size, const GroundParams& params, GroundWorkspace& workspace,
    std::span<const Layer* const> measured = {}, const CancelToken& cancel = CancelToken());

// Step 5. hag = top - day_ground where the day has ground, top - fused elsewhere (NaN where
// top is NaN or neither has a value). `hag` gets the size of `top` (allocation reused).
// INVALID_ARGUMENT when sizes differ.
[[nodiscard]] absl::Status ComputeHeightAboveGround(const Layer& top, const Layer& day_ground,
                                                    const Layer& fused, Layer& hag);

// The whole ground pipeline over several days of one site, as a convenience.
struct GroundResult {
  std::vector<Layer> day_grounds;          // per day, after the consistency check [m]
  Layer fused;                             // hole-filled fused ground [m]
  std::vector<Layer> height_above_ground;  // per day, top surface above ground [m]
  ConsistencyStats consistency;
  HoleFillStats holes;
};

// Runs steps 1-5 on the days' DEMs (each resolved with ResolveDemLayers; all on the same
// grid). INVALID_ARGUMENT for bad input or params.
[[nodiscard]] absl::StatusOr<GroundResult> EstimateGround(
    std::span<const LayeredRaster* const> days, const GroundParams& params,
    const CancelToken& cancel = CancelToken());

}  // namespace digmap::ground
