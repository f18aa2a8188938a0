// The classic site layout (layouts 0 and 1).
#include "core/sim/layout.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "core/grid/geometry.h"
#include "core/sim/rng.h"

namespace digmap::sim::internal {
namespace {

struct Frac {
  double x0, x1, y0, y1;
};

}  // namespace

AreaFrame FrameOf(const AreaDef& a) {
  if (a.hl > 0.0) return AreaFrame{a.cx, a.cy, a.yaw, a.hl, a.hw};
  return AreaFrame{a.rect.cx(), a.rect.cy(), 0.0, 0.5 * a.rect.w(), 0.5 * a.rect.h()};
}

bool AreaContains(const AreaDef& a, double x, double y, double margin) {
  const AreaFrame f = FrameOf(a);
  const double c = std::cos(f.yaw), s = std::sin(f.yaw);
  const double u = (x - f.cx) * c + (y - f.cy) * s, v = -(x - f.cx) * s + (y - f.cy) * c;
  if (std::abs(u) > f.hl + margin || std::abs(v) > f.hw + margin) return false;
  if (a.poly.size() < 3 || margin > 0.0) return true;
  Polygon poly(a.poly.begin(), a.poly.end());
  return PolygonContains(poly, WorldPoint{x, y});
}

double MaxPileHeight(const Rect& area) {
  return std::clamp(0.45 * std::min(area.w(), area.h()) * std::tan(25.0 * kPi / 180.0), 1.0, 3.5);
}
double MaxCrestHalfLength(const Rect& area) {
  return std::clamp(0.3 * std::max(area.w(), area.h()) - MaxPileHeight(area) * 2.0, 1.0, 6.0);
}

// Depth of a pit at local (x, y) for bottom depth `depth` [m] (>= 0 inside the rim).
double PitDepth(const PitDef& p, double depth, double x, double y) {
  const double run = depth / p.tan_side;
  const double hx = 0.5 * p.rect.w(), hy = 0.5 * p.rect.h();
  // Distance inside the rim (rounded corners via the min of both axes).
  const double dx = hx - std::abs(x - p.rect.cx());
  const double dy = hy - std::abs(y - p.rect.cy());
  const double inside = std::min(dx, dy);
  if (inside <= 0.0) return 0.0;
  return depth * std::min(1.0, inside / run);
}

double EmbankmentHeight(const EmbankmentDef& e, double x, double y) {
  const double run = e.height / e.tan_side;
  const double dx = 0.5 * e.rect.w() - std::abs(x - e.rect.cx());
  const double dy = 0.5 * e.rect.h() - std::abs(y - e.rect.cy());
  const double inside = std::min(dx, dy);
  if (inside <= 0.0) return 0.0;
  return e.height * std::min(1.0, inside / run);
}

void BuildClassicLayout(const SimConfig& cfg, const SiteGrid& grid, LayoutData* lay_ptr) {
  LayoutData& lay = *lay_ptr;
  lay.width = grid.width_m();
  lay.height = grid.height_m();
  lay.blocks_x = std::max(1, static_cast<int>(std::lround(lay.width / 200.0)));
  lay.blocks_y = std::max(1, static_cast<int>(std::lround(lay.height / 150.0)));
  lay.block_w = lay.width / lay.blocks_x;
  lay.block_h = lay.height / lay.blocks_y;
  Rng rng(cfg.seed, {static_cast<std::uint64_t>(cfg.layout), 0x4C41594Full});
  const bool mirror = cfg.layout == 1;
  constexpr double kRoadFy = 0.45;

  // Canonical block fractions (layout 0). Layout 1 swaps two columns and mirrors x and y.
  Frac personal{0.06, 0.20, 0.60, 0.95}, office{0.21, 0.27, 0.70, 0.90},
      material{0.30, 0.48, 0.60, 0.95}, free_zone{0.50, 0.66, 0.60, 0.95},
      cv{0.68, 0.86, 0.60, 0.95}, embank{0.88, 0.94, 0.58, 0.97};
  Frac dump{0.06, 0.30, 0.05, 0.33}, backhoe{0.34, 0.58, 0.05, 0.33}, pit{0.60, 0.82, 0.04, 0.34},
      sediment{0.84, 0.94, 0.05, 0.33};
  if (mirror) std::swap(material, cv);

  bool block_flip = false;  // per-block east-west mirror (large sites are not a tiling)
  auto to_rect = [&](const Frac& f, int bx, int by) {
    const double j = 0.008;
    Frac g{f.x0 + rng.Uniform(-j, j), f.x1 + rng.Uniform(-j, j), f.y0 + rng.Uniform(-j, j),
           f.y1 + rng.Uniform(-j, j)};
    if (block_flip) g = Frac{1.0 - g.x1, 1.0 - g.x0, g.y0, g.y1};
    if (mirror) g = Frac{1.0 - g.x1, 1.0 - g.x0, 1.0 - g.y1, 1.0 - g.y0};
    const double bx0 = bx * lay.block_w, by0 = by * lay.block_h;
    return Rect{bx0 + g.x0 * lay.block_w, by0 + g.y0 * lay.block_h, bx0 + g.x1 * lay.block_w,
                by0 + g.y1 * lay.block_h};
  };
  // Vehicles park with their length along the shorter side of the area, side by side.
  auto heading_for = [&](const Rect& r) {
    const double base = r.w() < r.h() ? 0.0 : kPi / 2;
    return base + (rng.Bernoulli(0.5) ? 0.0 : kPi);
  };

  lay.change_day = cfg.num_days >= 2 ? std::max(0, cfg.num_days / 2 - 1) : -1;
  std::int64_t static_id = 1;
  for (int by = 0; by < lay.blocks_y; ++by) {
    for (int bx = 0; bx < lay.blocks_x; ++bx) {
      const int block = by * lay.blocks_x + bx;
      // Block 0 keeps the canonical arrangement; the others vary.
      block_flip = block > 0 && rng.Bernoulli(0.5);
      const bool swap_columns = block > 0 && rng.Bernoulli(0.5);
      Frac b_material = material, b_cv = cv;
      if (swap_columns) std::swap(b_material, b_cv);
      auto add_area = [&](ObjectClass c, const Frac& f) {
        AreaDef a;
        a.cls = c;
        a.rect = to_rect(f, bx, by);
        a.block = block;
        a.row_heading = heading_for(a.rect);
        lay.areas.push_back(a);
        return lay.areas.size() - 1;
      };
      add_area(ObjectClass::kPersonalVehicle, personal);
      const std::size_t mat = add_area(ObjectClass::kConstructionMaterial, b_material);
      add_area(ObjectClass::kConstructionVehicle, b_cv);
      add_area(ObjectClass::kDumpTruck, dump);
      add_area(ObjectClass::kBackhoe, backhoe);
      add_area(ObjectClass::kSediment, sediment);
      const Rect fz = to_rect(free_zone, bx, by);
      lay.free_zones.push_back(fz);
      if (block == 0 && lay.change_day >= 0) {
        // The change event: the material yard moves into the free zone after change_day.
        AreaDef moved = lay.areas[mat];
        lay.areas[mat].last_day = lay.change_day;
        moved.rect = fz;
        moved.first_day = lay.change_day + 1;
        moved.row_heading = heading_for(fz);
        lay.areas.push_back(moved);
      }
      // Terrain features.
      PitDef p;
      p.rect = to_rect(pit, bx, by);
      p.tan_side = std::tan(rng.Uniform(17.0, 22.0) * kPi / 180.0);
      const double half_min = 0.5 * std::min(p.rect.w(), p.rect.h());
      p.max_depth = std::max(0.3, (half_min - 1.0) * p.tan_side);
      p.depth0 = std::min(rng.Uniform(1.5, 3.0), 0.7 * p.max_depth);
      p.rate = rng.Uniform(0.02, 0.05);
      lay.pits.push_back(p);
      EmbankmentDef e;
      e.rect = to_rect(embank, bx, by);
      e.tan_side = std::tan(rng.Uniform(17.0, 22.0) * kPi / 180.0);
      e.height = std::min(rng.Uniform(1.5, 2.5),
                          0.5 * std::min(e.rect.w(), e.rect.h()) * e.tan_side * 0.9);
      lay.embankments.push_back(e);
      // Fixed things: the site office with toilets beside it, poles along the road.
      const Rect of = to_rect(office, bx, by);
      Rng srng(cfg.seed, {static_cast<std::uint64_t>(cfg.layout), static_cast<std::uint64_t>(block),
                          0x5354ull});
      StaticDef o{MakeSiteOffice(srng), of.cx(), of.cy() + 0.15 * of.h(), kPi / 2, static_id++};
      lay.statics.push_back(o);
      for (int t = 0; t < 2; ++t) {
        lay.statics.push_back(StaticDef{MakeToilet(srng), of.cx() + (t == 0 ? -0.6 : 0.6),
                                        of.y0 + 0.15 * of.h(), 0.0, static_id++});
      }
      const double road_y =
          mirror ? (by + 1.0 - kRoadFy) * lay.block_h : (by + kRoadFy) * lay.block_h;
      const int num_poles = std::max(2, static_cast<int>(lay.block_w / 50.0));
      for (int k = 0; k < num_poles; ++k) {
        const double px = bx * lay.block_w + (k + 0.5) * lay.block_w / num_poles;
        const double side = (k % 2 == 0) ? 1.0 : -1.0;
        lay.statics.push_back(StaticDef{MakePole(srng), px, road_y + side * (kRoadWidth / 2 + 1.2),
                                        0.0, static_id++});
      }
    }
  }
  // Fences beside the entrance and bushes along the west and east edges.
  const double road0 = mirror ? (1.0 - kRoadFy) * lay.block_h : kRoadFy * lay.block_h;
  {
    Rng frng(cfg.seed, {static_cast<std::uint64_t>(cfg.layout), 0x46454E43ull});
    const double ex = mirror ? lay.width - 1.0 : 1.0;
    const double len = std::min(8.0, 0.2 * lay.block_h);
    for (double side : {1.0, -1.0}) {
      const double fy = road0 + side * (kRoadWidth / 2 + 1.0 + 0.5 * len);
      lay.statics.push_back(StaticDef{MakeFence(frng, len), ex, fy, kPi / 2, static_id++});
    }
  }
  // Roads: one per block row, across the whole site, and the serpentine route.
  for (int by = 0; by < lay.blocks_y; ++by) {
    const double y = mirror ? (by + 1.0 - kRoadFy) * lay.block_h : (by + kRoadFy) * lay.block_h;
    lay.roads.push_back({WorldPoint{0.0, y}, WorldPoint{lay.width, y}});
  }
  const double conn = 0.025 * lay.block_w;
  for (int by = 0; by < lay.blocks_y; ++by) {
    const double y = lay.roads[by][0].y;
    const bool eastward = (by % 2 == 0) != mirror;
    const double xa =
        by == 0 ? (mirror ? lay.width - 0.5 : 0.5) : (eastward ? conn : lay.width - conn);
    const double xb = eastward ? lay.width - conn : conn;
    lay.route.push_back({xa, y});
    lay.route.push_back({xb, y});
  }
  for (int by = 0; by + 1 < lay.blocks_y; ++by) {
    const double x = lay.route[2 * by + 1].x;
    lay.roads.push_back({WorldPoint{x, lay.roads[by][0].y}, WorldPoint{x, lay.roads[by + 1][0].y}});
  }
  lay.flight_offset = rng.Uniform(0.0, kFlightLineSpacing);
  for (int i = 0; i < 8; ++i) lay.edge_phase.push_back(rng.Uniform(0.0, 2 * kPi));
}

}  // namespace digmap::sim::internal
