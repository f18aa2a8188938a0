// Ground estimation (paper III-A, extended for terrain that changes every day): inclination,
// region growing, piles read as ground, the ground history of earlier flights, hole filling
// and height above ground. docs/ground.md explains the decisions.
#pragma once

#include <array>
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
  // Besides the largest flat region, a flat region of at least extra_region_min_m2 is ground
  // when it lies no higher than extra_region_max_rise_m above the largest region's ground
  // within extra_region_margin_m of it (a pit floor behind banks steeper than
  // max_inclination), or when it is at least plateau_min_m2 (a fill plateau); object roofs
  // are smaller or higher.
  double extra_region_min_m2 = 25.0;     // [m^2]
  double extra_region_margin_m = 10.0;   // [m]
  double extra_region_max_rise_m = 0.3;  // [m]
  double plateau_min_m2 = 150.0;         // [m^2]

  // Piles read as ground (step 2): their flanks are below max_inclination. A region of
  // cells that are not flat ground (non-ground cells, and ground steeper than
  // bump_slope_deg), together with the flat ground it encloses, is a pile when its ground
  // cells rise more than bump_min_rise_m above the plane through the flat ground ring around
  // it, their median inclination is at least bump_min_flank_deg (granular material at its
  // angle of repose; built embankments and berms are flatter) and the enclosed flat ground
  // (a plateau top) is less than bump_max_top_share of it; its ground cells are then not
  // ground. Pits (below the ring), fill embankments (a large flat top, gentler sides) and
  // gentle terrain (flatter than bump_slope_deg) are left alone.
  double bump_slope_deg = 12.0;      // [deg]
  double bump_min_rise_m = 0.5;      // [m]
  double bump_min_flank_deg = 24.0;  // [deg]
  double bump_max_top_share = 0.3;   // of the region's area
  double bump_max_area_m2 = 4000.0;  // [m^2] larger regions are terrain
  double bump_max_extent_m = 70.0;   // [m] so is a region whose bounding box is longer
  int bump_ring_cells = 2;           // [cells] width of the ring the plane is fitted to

  // Ground history (step 3). Earlier flights' grounds, moved by the change measured around
  // them since, stand in where today's ground is hidden. Today's ground more than
  // max_rise_m above that estimate is refused as something placed on it (a pile dumped
  // today) when the risen area is shaped like it: smaller than rise_accept_m2 and sloping
  // like a pile's flanks (median inclination >= bump_min_flank_deg); a smooth rise (a
  // regraded plane, a fill lift, a backfilled pit) is terrain. Lower ground is always
  // accepted (excavation, an object driven away).
  double max_rise_m = 0.5;          // [m]; the object threshold
  // [m^2] a dumped pile covers at most a few hundred m^2; fill is placed in lifts of
  // 0.2-0.4 m, so a larger area rising more than max_rise_m at once is a big fill operation.
  double rise_accept_m2 = 1000.0;
  double trend_block_m = 8.0;       // [m] blocks of the local change estimate
  int trend_min_samples = 16;       // sampled cells (every other row and column) observed
                                    // on both flights a block needs
  double max_trend_m = 0.6;         // [m] per flight; larger block changes are not applied

  // Hole filling (step 4).
  int ring_width = 2;               // [cells] ground ring around a hole for the plane
  std::int64_t max_hole_cells = 0;  // larger holes use the open-gap fill; 0 = no limit
  OpenGapFill open_gap_fill = OpenGapFill::kNearest;
  double max_gap_fill_m = 3.0;      // [m] the open-gap fill reaches this far from ground

  // INVALID_ARGUMENT naming the first bad field.
  [[nodiscard]] absl::Status Validate() const;
};

// Where a cell's ground height comes from (FlightGround::source).
enum class GroundSource : std::uint8_t {
  kNone = 0,        // NaN: no ground within reach (no data, or no ground around it)
  kObserved = 1,    // this flight's own ground
  kEarlierFlight = 2,  // hidden today: an earlier flight's, moved by the change around it
  kPlane = 3,       // an enclosed hole: the plane through the ground ring around it
  kNearest = 4,     // an open gap within max_gap_fill_m of ground: propagated from it
};
inline constexpr int kNumGroundSources = 5;
[[nodiscard]] const char* GroundSourceName(GroundSource s);

// What earlier flights tell of the ground (step 3).
struct GroundHistory {
  Layer estimate;                  // [m] NaN where no earlier flight saw ground
  std::vector<std::uint8_t> age;   // flights since a cell was last seen (255 = saturated)
  int flights = 0;                 // how many earlier flights it holds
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
  std::vector<std::int32_t> labels;   // per-cell component labels
  std::vector<std::uint8_t> mask2;    // second per-cell flag buffer
  std::vector<float> trend;           // per-block change
  GroundHistory history;              // EstimateFlightGround's earlier-flight estimate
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

// Step 2, in place on `day_ground` (ExtractDayGround's output on `surface`): removes the
// ground cells of piles read as ground (see GroundParams). Returns the number of cells
// removed. INVALID_ARGUMENT for sizes or params; CANCELLED / DEADLINE_EXCEEDED.
[[nodiscard]] absl::StatusOr<std::int64_t> RemoveGroundBumps(
    const Layer& surface, double cell_size, const GroundParams& params,
    GroundWorkspace& workspace, Layer& day_ground, const CancelToken& cancel = CancelToken());

// The history after `day_grounds` (earlier flights' accepted grounds, oldest first, all of
// one size): each flight's ground replaces the estimate where it has one; elsewhere the
// estimate moves by the change measured in its block (trend_block_m) between consecutive
// flights. Empty input gives an empty history. INVALID_ARGUMENT for differing sizes.
// Equal to FoldGroundHistory over the days in order, starting from an empty history.
[[nodiscard]] absl::Status BuildGroundHistory(std::span<const Layer* const> day_grounds,
                                              double cell_size, const GroundParams& params,
                                              GroundWorkspace& workspace, GroundHistory& out,
                                              const CancelToken& cancel = CancelToken());

// Folds one more flight's accepted ground (the newest) into `history`: what a server that
// keeps a site's history does after each upload instead of rebuilding it from every earlier
// flight. INVALID_ARGUMENT when the sizes differ.
[[nodiscard]] absl::Status FoldGroundHistory(const Layer& day_ground, double cell_size,
                                             const GroundParams& params,
                                             GroundWorkspace& workspace, GroundHistory& history,
                                             const CancelToken& cancel = CancelToken());

// `from` limited to its newest `window` flights, into `to` (its allocation reused): cells
// last seen `window` or more flights ago are dropped (NaN, never seen). Folding a window's
// flights from an empty history and limiting any longer fold that ends with them give the
// same history, bit for bit: a flight's trend depends only on it and the flight before.
// window <= 0 copies everything.
void LimitGroundHistory(const GroundHistory& from, int window, GroundHistory& to);

// The earlier flights a flight's ground is estimated with: their accepted grounds (oldest
// first), or a history already folded from them with the window that applies to it
// (LimitGroundHistory). Converts from the forms callers hold.
struct EarlierGrounds {
  EarlierGrounds() = default;
  EarlierGrounds(std::span<const Layer* const> grounds) : days(grounds) {}  // NOLINT
  EarlierGrounds(const std::vector<const Layer*>& grounds) : days(grounds) {}  // NOLINT
  template <std::size_t N>
  EarlierGrounds(const Layer* const (&grounds)[N]) : days(grounds) {}  // NOLINT
  EarlierGrounds(const GroundHistory& folded, int window_flights)
      : history(&folded), window(window_flights) {}

  std::span<const Layer* const> days;
  const GroundHistory* history = nullptr;  // when set, `days` is not read
  int window = 0;
};

struct HistoryStats {
  std::int64_t refused_cells = 0;   // today's ground cells refused as placed on the ground
  std::int64_t accepted_rise_cells = 0;  // risen by more than max_rise_m but smooth: terrain
  std::int64_t moved_cells = 0;     // hidden cells whose estimate moved by the local change
};

// Step 3 for this flight, in place: refuses today's ground cells (of the candidate surface
// `surface`) that rose more than max_rise_m above `history` in a pile-shaped area, then
// moves the history's estimate of the cells today does not see by the change measured
// around them. `history` becomes the estimate for today's hidden cells (its estimate is not
// replaced by today's ground).
[[nodiscard]] absl::StatusOr<HistoryStats> ApplyGroundHistory(
    const Layer& surface, Layer& day_ground, double cell_size, const GroundParams& params,
    GroundWorkspace& workspace, GroundHistory& history, const CancelToken& cancel = CancelToken());

struct HoleFillStats {
  std::int64_t holes = 0;  // enclosed holes filled by a ring plane (or the ring's mean)
  std::int64_t hole_cells = 0;
  std::int64_t open_gap_cells = 0;  // cells filled by the open-gap fill
  std::int64_t unfilled_cells = 0;  // NaN after the call
};

// Step 4, in place on `ground` (normally the fused ground). A hole is an 8-connected set of
// NaN cells that were measured (non-NaN in at least one of `measured`; every cell when
// `measured` is empty) and does not touch the grid border, so it is enclosed by ground or
// by unmeasured cells (LiDAR shadows, dropouts); it is filled by the least-squares plane
// z = a x + b y + c through the ground cells within ring_width (8-neighbour steps) of it, or
// by their mean when the ring is degenerate, and left NaN when the ring is empty (no ground
// is invented from nothing). All other NaN cells (open gaps at the border, unmeasured cells,
// holes above max_hole_cells, holes without a ring) are then filled per open_gap_fill, at
// most max_gap_fill_m from ground; farther cells stay NaN.
// FAILED_PRECONDITION when `ground` has no valid cell; INVALID_ARGUMENT for sizes.
// When `source` is not null (one entry per cell), filled cells get kPlane / kNearest there.
[[nodiscard]] absl::StatusOr<HoleFillStats> FillGroundHoles(
    Layer& ground, double cell_size, const GroundParams& params, GroundWorkspace& workspace,
    std::span<const Layer* const> measured = {}, const CancelToken& cancel = CancelToken(),
    std::vector<std::uint8_t>* source = nullptr);

// Step 5. hag = top - day_ground where the day has ground, top - fused elsewhere (NaN where
// top is NaN or neither has a value). `hag` gets the size of `top` (allocation reused).
// INVALID_ARGUMENT when sizes differ. (FlightGround passes its final ground as both.)
[[nodiscard]] absl::Status ComputeHeightAboveGround(const Layer& top, const Layer& day_ground,
                                                    const Layer& fused, Layer& hag);

// The ground of one flight (steps 1-5): the ground candidate surface `lowest` and the top
// surface `top` of its DEM, and the earlier flights' accepted grounds (oldest first).
struct FlightGround {
  Layer day_ground;      // this flight's accepted ground (NaN elsewhere): what later
                         // flights get as its ground [m]
  Layer ground;          // the ground heights are measured from (see `source`) [m]
  std::vector<std::uint8_t> source;  // GroundSource per cell
  Layer height_above_ground;         // top - ground [m]
  std::int64_t region_cells = 0;     // flat region cells (step 1)
  std::int64_t bump_cells = 0;       // removed as piles (step 2)
  HistoryStats history;
  HoleFillStats holes;
  // Cells per GroundSource.
  std::array<std::int64_t, kNumGroundSources> source_cells{};
};

// INVALID_ARGUMENT for bad params or sizes; FAILED_PRECONDITION when the DEM has no flat
// ground; CANCELLED / DEADLINE_EXCEEDED from `cancel`. Reuses `out`'s layers and `workspace`.
[[nodiscard]] absl::Status EstimateFlightGround(const Layer& lowest, const Layer& top,
                                                const EarlierGrounds& earlier,
                                                double cell_size, const GroundParams& params,
                                                GroundWorkspace& workspace, FlightGround& out,
                                                const CancelToken& cancel = CancelToken());

// The ground of several days of one site in order, as a convenience (each day sees the
// earlier days' accepted grounds). Each DEM is resolved with ResolveDemLayers; all on one
// grid. INVALID_ARGUMENT for bad input or params.
[[nodiscard]] absl::StatusOr<std::vector<FlightGround>> EstimateGround(
    std::span<const LayeredRaster* const> days, const GroundParams& params,
    const CancelToken& cancel = CancelToken());

}  // namespace digmap::ground
