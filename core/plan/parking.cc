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
  const std::int32_t start_comp = costmap.Component(*start);
  const double L = request.vehicle.length_m + 2 * request.vehicle.margin_m;
  const double W = request.vehicle.width_m + 2 * request.vehicle.margin_m;
  const int step = std::max(1, static_cast<int>(std::lround(request.lattice_step_m / g.cell_size)));
  const fuse::FusedField& field = semantic.field(cls);
  const std::int64_t stride = costmap.stride();
  const std::uint8_t* flags = costmap.padded_flags();

  std::vector<ParkingPose> cands;
  std::vector<float> edge_m;
  int polled = 0;
  for (std::size_t ri = 0; ri < regions.size(); ++ri) {
    const fuse::SemanticRegion& reg = *regions[ri];
    const std::vector<Offset> offs = BoxOffsets(L, W, reg.main_axis_yaw, g.cell_size);
    // Region membership mask over its bounding box.
    int br0 = g.rows, bc0 = g.cols, br1 = -1, bc1 = -1;
    for (const CellIndex& c : reg.cells) {
      br0 = std::min(br0, c.row);
      bc0 = std::min(bc0, c.col);
      br1 = std::max(br1, c.row);
      bc1 = std::max(bc1, c.col);
    }
    // Distance to the region's edge over its bounding box (-1 outside the region).
    const int bw = bc1 - bc0 + 1, bh = br1 - br0 + 1;
    edge_m.assign(static_cast<std::size_t>(bh) * bw, -1.0f);
    for (std::size_t i = 0; i < reg.cells.size(); ++i) {
      const CellIndex& c = reg.cells[i];
      edge_m[static_cast<std::size_t>(c.row - br0) * bw + (c.col - bc0)] =
          i < reg.edge_distance_m.size() ? reg.edge_distance_m[i] : static_cast<float>(g.cell_size);
    }
    // A cell whose centre is >= inset from the nearest outside cell centre; an inset of 0
    // still requires a region cell.
    const float min_edge = static_cast<float>(std::max(request.region_inset_m, 0.5 * g.cell_size));
    auto inside = [&](int r, int cc) {
      return r >= br0 && r <= br1 && cc >= bc0 && cc <= bc1 &&
             edge_m[static_cast<std::size_t>(r - br0) * bw + (cc - bc0)] >= min_edge;
    };
    // Necessary condition (with a cell of slack): the footprint holds the disc of radius
    // W/2 around its centre, so the centre must be inset + W/2 inside the region.
    const float pre_m = static_cast<float>(request.region_inset_m + 0.5 * W - 1.5 * g.cell_size);
    for (const CellIndex& c : reg.cells) {
      if (c.row % step != 0 || c.col % step != 0) continue;
      if (++polled % 256 == 0) DIGMAP_RETURN_IF_ERROR(cancel.Check());
      ++res.candidates;
      if (request.footprint_inside_region &&
          edge_m[static_cast<std::size_t>(c.row - br0) * bw + (c.col - bc0)] < pre_m) {
        ++res.rejected_outside_region;
        continue;
      }
      // Footprint must lie in the grid and be free of objects and steep ground.
      bool object = false, steep = false, outside = false, off_region = false;
      double sum = 0.0;
      const std::int64_t pc = costmap.Padded(c);
      for (const Offset& o : offs) {
        const int r = c.row + o.dr, cc = c.col + o.dc;
        if (r < 0 || r >= g.rows || cc < 0 || cc >= g.cols) {
          outside = true;
          break;
        }
        if (request.footprint_inside_region && !inside(r, cc)) {
          off_region = true;
          break;
        }
        const std::uint8_t f = flags[pc + o.dr * stride + o.dc];
        if (f & Costmap::kObject) {
          object = true;
          break;
        }
        if (f & Costmap::kSteep) {
          steep = true;
          break;
        }
        sum += field.At(r, cc);
      }
      if (off_region) {
        ++res.rejected_outside_region;
        continue;
      }
      if (outside || object) {
        ++res.rejected_object;
        continue;
      }
      if (steep) {
        ++res.rejected_steep;
        continue;
      }
      if (costmap.Component(c) != start_comp) {
        ++res.rejected_unreachable;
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
  std::sort(cands.begin(), cands.end(), [](const ParkingPose& a, const ParkingPose& b) {
    if (a.score != b.score) return a.score > b.score;
    return a.clearance_m > b.clearance_m;
  });
  const double sep = request.min_separation_m > 0 ? request.min_separation_m : W;
  for (ParkingPose& p : cands) {
    bool ok = true;
    for (const ParkingPose& q : res.poses)
      if (std::hypot(p.position.x - q.position.x, p.position.y - q.position.y) < sep) ok = false;
    if (!ok) continue;
    const fuse::SemanticRegion& reg = *regions[p.region_index];
    p.reasons = absl::StrFormat(
        "inside %s area #%d (%.0f m^2, seen on %d of %d days); mean potential %.2f over the "
        "%.1f x %.1f m footprint; footprint free of objects and slopes <= %.0f deg; reachable "
        "from the start (%.1f m away); clearance %.1f m",
        cname, p.region_index, reg.area_m2, reg.days_observed, semantic.num_days, p.mean_potential,
        L, W, costmap.params().max_slope_deg, p.distance_to_start_m, p.clearance_m);
    if (request.target)
      p.reasons += absl::StrFormat("; %.1f m from the target", p.distance_to_target_m);
    res.poses.push_back(std::move(p));
    if (static_cast<int>(res.poses.size()) >= request.max_results) break;
  }
  res.outcome = ParkingOutcome::kOk;
  res.explanation = absl::StrCat(res.poses.size(), " pose(s) from ", cands.size(), " valid of ",
                                 res.candidates, " candidates");
  return res;
}

}  // namespace digmap::plan
