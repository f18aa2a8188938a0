// Parking suggestion.
#include "core/plan/parking.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/common/status_macros.h"

namespace digmap::plan {
namespace {

struct Offset {
  int dr, dc;
};

// Cell offsets whose centres fall inside a box centred on a cell centre.
std::vector<Offset> BoxOffsets(double length, double width, double yaw, double cs) {
  std::vector<Offset> out;
  const int reach = static_cast<int>(std::ceil(0.5 * std::hypot(length, width) / cs)) + 1;
  const double c = std::cos(yaw), s = std::sin(yaw);
  for (int dr = -reach; dr <= reach; ++dr)
    for (int dc = -reach; dc <= reach; ++dc) {
      const double x = dc * cs, y = -dr * cs;
      const double u = x * c + y * s, v = -x * s + y * c;
      if (std::abs(u) <= 0.5 * length && std::abs(v) <= 0.5 * width) out.push_back({dr, dc});
    }
  // Centre first: an occupied candidate is usually rejected after a few cells.
  std::stable_sort(out.begin(), out.end(), [](const Offset& a, const Offset& b) {
    return a.dr * a.dr + a.dc * a.dc < b.dr * b.dr + b.dc * b.dc;
  });
  return out;
}

}  // namespace

absl::Status VehicleSpec::Validate() const {
  if (!(length_m > 0.0 && length_m <= 100.0) || !(width_m > 0.0 && width_m <= 50.0) ||
      !(margin_m >= 0.0 && margin_m <= 20.0))
    return absl::InvalidArgumentError(absl::StrCat(
        "VehicleSpec: need 0 < length <= 100, 0 < width <= 50, 0 <= margin <= 20 m; got ",
        length_m, ", ", width_m, ", ", margin_m));
  return absl::OkStatus();
}

absl::Status ParkingRequest::Validate() const {
  DIGMAP_RETURN_IF_ERROR(vehicle.Validate());
  if (max_results < 1) return absl::InvalidArgumentError("ParkingRequest.max_results must be >= 1");
  if (!(lattice_step_m > 0.0)) return absl::InvalidArgumentError("ParkingRequest.lattice_step_m must be > 0");
  if (!(target_weight_per_m >= 0.0) || !(min_separation_m >= 0.0) || !(region_inset_m >= 0.0))
    return absl::InvalidArgumentError("ParkingRequest: weights and separation must be >= 0");
  if (!std::isfinite(start.x) || !std::isfinite(start.y))
    return absl::InvalidArgumentError("ParkingRequest.start must be finite");
  return absl::OkStatus();
}

std::string_view ParkingOutcomeName(ParkingOutcome o) {
  switch (o) {
    case ParkingOutcome::kOk: return "ok";
    case ParkingOutcome::kNoRegion: return "no_region";
    case ParkingOutcome::kStartBlocked: return "start_blocked";
    case ParkingOutcome::kNoFreePose: return "no_free_pose";
    case ParkingOutcome::kNoReachablePose: return "no_reachable_pose";
  }
  return "unknown";
}

namespace {

// A region's cells over its bounding box: each cell's distance to the region's edge (-1
// outside the region).
struct RegionMask {
  int r0 = 0, c0 = 0, r1 = -1, c1 = -1, width = 0;
  const std::vector<float>* edge_m = nullptr;  // row-major over the bounding box
  float min_edge = 0.0f;  // a footprint cell must be at least this far inside [m]

  [[nodiscard]] float Edge(int r, int c) const {
    return (*edge_m)[static_cast<std::size_t>(r - r0) * width + (c - c0)];
  }
  // The cell's centre is >= the inset from the nearest outside cell centre; an inset of 0
  // still requires a region cell.
  [[nodiscard]] bool Inside(int r, int c) const {
    return r >= r0 && r <= r1 && c >= c0 && c <= c1 && Edge(r, c) >= min_edge;
  }
};

// The mask of `reg`, its distances in `storage` (reused across regions).
RegionMask MakeRegionMask(const fuse::SemanticRegion& reg, const SiteGrid& g, double inset_m,
                          std::vector<float>& storage) {
  RegionMask m;
  m.r0 = g.rows;
  m.c0 = g.cols;
  for (const CellIndex& c : reg.cells) {
    m.r0 = std::min(m.r0, c.row);
    m.c0 = std::min(m.c0, c.col);
    m.r1 = std::max(m.r1, c.row);
    m.c1 = std::max(m.c1, c.col);
  }
  m.width = m.c1 - m.c0 + 1;
  const int height = m.r1 - m.r0 + 1;
  storage.assign(static_cast<std::size_t>(height) * m.width, -1.0f);
  for (std::size_t i = 0; i < reg.cells.size(); ++i) {
    const CellIndex& c = reg.cells[i];
    storage[static_cast<std::size_t>(c.row - m.r0) * m.width + (c.col - m.c0)] =
        i < reg.edge_distance_m.size() ? reg.edge_distance_m[i] : static_cast<float>(g.cell_size);
  }
  m.edge_m = &storage;
  m.min_edge = static_cast<float>(std::max(inset_m, 0.5 * g.cell_size));
  return m;
}

// Why a footprint is not a parking pose.
enum class FootprintVerdict { kFree, kOffRegion, kObject, kSteep };

// The vehicle + margin footprint `offs` at cell `c`: in the grid (else kObject), on region
// cells inset enough (when `mask`), free of objects and too-steep ground; `sum` collects
// the class potential over a free footprint.
FootprintVerdict CheckFootprint(const Costmap& costmap, CellIndex c,
                                const std::vector<Offset>& offs, const RegionMask* mask,
                                const fuse::FusedField& field, double& sum) {
  const SiteGrid& g = costmap.grid();
  const std::int64_t stride = costmap.stride();
  const std::uint8_t* flags = costmap.padded_flags();
  const std::int64_t pc = costmap.Padded(c);
  sum = 0.0;
  for (const Offset& o : offs) {
    const int r = c.row + o.dr, cc = c.col + o.dc;
    if (r < 0 || r >= g.rows || cc < 0 || cc >= g.cols) return FootprintVerdict::kObject;
    if (mask != nullptr && !mask->Inside(r, cc)) return FootprintVerdict::kOffRegion;
    const std::uint8_t f = flags[pc + o.dr * stride + o.dc];
    if (f & Costmap::kObject) return FootprintVerdict::kObject;
    if (f & Costmap::kSteep) return FootprintVerdict::kSteep;
    sum += field.At(r, cc);
  }
  return FootprintVerdict::kFree;
}

}  // namespace

absl::StatusOr<std::vector<ParkingPose>> FreeReachablePoses(
    const Costmap& costmap, const fuse::SemanticMap& semantic,
    const std::vector<const fuse::SemanticRegion*>& regions, const ParkingRequest& request,
    ParkingResult& counts, const CancelToken& cancel) {
  const SiteGrid& g = costmap.grid();
  const ObjectClass cls = request.vehicle.object_class;
  const std::int32_t start_comp = costmap.Component(*g.CellAt(request.start));
  const double L = request.vehicle.length_m + 2 * request.vehicle.margin_m;
  const double W = request.vehicle.width_m + 2 * request.vehicle.margin_m;
  const int step = std::max(1, static_cast<int>(std::lround(request.lattice_step_m / g.cell_size)));
  const fuse::FusedField& field = semantic.field(cls);
  std::vector<ParkingPose> cands;
  std::vector<float> storage;
  int polled = 0;
  for (std::size_t ri = 0; ri < regions.size(); ++ri) {
    const fuse::SemanticRegion& reg = *regions[ri];
    const std::vector<Offset> offs = BoxOffsets(L, W, reg.main_axis_yaw, g.cell_size);
    const RegionMask mask = MakeRegionMask(reg, g, request.region_inset_m, storage);
    // Necessary condition (with a cell of slack): the footprint holds the disc of radius
    // W/2 around its centre, so the centre must be inset + W/2 inside the region.
    const float pre_m = static_cast<float>(request.region_inset_m + 0.5 * W - 1.5 * g.cell_size);
    for (const CellIndex& c : reg.cells) {
      if (c.row % step != 0 || c.col % step != 0) continue;
      if (++polled % 256 == 0) DIGMAP_RETURN_IF_ERROR(cancel.Check());
      ++counts.candidates;
      if (request.footprint_inside_region && mask.Edge(c.row, c.col) < pre_m) {
        ++counts.rejected_outside_region;
        continue;
      }
      double sum = 0.0;
      switch (CheckFootprint(costmap, c, offs, request.footprint_inside_region ? &mask : nullptr,
                             field, sum)) {
        case FootprintVerdict::kOffRegion:
          ++counts.rejected_outside_region;
          continue;
        case FootprintVerdict::kObject:
          ++counts.rejected_object;
          continue;
        case FootprintVerdict::kSteep:
          ++counts.rejected_steep;
          continue;
        case FootprintVerdict::kFree:
          break;
      }
      if (costmap.Component(c) != start_comp) {
        ++counts.rejected_unreachable;
        continue;
      }
      ParkingPose p;
      p.position = g.CellCenter(c);
      p.yaw = reg.main_axis_yaw;
      p.footprint = OrientedBox{p.position, L, W, p.yaw};
      p.mean_potential = static_cast<float>(sum / std::max<std::size_t>(1, offs.size()));
      p.clearance_m = costmap.Clearance(c);
      p.distance_to_start_m = std::hypot(p.position.x - request.start.x, p.position.y - request.start.y);
      p.score = p.mean_potential;
      if (request.target) {
        p.distance_to_target_m =
            std::hypot(p.position.x - request.target->x, p.position.y - request.target->y);
        p.score -= request.target_weight_per_m * p.distance_to_target_m;
      }
      p.region_index = static_cast<int>(ri);
      cands.push_back(std::move(p));
    }
  }
  return cands;
}

std::vector<ParkingPose> RankPoses(std::vector<ParkingPose> candidates, double min_separation_m,
                                   int max_results) {
  std::sort(candidates.begin(), candidates.end(), [](const ParkingPose& a, const ParkingPose& b) {
    if (a.score != b.score) return a.score > b.score;
    return a.clearance_m > b.clearance_m;
  });
  std::vector<ParkingPose> out;
  for (ParkingPose& p : candidates) {
    bool ok = true;
    for (const ParkingPose& q : out)
      if (std::hypot(p.position.x - q.position.x, p.position.y - q.position.y) < min_separation_m)
        ok = false;
    if (!ok) continue;
    out.push_back(std::move(p));
    if (static_cast<int>(out.size()) >= max_results) break;
  }
  return out;
}

absl::StatusOr<ParkingResult> SuggestParking(const Costmap& costmap,
                                             const fuse::SemanticMap& semantic,
                                             const ParkingRequest& request,
                                             const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(request.Validate());
  const SiteGrid& g = costmap.grid();
  if (semantic.grid.rows != g.rows || semantic.grid.cols != g.cols)
    return absl::InvalidArgumentError("SuggestParking: semantic map and costmap grids differ");
  const ObjectClass cls = request.vehicle.object_class;
  const std::string cname(ObjectClassName(cls));
  ParkingResult res;
  const auto regions = semantic.RegionsOf(cls);
  if (regions.empty()) {
    res.outcome = ParkingOutcome::kNoRegion;
    res.explanation = absl::StrCat("no ", cname, " area in the semantic map (", semantic.num_days,
                                   " days fused)");
    return res;
  }
  const auto start = g.CellAt(request.start);
  if (!start || costmap.IsLethal(*start)) {
    res.outcome = ParkingOutcome::kStartBlocked;
    res.explanation = start ? "the start is on or too close to an obstacle"
                            : "the start is outside the site";
    return res;
  }
  DIGMAP_ASSIGN_OR_RETURN(std::vector<ParkingPose> cands,
                          FreeReachablePoses(costmap, semantic, regions, request, res, cancel));
  if (cands.empty()) {
    const bool any_free = res.rejected_unreachable > 0;
    // (kNoFreePose also covers "the vehicle does not fit inside the area at all".)
    res.outcome = any_free ? ParkingOutcome::kNoReachablePose : ParkingOutcome::kNoFreePose;
    res.explanation = absl::StrCat(
        res.candidates, " candidate poses in ", regions.size(), " ", cname, " area(s): ",
        res.rejected_outside_region, " do not fit inside the area, ", res.rejected_object, " hit an object or the site edge, ", res.rejected_steep,
        " too steep, ", res.rejected_unreachable, " not reachable from the start");
    return res;
  }
  const std::size_t valid = cands.size();
  const double L = request.vehicle.length_m + 2 * request.vehicle.margin_m;
  const double W = request.vehicle.width_m + 2 * request.vehicle.margin_m;
  res.poses = RankPoses(std::move(cands), request.min_separation_m > 0 ? request.min_separation_m : W,
                        request.max_results);
  for (ParkingPose& p : res.poses) {
    const fuse::SemanticRegion& reg = *regions[p.region_index];
    p.reasons = absl::StrFormat(
        "inside %s area #%d (%.0f m^2, seen on %d of %d days); mean potential %.2f over the "
        "%.1f x %.1f m footprint; footprint free of objects and slopes <= %.0f deg; reachable "
        "from the start (%.1f m away); clearance %.1f m",
        cname, p.region_index, reg.area_m2, reg.days_observed, semantic.num_days, p.mean_potential,
        L, W, costmap.params().max_slope_deg, p.distance_to_start_m, p.clearance_m);
    if (request.target)
      p.reasons += absl::StrFormat("; %.1f m from the target", p.distance_to_target_m);
  }
  res.outcome = ParkingOutcome::kOk;
  res.explanation = absl::StrCat(res.poses.size(), " pose(s) from ", valid, " valid of ",
                                 res.candidates, " candidates");
  return res;
}

}  // namespace digmap::plan
