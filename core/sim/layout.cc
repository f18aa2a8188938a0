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

// ---------------------------------------------------------------------------------------------
// The randomized layout.
namespace digmap::sim::internal {
namespace {

bool FramesOverlap(const AreaFrame& a, const AreaFrame& b, double margin) {
  const double dx = b.cx - a.cx, dy = b.cy - a.cy;
  const double ca = std::cos(a.yaw), sa = std::sin(a.yaw), cb = std::cos(b.yaw),
               sb = std::sin(b.yaw);
  const double ha[2] = {a.hl + 0.5 * margin, a.hw + 0.5 * margin};
  const double hb[2] = {b.hl + 0.5 * margin, b.hw + 0.5 * margin};
  const double axes[4][2] = {{ca, sa}, {-sa, ca}, {cb, sb}, {-sb, cb}};
  for (const auto& ax : axes) {
    const double ra =
        ha[0] * std::abs(ax[0] * ca + ax[1] * sa) + ha[1] * std::abs(-ax[0] * sa + ax[1] * ca);
    const double rb =
        hb[0] * std::abs(ax[0] * cb + ax[1] * sb) + hb[1] * std::abs(-ax[0] * sb + ax[1] * cb);
    if (std::abs(dx * ax[0] + dy * ax[1]) > ra + rb) return false;
  }
  return true;
}

AreaFrame SegmentFrame(WorldPoint a, WorldPoint b, double half_width) {
  const double len = std::hypot(b.x - a.x, b.y - a.y);
  return AreaFrame{0.5 * (a.x + b.x), 0.5 * (a.y + b.y), std::atan2(b.y - a.y, b.x - a.x),
                   0.5 * len + half_width, half_width};
}

Rect BoundsOf(const AreaFrame& f) {
  const double c = std::abs(std::cos(f.yaw)), s = std::abs(std::sin(f.yaw));
  const double ex = f.hl * c + f.hw * s, ey = f.hl * s + f.hw * c;
  return Rect{f.cx - ex, f.cy - ey, f.cx + ex, f.cy + ey};
}

WorldPoint FramePoint(const AreaFrame& f, double u, double v) {
  const double c = std::cos(f.yaw), s = std::sin(f.yaw);
  return {f.cx + u * c - v * s, f.cy + u * s + v * c};
}

}  // namespace

void BuildRandomLayout(const SimConfig& cfg, const SiteGrid& grid, LayoutData* lay_ptr) {
  LayoutData& lay = *lay_ptr;
  lay.width = grid.width_m();
  lay.height = grid.height_m();
  lay.blocks_x = std::max(1, static_cast<int>(std::lround(lay.width / 200.0)));
  lay.blocks_y = std::max(1, static_cast<int>(std::lround(lay.height / 150.0)));
  lay.block_w = lay.width / lay.blocks_x;
  lay.block_h = lay.height / lay.blocks_y;
  lay.change_day = cfg.num_days >= 2 ? std::max(0, cfg.num_days / 2 - 1) : -1;
  Rng rng(cfg.seed, {2, 0x524C4159ull});
  lay.road_width = rng.Uniform(5.0, 10.0);
  if (lay.block_h < 100.0) lay.road_width = std::min(lay.road_width, 6.0);
  const double hw_road = 0.5 * lay.road_width;
  const bool from_east = rng.Bernoulli(0.5);
  // Trunk roads: one per block row across the site, bent at every block.
  std::vector<std::vector<WorldPoint>> trunks;
  for (int by = 0; by < lay.blocks_y; ++by) {
    std::vector<WorldPoint> t;
    const double base = by * lay.block_h + rng.Uniform(0.32, 0.68) * lay.block_h;
    for (int k = 0; k <= 2 * lay.blocks_x; ++k) {
      const double x = lay.width * k / (2.0 * lay.blocks_x);
      const double y = std::clamp(base + rng.Uniform(-0.1, 0.1) * lay.block_h,
                                  by * lay.block_h + 0.2 * lay.block_h,
                                  (by + 1) * lay.block_h - 0.2 * lay.block_h);
      t.push_back({x, y});
    }
    trunks.push_back(t);
    lay.roads.push_back(t);
  }
  // The route: a serpentine along the trunks from the entrance.
  const double conn = std::min(0.025 * lay.block_w, 4.0) + hw_road;
  for (int by = 0; by < lay.blocks_y; ++by) {
    std::vector<WorldPoint> t = trunks[by];
    const bool eastward = (by % 2 == 0) != from_east;
    if (!eastward) std::reverse(t.begin(), t.end());
    t.front().x =
        by == 0 ? (from_east ? lay.width - 0.5 : 0.5) : (eastward ? conn : lay.width - conn);
    t.back().x = eastward ? lay.width - conn : conn;
    for (const WorldPoint& p : t) lay.route.push_back(p);
    if (by + 1 < lay.blocks_y) {
      const double x = t.back().x;
      std::vector<WorldPoint> next = trunks[by + 1];
      const double y1 = eastward ? next.back().y : next.front().y;
      lay.roads.push_back({t.back(), WorldPoint{x, y1}});
    }
  }
  std::vector<AreaFrame> corridors;
  for (const auto& road : lay.roads)
    for (std::size_t k = 0; k + 1 < road.size(); ++k)
      corridors.push_back(SegmentFrame(road[k], road[k + 1],
                                       hw_road + 0.5 + 2.0 * std::min(1.0, lay.block_h / 150.0)));
  // Zones per block.
  struct ZoneSpec {
    int type;  // ObjectClass index, or 10 pit, 11 fill, 12 strip, 13 free, 14 next pit
    double w0, w1, h0, h1;
  };
  constexpr int kPit = 10, kFill = 11, kStrip = 12, kFree = 13, kNextPit = 14;
  const std::vector<ZoneSpec> specs = {
      {kPit, 22, 45, 18, 35},
      {static_cast<int>(ToIndex(ObjectClass::kBackhoe)), 20, 40, 14, 30},
      {static_cast<int>(ToIndex(ObjectClass::kSediment)), 14, 32, 12, 28},
      {static_cast<int>(ToIndex(ObjectClass::kDumpTruck)), 24, 50, 14, 30},
      {static_cast<int>(ToIndex(ObjectClass::kPersonalVehicle)), 20, 45, 14, 30},
      {static_cast<int>(ToIndex(ObjectClass::kConstructionMaterial)), 20, 45, 14, 32},
      {static_cast<int>(ToIndex(ObjectClass::kConstructionVehicle)), 20, 42, 14, 30},
      {kFill, 18, 36, 12, 26},
      {kFree, 18, 36, 14, 28},
      {kStrip, 40, 80, 7, 12},
      {kNextPit, 16, 30, 14, 24},
  };
  const double scale = std::min(1.0, std::min(lay.block_w / 200.0, lay.block_h / 150.0));
  const double gap = 1.0 + 3.0 * scale;  // between zones [m]
  std::int64_t static_id = 1;
  for (int by = 0; by < lay.blocks_y; ++by) {
    for (int bx = 0; bx < lay.blocks_x; ++bx) {
      const int block = by * lay.blocks_x + bx;
      const Rect b{bx * lay.block_w, by * lay.block_h, (bx + 1) * lay.block_w,
                   (by + 1) * lay.block_h};
      const double trunk_yaw = std::atan2(trunks[by].back().y - trunks[by].front().y,
                                          trunks[by].back().x - trunks[by].front().x);
      std::vector<AreaFrame> placed;
      AreaFrame pit_frame{}, park_frame{}, material_frame{};
      bool have_pit = false, have_park = false, have_material = false;
      std::size_t material_area = 0;
      for (const ZoneSpec& z : specs) {
        if (z.type == kNextPit && (block != 0 || lay.change_day < 0 || cfg.num_days < 3)) continue;
        bool done = false;
        for (int attempt = 0; attempt < 400 && !done; ++attempt) {
          const double shrink = attempt < 200 ? 1.0 : attempt < 300 ? 0.75 : 0.5;
          AreaFrame f;
          f.hl = 0.5 * rng.Uniform(z.w0, z.w1) * scale * shrink;
          f.hw = 0.5 * rng.Uniform(z.h0, z.h1) * scale * shrink;
          const bool earthwork = z.type >= kPit && z.type != kFree;
          f.yaw = (earthwork && cfg.terrain_family == 0) ? 0.0
                  : rng.Bernoulli(0.6)                   ? trunk_yaw + rng.Uniform(-0.3, 0.3)
                                                         : rng.Uniform(-kPi / 2, kPi / 2);
          if (earthwork && cfg.terrain_family == 0) f.yaw = 0.0;
          // Backhoes and sediment go beside the pit when there is one.
          if (have_pit && attempt < 150 &&
              (z.type == static_cast<int>(ToIndex(ObjectClass::kBackhoe)) ||
               z.type == static_cast<int>(ToIndex(ObjectClass::kSediment)))) {
            const double a = rng.Uniform(-kPi, kPi);
            const double d = std::max(pit_frame.hl, pit_frame.hw) + std::max(f.hl, f.hw) +
                             rng.Uniform(3.0, 10.0);
            f.cx = pit_frame.cx + d * std::cos(a), f.cy = pit_frame.cy + d * std::sin(a);
          } else {
            f.cx = rng.Uniform(b.x0, b.x1), f.cy = rng.Uniform(b.y0, b.y1);
          }
          const Rect bb = BoundsOf(f);
          const double edge = 0.5 + 1.5 * scale;
          if (bb.x0 < b.x0 + edge || bb.y0 < b.y0 + edge || bb.x1 > b.x1 - edge ||
              bb.y1 > b.y1 - edge)
            continue;
          bool ok = true;
          for (const AreaFrame& c : corridors) ok = ok && !FramesOverlap(f, c, 1.0);
          for (const AreaFrame& o : placed) ok = ok && !FramesOverlap(f, o, gap);
          if (!ok) continue;
          placed.push_back(f);
          done = true;
          if (z.type < kPit) {
            AreaDef a;
            a.cls = static_cast<ObjectClass>(z.type);
            a.rect = bb;
            a.block = block;
            a.cx = f.cx, a.cy = f.cy, a.yaw = f.yaw, a.hl = f.hl, a.hw = f.hw;
            a.row_heading = f.yaw + (f.hl >= f.hw ? kPi / 2 : 0.0);
            if (rng.Bernoulli(0.35)) {
              // A polygon: the rectangle with one or two corners cut.
              const double cu = rng.Uniform(0.15, 0.4), cv = rng.Uniform(0.15, 0.4);
              const int cut1 = rng.Int(0, 3), cut2 = rng.Bernoulli(0.5) ? (cut1 + 2) % 4 : -1;
              static constexpr double kSign[4][2] = {{1, 1}, {-1, 1}, {-1, -1}, {1, -1}};
              for (int k = 0; k < 4; ++k) {
                const double su = kSign[k][0], sv = kSign[k][1];
                if (k == cut1 || k == cut2) {
                  // Counter-clockwise order: first the point on the incoming edge.
                  const bool u_first = (k % 2 == 0);
                  const WorldPoint p1 = FramePoint(f, su * f.hl * (u_first ? 1.0 : 1.0 - 2 * cu),
                                                   sv * f.hw * (u_first ? 1.0 - 2 * cv : 1.0));
                  const WorldPoint p2 = FramePoint(f, su * f.hl * (u_first ? 1.0 - 2 * cu : 1.0),
                                                   sv * f.hw * (u_first ? 1.0 : 1.0 - 2 * cv));
                  a.poly.push_back(p1);
                  a.poly.push_back(p2);
                } else {
                  a.poly.push_back(FramePoint(f, su * f.hl, sv * f.hw));
                }
              }
            }
            lay.areas.push_back(a);
            if (a.cls == ObjectClass::kPersonalVehicle) park_frame = f, have_park = true;
            if (a.cls == ObjectClass::kConstructionMaterial) {
              material_frame = f, have_material = true;
              material_area = lay.areas.size() - 1;
            }
          } else if (z.type == kNextPit) {
            lay.next_pits.push_back(f);
          } else if (z.type == kPit) {
            pit_frame = f, have_pit = true;
            lay.pit_frames.push_back(f);
            {
              PitDef p;
              p.rect = bb;
              p.tan_side = std::tan(rng.Uniform(17.0, 22.0) * kPi / 180.0);
              p.max_depth = std::max(0.3, (std::min(f.hl, f.hw) - 1.0) * p.tan_side);
              p.depth0 = std::min(rng.Uniform(1.5, 3.0), 0.7 * p.max_depth);
              p.rate = rng.Uniform(0.02, 0.05);
              lay.pits.push_back(p);
            }
          } else if (z.type == kFill) {
            lay.fills.push_back(f);
            EmbankmentDef e;
            e.rect = bb;
            e.tan_side = std::tan(rng.Uniform(17.0, 22.0) * kPi / 180.0);
            e.height = std::min(rng.Uniform(1.5, 2.5), std::min(f.hl, f.hw) * e.tan_side * 0.9);
            lay.embankments.push_back(e);
          } else if (z.type == kStrip) {
            lay.strips.push_back(f);
          } else if (z.type == kFree) {
            lay.free_zones.push_back(bb);
            if (block == 0 && have_material && lay.change_day >= 0) {
              AreaDef moved = lay.areas[material_area];
              lay.areas[material_area].last_day = lay.change_day;
              moved.cx = f.cx, moved.cy = f.cy, moved.yaw = f.yaw, moved.hl = f.hl, moved.hw = f.hw;
              moved.rect = bb;
              moved.poly.clear();
              moved.first_day = lay.change_day + 1;
              lay.areas.push_back(moved);
            }
          }
        }
      }
      (void)material_frame;
      // The office and toilets beside the parking (or anywhere free), poles along the road.
      Rng srng(cfg.seed, {2, static_cast<std::uint64_t>(block), 0x5354ull});
      for (int attempt = 0; attempt < 200; ++attempt) {
        AreaFrame of;
        of.hl = 3.2, of.hw = 2.2;
        if (have_park && attempt < 100) {
          const WorldPoint p = FramePoint(park_frame, srng.Uniform(-park_frame.hl, park_frame.hl),
                                          (srng.Bernoulli(0.5) ? 1 : -1) * (park_frame.hw + 4.0));
          of.cx = p.x, of.cy = p.y, of.yaw = park_frame.yaw;
        } else {
          of.cx = srng.Uniform(b.x0 + 5, b.x1 - 5), of.cy = srng.Uniform(b.y0 + 5, b.y1 - 5);
          of.yaw = srng.Uniform(-kPi, kPi);
        }
        const Rect bb = BoundsOf(of);
        if (bb.x0 < 0.5 || bb.y0 < 0.5 || bb.x1 > lay.width - 0.5 || bb.y1 > lay.height - 0.5)
          continue;
        bool ok = true;
        for (const AreaFrame& c : corridors) ok = ok && !FramesOverlap(of, c, 0.5);
        for (const AreaFrame& o : placed) ok = ok && !FramesOverlap(of, o, 1.0);
        if (!ok) continue;
        lay.statics.push_back(
            StaticDef{MakeSiteOffice(srng), of.cx, of.cy, of.yaw + kPi / 2, static_id++});
        for (int t = 0; t < 2; ++t) {
          const WorldPoint p = FramePoint(of, (t == 0 ? -1.0 : 1.0) * 0.7, -of.hw + 0.5);
          lay.statics.push_back(StaticDef{MakeToilet(srng), p.x, p.y, of.yaw, static_id++});
        }
        break;
      }
      const auto& trunk = trunks[by];
      const int num_poles = std::max(2, static_cast<int>(lay.block_w / 50.0));
      for (int k = 0; k < num_poles; ++k) {
        const double x = bx * lay.block_w + (k + 0.5) * lay.block_w / num_poles;
        // The trunk's y at x.
        double y = trunk.front().y;
        for (std::size_t s = 0; s + 1 < trunk.size(); ++s)
          if (x >= trunk[s].x && x <= trunk[s + 1].x)
            y = trunk[s].y +
                (trunk[s + 1].y - trunk[s].y) * (x - trunk[s].x) / (trunk[s + 1].x - trunk[s].x);
        const double side = (k % 2 == 0) ? 1.0 : -1.0;
        lay.statics.push_back(
            StaticDef{MakePole(srng), x, y + side * (hw_road + 1.5), 0.0, static_id++});
      }
    }
  }
  // Fences beside the entrance.
  {
    Rng frng(cfg.seed, {2, 0x46454E43ull});
    const WorldPoint e = lay.route.front();
    const double ex = from_east ? lay.width - 1.0 : 1.0;
    const double len = std::min(8.0, 0.2 * lay.block_h);
    for (double side : {1.0, -1.0}) {
      const double fy = e.y + side * (hw_road + 1.0 + 0.5 * len);
      if (fy - 0.5 * len < 0.5 || fy + 0.5 * len > lay.height - 0.5) continue;
      lay.statics.push_back(StaticDef{MakeFence(frng, len), ex, fy, kPi / 2, static_id++});
    }
  }
  lay.flight_offset = rng.Uniform(0.0, kFlightLineSpacing);
  for (int i = 0; i < 8; ++i) lay.edge_phase.push_back(rng.Uniform(0.0, 2 * kPi));
}

}  // namespace digmap::sim::internal
