// Parking suggestion.
#include "core/plan/parking.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/common/status_macros.h"
#include "core/fuse/edt.h"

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
  if (!(boxed_in_search_m >= 0.0 && boxed_in_search_m <= 1000.0))
    return absl::InvalidArgumentError("ParkingRequest.boxed_in_search_m must be in [0, 1000] m");
  if (!(around_area_m >= 0.0 && around_area_m <= 10000.0) ||
      !(around_area_weight_per_m >= 0.0 && std::isfinite(around_area_weight_per_m)))
    return absl::InvalidArgumentError(
        "ParkingRequest: around_area_m must be in [0, 10000] m, its weight >= 0");
  return absl::OkStatus();
}

std::string_view PlacementName(ParkingPose::Placement p) {
  switch (p) {
    case ParkingPose::Placement::kInsideArea: return "inside_area";
    case ParkingPose::Placement::kCentreInArea: return "centre_in_area";
    case ParkingPose::Placement::kOutsideArea: return "outside_area";
  }
  return "unknown";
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

// What both candidate searches share: the start's reachability component, the footprint
// (vehicle + margin), the lattice step in cells and the class's field.
struct Search {
  std::int32_t start_comp = 0;
  double length = 0.0, width = 0.0;  // [m]
  int step = 1;                      // [cells]
  const fuse::FusedField* field = nullptr;
};

Search MakeSearch(const Costmap& costmap, const fuse::SemanticMap& semantic,
                  const ParkingRequest& request) {
  const SiteGrid& g = costmap.grid();
  Search s;
  s.start_comp = costmap.Component(*g.CellAt(request.start));
  s.length = request.vehicle.length_m + 2 * request.vehicle.margin_m;
  s.width = request.vehicle.width_m + 2 * request.vehicle.margin_m;
  s.step = std::max(1, static_cast<int>(std::lround(request.lattice_step_m / g.cell_size)));
  s.field = &semantic.field(request.vehicle.object_class);
  return s;
}

// A free, reachable pose at `cell`: geometry, potential, clearance, distances, and the score
// mean potential - penalty (- the target term).
ParkingPose MakePose(const Costmap& costmap, const ParkingRequest& request, const Search& s,
                     CellIndex cell, double yaw, double mean_potential, double penalty) {
  ParkingPose p;
  p.position = costmap.grid().CellCenter(cell);
  p.yaw = yaw;
  p.footprint = OrientedBox{p.position, s.length, s.width, p.yaw};
  p.mean_potential = static_cast<float>(mean_potential);
  p.clearance_m = costmap.Clearance(cell);
  p.distance_to_start_m = std::hypot(p.position.x - request.start.x, p.position.y - request.start.y);
  p.score = p.mean_potential - penalty;
  if (request.target) {
    p.distance_to_target_m =
        std::hypot(p.position.x - request.target->x, p.position.y - request.target->y);
    p.score -= request.target_weight_per_m * p.distance_to_target_m;
  }
  return p;
}

}  // namespace

absl::StatusOr<std::vector<ParkingPose>> FreeReachablePoses(
    const Costmap& costmap, const fuse::SemanticMap& semantic,
    const std::vector<const fuse::SemanticRegion*>& regions, const ParkingRequest& request,
    ParkingResult& counts, const CancelToken& cancel) {
  const SiteGrid& g = costmap.grid();
  const Search search = MakeSearch(costmap, semantic, request);
  const std::int32_t start_comp = search.start_comp;
  const double L = search.length, W = search.width;
  const int step = search.step;
  const fuse::FusedField& field = *search.field;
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
      ParkingPose p = MakePose(costmap, request, search, c, reg.main_axis_yaw,
                               sum / static_cast<double>(std::max<std::size_t>(1, offs.size())),
                               0.0);
      p.region_index = static_cast<int>(ri);
      cands.push_back(std::move(p));
    }
  }
  return cands;
}

absl::StatusOr<std::vector<ParkingPose>> AroundAreaPoses(
    const Costmap& costmap, const fuse::SemanticMap& semantic,
    const std::vector<const fuse::SemanticRegion*>& regions, const ParkingRequest& request,
    ParkingResult& counts, const CancelToken& cancel) {
  const SiteGrid& g = costmap.grid();
  const Search search = MakeSearch(costmap, semantic, request);
  const std::int32_t start_comp = search.start_comp;
  const double L = search.length, W = search.width;
  const int step = search.step;
  const fuse::FusedField& field = *search.field;
  // The search window: the regions' bounding box grown by around_area_m (the site without
  // regions), and each window cell's distance to the nearest region cell and that region.
  int r0 = 0, c0 = 0, r1 = g.rows - 1, c1 = g.cols - 1;
  if (!regions.empty()) {
    r0 = g.rows;
    c0 = g.cols;
    r1 = c1 = -1;
    for (const fuse::SemanticRegion* reg : regions) {
      for (const CellIndex& c : reg->cells) {
        r0 = std::min(r0, c.row);
        c0 = std::min(c0, c.col);
        r1 = std::max(r1, c.row);
        c1 = std::max(c1, c.col);
      }
    }
    const int grow = static_cast<int>(std::ceil(request.around_area_m / g.cell_size));
    r0 = std::max(0, r0 - grow);
    c0 = std::max(0, c0 - grow);
    r1 = std::min(g.rows - 1, r1 + grow);
    c1 = std::min(g.cols - 1, c1 + grow);
  }
  const int wr = r1 - r0 + 1, wc = c1 - c0 + 1;
  if (wr <= 0 || wc <= 0) return std::vector<ParkingPose>{};
  std::vector<float> dist2;
  std::vector<std::int16_t> owner;  // region index of the nearest region cell (by a seed map)
  if (!regions.empty()) {
    std::vector<std::uint8_t> seed(static_cast<std::size_t>(wr) * wc, 0);
    for (const fuse::SemanticRegion* reg : regions) {
      for (const CellIndex& c : reg->cells) seed[static_cast<std::size_t>(c.row - r0) * wc + (c.col - c0)] = 1;
    }
    DIGMAP_RETURN_IF_ERROR(cancel.Check());
    fuse::EdtWorkspace edt;
    edt.SquaredEdt(seed.data(), wr, wc, dist2);
  }
  // Yaws: along and across each region's main axis (or the grid axes without regions).
  std::vector<double> yaws;
  for (const fuse::SemanticRegion* reg : regions) {
    yaws.push_back(reg->main_axis_yaw);
    yaws.push_back(reg->main_axis_yaw + 0.5 * M_PI);
    if (yaws.size() >= 8) break;  // the largest regions' axes; enough directions
  }
  if (yaws.empty()) yaws = {0.0, 0.5 * M_PI};
  std::vector<std::vector<Offset>> offs;
  for (double y : yaws) offs.push_back(BoxOffsets(L, W, y, g.cell_size));
  const double max_dist = request.around_area_m;
  const float need_clear = static_cast<float>(0.5 * request.vehicle.width_m);
  std::vector<ParkingPose> cands;
  int polled = 0;
  for (int r = r0 - r0 % step + (r0 % step ? step : 0); r <= r1; r += step) {
    for (int c = c0 - c0 % step + (c0 % step ? step : 0); c <= c1; c += step) {
      if (++polled % 1024 == 0) DIGMAP_RETURN_IF_ERROR(cancel.Check());
      const CellIndex cell{r, c};
      double d_m = 0.0;
      if (!dist2.empty()) {
        d_m = std::sqrt(dist2[static_cast<std::size_t>(r - r0) * wc + (c - c0)]) * g.cell_size;
        if (d_m > max_dist) continue;
      }
      // Cheap necessary conditions first: reachable, and no obstacle within the half-width.
      if (costmap.IsLethal(cell) || costmap.Component(cell) != start_comp) continue;
      if (costmap.Clearance(cell) < need_clear) continue;
      ++counts.candidates;
      double best_sum = -1.0;
      std::size_t best_yaw = 0;
      for (std::size_t k = 0; k < yaws.size(); ++k) {
        double sum = 0.0;
        const FootprintVerdict v = CheckFootprint(costmap, cell, offs[k], nullptr, field, sum);
        if (v == FootprintVerdict::kObject) {
          ++counts.rejected_object;
        } else if (v == FootprintVerdict::kSteep) {
          ++counts.rejected_steep;
        } else if (sum > best_sum) {
          best_sum = sum;
          best_yaw = k;
        }
      }
      if (best_sum < 0.0) continue;
      ParkingPose p = MakePose(
          costmap, request, search, cell, yaws[best_yaw],
          best_sum / static_cast<double>(std::max<std::size_t>(1, offs[best_yaw].size())),
          request.around_area_weight_per_m * d_m);
      p.placement = ParkingPose::Placement::kOutsideArea;
      p.distance_to_area_m = d_m;
      p.region_index = -1;  // the nearest region is found for the poses kept (SuggestParking)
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

namespace {

// The free cell nearest to `from` within `radius_m` that lies on the largest free component
// of the costmap (nullopt when `from` is on it already or none is that close).
std::optional<CellIndex> NearestOnLargestFreeGround(const Costmap& costmap, CellIndex from,
                                                    double radius_m) {
  const SiteGrid& g = costmap.grid();
  std::map<std::int32_t, std::int64_t> sizes;
  for (int r = 0; r < g.rows; ++r) {
    for (int c = 0; c < g.cols; ++c) {
      const std::int32_t k = costmap.Component({r, c});
      if (k > 0) ++sizes[k];
    }
  }
  std::int32_t largest = 0;
  std::int64_t most = 0;
  for (const auto& [k, n] : sizes) {
    if (n > most) largest = k, most = n;
  }
  if (largest == 0 || costmap.Component(from) == largest) return std::nullopt;
  const int reach = static_cast<int>(std::ceil(radius_m / g.cell_size));
  std::optional<CellIndex> best;
  double best_d2 = std::numeric_limits<double>::infinity();
  for (int dr = -reach; dr <= reach; ++dr) {
    for (int dc = -reach; dc <= reach; ++dc) {
      const CellIndex c{from.row + dr, from.col + dc};
      const double d2 = static_cast<double>(dr) * dr + static_cast<double>(dc) * dc;
      if (d2 >= best_d2 || d2 * g.cell_size * g.cell_size > radius_m * radius_m) continue;
      if (!g.Contains(c) || costmap.Component(c) != largest) continue;
      best = c;
      best_d2 = d2;
    }
  }
  return best;
}

}  // namespace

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
  if (regions.empty() && (!request.allow_outside_area || semantic.field(cls).empty())) {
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
  // Inside the area, then with only the centre inside it, then around it.
  std::string fallback;
  if (cands.empty() && request.footprint_inside_region && !regions.empty()) {
    ParkingRequest centre = request;
    centre.footprint_inside_region = false;
    ParkingResult tier2;
    DIGMAP_ASSIGN_OR_RETURN(cands,
                            FreeReachablePoses(costmap, semantic, regions, centre, tier2, cancel));
    for (ParkingPose& p : cands) p.placement = ParkingPose::Placement::kCentreInArea;
    if (!cands.empty()) {
      fallback = absl::StrCat("no ", absl::StrFormat("%.1f x %.1f m", request.vehicle.length_m + 2 * request.vehicle.margin_m, request.vehicle.width_m + 2 * request.vehicle.margin_m), " footprint fits inside the ", cname, " area (",
                              res.rejected_outside_region, " of ", res.candidates,
                              " candidates leave it); poses with their centre in it");
    }
  }
  if (cands.empty() && request.allow_outside_area) {
    ParkingResult tier3;
    DIGMAP_ASSIGN_OR_RETURN(cands,
                            AroundAreaPoses(costmap, semantic, regions, request, tier3, cancel));
    if (!cands.empty()) {
      fallback = regions.empty()
                     ? absl::StrCat("no ", cname, " area yet; poses ranked by the ", cname,
                                    " potential over the site")
                     : absl::StrCat("no free reachable pose inside the ", cname, " area (",
                                    res.candidates, " candidates: ", res.rejected_outside_region,
                                    " too close to its edge, ", res.rejected_object,
                                    " on an object, ", res.rejected_steep, " too steep, ",
                                    res.rejected_unreachable,
                                    " not reachable); poses within ", request.around_area_m,
                                    " m of it, ranked by potential and distance to it");
    } else {
      res.candidates += tier3.candidates;
      res.rejected_object += tier3.rejected_object;
      res.rejected_steep += tier3.rejected_steep;
    }
  }
  if (cands.empty() && res.rejected_unreachable > 0 && request.boxed_in_search_m > 0) {
    // Boxed in: again from the nearest cell of the largest free ground (once).
    if (const auto open = NearestOnLargestFreeGround(costmap, *start, request.boxed_in_search_m)) {
      ParkingRequest moved = request;
      moved.start = g.CellCenter(*open);
      moved.boxed_in_search_m = 0.0;
      DIGMAP_ASSIGN_OR_RETURN(ParkingResult again, SuggestParking(costmap, semantic, moved, cancel));
      if (again.outcome == ParkingOutcome::kOk) {
        const double d = std::hypot(moved.start.x - request.start.x, moved.start.y - request.start.y);
        const std::string why = absl::StrFormat(
            "the start is boxed in (no free pose reachable from it); from (%.1f, %.1f), %.1f m "
            "away on the site's open ground, reachable once the vehicles around the start move",
            moved.start.x, moved.start.y, d);
        again.boxed_in_start = moved.start;
        again.explanation = absl::StrCat(why, ": ", again.explanation);
        for (ParkingPose& p : again.poses) p.reasons = absl::StrCat(p.reasons, "; ", why);
        return again;
      }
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
  const std::size_t valid = cands.size();
  const double L = request.vehicle.length_m + 2 * request.vehicle.margin_m;
  const double W = request.vehicle.width_m + 2 * request.vehicle.margin_m;
  res.poses = RankPoses(std::move(cands), request.min_separation_m > 0 ? request.min_separation_m : W,
                        request.max_results);
  for (ParkingPose& p : res.poses) {
    if (p.region_index < 0 && !regions.empty()) {
      double best = std::numeric_limits<double>::infinity();
      for (std::size_t ri = 0; ri < regions.size(); ++ri) {
        for (const CellIndex& c : regions[ri]->cells) {
          const WorldPoint q = g.CellCenter(c);
          const double d = std::hypot(q.x - p.position.x, q.y - p.position.y);
          if (d < best) {
            best = d;
            p.region_index = static_cast<int>(ri);
          }
        }
      }
    }
    std::string where;
    if (p.region_index >= 0) {
      const fuse::SemanticRegion& reg = *regions[p.region_index];
      where = absl::StrFormat(
          "%s %s area #%d (%.0f m^2, seen on %d of %d days)",
          p.placement == ParkingPose::Placement::kInsideArea     ? "inside"
          : p.placement == ParkingPose::Placement::kCentreInArea ? "centre inside"
                                                                 : absl::StrFormat("%.1f m outside", p.distance_to_area_m),
          cname, p.region_index, reg.area_m2, reg.days_observed, semantic.num_days);
    } else {
      where = absl::StrCat("no ", cname, " area yet");
    }
    p.reasons = absl::StrFormat(
        "%s; mean potential %.2f over the %.1f x %.1f m footprint; footprint free of objects "
        "and slopes <= %.0f deg; reachable from the start (%.1f m away); clearance %.1f m",
        where, p.mean_potential, L, W, costmap.params().max_slope_deg, p.distance_to_start_m,
        p.clearance_m);
    if (request.target)
      p.reasons += absl::StrFormat("; %.1f m from the target", p.distance_to_target_m);
  }
  res.outcome = ParkingOutcome::kOk;
  res.explanation = absl::StrCat(res.poses.size(), " pose(s) from ", valid, " valid of ",
                                 res.candidates, " candidates");
  if (!fallback.empty()) res.explanation = absl::StrCat(fallback, ": ", res.explanation);
  return res;
}

}  // namespace digmap::plan
