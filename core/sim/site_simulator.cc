// Site simulator: layout, terrain, daily objects, LiDAR sensor model and the drive.
#include "core/sim/site_simulator.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/civil_time.h"
#include "core/grid/region.h"
#include "core/sim/outline.h"
#include "core/sim/rng.h"
#include "core/sim/shapes.h"

namespace digmap::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kLidarSigma = 0.03;         // [m] range noise
constexpr double kDropoutRate = 0.003;       // scattered missing cells
constexpr double kFlightAltitude = 60.0;     // [m] above ground
constexpr double kFlightLineSpacing = 40.0;  // [m], east-west lines
constexpr double kRoadWidth = 6.0;           // [m]
constexpr std::int64_t kDailyIdBase = 1000000;

// Cell flags of the day scratch.
constexpr std::uint8_t kFlagShadow = 1;
constexpr std::uint8_t kFlagPuddle = 2;
constexpr std::uint8_t kFlagRoad = 4;

// A rectangle in local metres (relative to the grid origin, y north).
struct Rect {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  [[nodiscard]] double w() const { return x1 - x0; }
  [[nodiscard]] double h() const { return y1 - y0; }
  [[nodiscard]] double cx() const { return 0.5 * (x0 + x1); }
  [[nodiscard]] double cy() const { return 0.5 * (y0 + y1); }
  [[nodiscard]] bool Contains(double x, double y, double margin = 0.0) const {
    return x >= x0 - margin && x <= x1 + margin && y >= y0 - margin && y <= y1 + margin;
  }
};

struct AreaDef {
  ObjectClass cls = ObjectClass::kNoise;
  Rect rect;
  int block = 0;
  int first_day = 0;
  int last_day = std::numeric_limits<int>::max();
  double row_heading = 0.0;  // heading of vehicles parked in rows [rad]
};

struct StaticDef {
  Shape shape;
  double x = 0, y = 0, yaw = 0;  // local metres
  std::int64_t id = 0;
};

struct PitDef {
  Rect rect;            // outer rim
  double depth0 = 2.0;  // [m] on day 0
  double rate = 0.03;   // [m/day] excavation progress
  double max_depth = 3.0;
  double tan_side = 0.4;
};

struct EmbankmentDef {
  Rect rect;
  double height = 1.5;
  double tan_side = 0.4;
};

// Sediment piles scale with their area (a pile fits inside it).
double MaxPileHeight(const Rect& area) {
  return std::clamp(0.45 * std::min(area.w(), area.h()) * std::tan(25.0 * kPi / 180.0), 1.0, 3.5);
}
double MaxCrestHalfLength(const Rect& area) {
  return std::clamp(0.3 * std::max(area.w(), area.h()) - MaxPileHeight(area) * 2.0, 1.0, 6.0);
}

double Wrap(double a) {
  while (a > kPi) a -= 2 * kPi;
  while (a < -kPi) a += 2 * kPi;
  return a;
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

}  // namespace

HeightRange ClassHeightRange(ObjectClass c) {
  switch (c) {
    case ObjectClass::kSediment:
      return {0.8f, 4.0f};
    case ObjectClass::kBackhoe:
      return {2.4f, 6.0f};
    case ObjectClass::kDumpTruck:
      return {2.7f, 3.5f};
    case ObjectClass::kConstructionVehicle:
      return {2.7f, 3.5f};
    case ObjectClass::kPersonalVehicle:
      return {1.3f, 2.2f};
    case ObjectClass::kConstructionMaterial:
      return {0.5f, 2.7f};
    case ObjectClass::kNoise:
      return {0.1f, 9.5f};
  }
  return {0.0f, 10.0f};
}

absl::Status SimConfig::Validate() const {
  if (crs.empty()) return absl::InvalidArgumentError("SimConfig.crs is empty");
  if (!std::isfinite(origin_x) || !std::isfinite(origin_y))
    return absl::InvalidArgumentError("SimConfig origin is not finite");
  if (!(cell_size >= 0.05 && cell_size <= 10.0))
    return absl::InvalidArgumentError(
        absl::StrCat("SimConfig.cell_size must be in [0.05, 10] m, got ", cell_size));
  if (!(width_m >= 20.0 && height_m >= 20.0))
    return absl::InvalidArgumentError(
        absl::StrCat("SimConfig site must be at least 20 x 20 m, got ", width_m, " x ", height_m));
  if (width_m / cell_size > SiteGrid::kMaxCellsPerSide ||
      height_m / cell_size > SiteGrid::kMaxCellsPerSide)
    return absl::InvalidArgumentError("SimConfig site has too many cells per side");
  if (num_days < 1 || num_days > 366)
    return absl::InvalidArgumentError(
        absl::StrCat("SimConfig.num_days must be in [1, 366], got ", num_days));
  if (layout != 0 && layout != 1)
    return absl::InvalidArgumentError(
        absl::StrCat("SimConfig.layout must be 0 or 1, got ", layout));
  if (!(object_density >= 0.0 && object_density <= 10.0))
    return absl::InvalidArgumentError("SimConfig.object_density must be in [0, 10]");
  absl::CivilDay d;
  if (!absl::ParseCivilTime(first_date, &d))
    return absl::InvalidArgumentError(
        absl::StrCat("SimConfig.first_date is not an ISO date: '", first_date, "'"));
  return absl::OkStatus();
}

SimConfig SimConfig::Tiny() { return SimConfig{}; }

SimConfig SimConfig::Default() {
  SimConfig c;
  c.width_m = 200.0;
  c.height_m = 150.0;
  c.num_days = 6;
  return c;
}

SimConfig SimConfig::Large() {
  SimConfig c;
  c.width_m = 1000.0;
  c.height_m = 1000.0;
  c.num_days = 30;
  return c;
}

// ---------------------------------------------------------------------------------------------
// Layout: everything that is fixed for the site.
namespace internal {
struct LayoutData {
  double width = 0, height = 0;  // [m]
  int blocks_x = 1, blocks_y = 1;
  double block_w = 0, block_h = 0;
  std::vector<AreaDef> areas;
  std::vector<Rect> free_zones;  // per block: where atypical objects go / the area moves to
  std::vector<StaticDef> statics;
  std::vector<PitDef> pits;
  std::vector<EmbankmentDef> embankments;
  std::vector<std::vector<WorldPoint>> roads;  // local metres
  std::vector<WorldPoint> route;               // local metres, from the entrance
  double flight_offset = 0.0;                  // y of the first flight line [m]
  std::vector<double> edge_phase;              // edge dropout modulation
  int change_day = -1;
};
}  // namespace internal

struct SiteSimulator::Layout : internal::LayoutData {};

namespace {

struct Frac {
  double x0, x1, y0, y1;
};

void BuildLayout(const SimConfig& cfg, const SiteGrid& grid, internal::LayoutData* lay_ptr) {
  internal::LayoutData& lay = *lay_ptr;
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

// Terrain: gentle grade + separable undulation + pits + embankments (all < 30 deg).
void FillTerrain(const SimConfig& cfg, const SiteGrid& grid, const internal::LayoutData& lay,
                 Layer* terrain) {
  Rng rng(cfg.seed, {static_cast<std::uint64_t>(cfg.layout), 0x5445525Aull});
  const double base = rng.Uniform(20.0, 60.0);
  const double gx = rng.Uniform(-0.015, 0.015), gy = rng.Uniform(-0.015, 0.015);
  struct Wave {
    double amp, k, phase;
  };
  // Undulation slope <= sum(amp * k) ~ 0.07 (4 deg).
  std::vector<Wave> wx, wy;
  for (int i = 0; i < 3; ++i) {
    const double lambda = rng.Uniform(35.0, 140.0);
    wx.push_back(
        {rng.Uniform(0.1, 0.35) * lambda / 140.0, 2 * kPi / lambda, rng.Uniform(0, 2 * kPi)});
    const double lambda2 = rng.Uniform(35.0, 140.0);
    wy.push_back(
        {rng.Uniform(0.1, 0.35) * lambda2 / 140.0, 2 * kPi / lambda2, rng.Uniform(0, 2 * kPi)});
  }
  const double cross_amp = rng.Uniform(0.1, 0.3), cross_k = 2 * kPi / rng.Uniform(60.0, 200.0);
  const double cross_p1 = rng.Uniform(0, 2 * kPi), cross_p2 = rng.Uniform(0, 2 * kPi);
  const int rows = grid.rows, cols = grid.cols;
  const double cs = grid.cell_size;
  std::vector<float> col_term(cols), col_cross(cols);
  for (int c = 0; c < cols; ++c) {
    const double x = (c + 0.5) * cs;
    double v = gx * x;
    for (const Wave& w : wx) v += w.amp * std::sin(w.k * x + w.phase);
    col_term[c] = static_cast<float>(v);
    col_cross[c] = static_cast<float>(std::sin(cross_k * x + cross_p1));
  }
  terrain->Reset(rows, cols, 0.0f);
  for (int r = 0; r < rows; ++r) {
    const double y = (rows - r - 0.5) * cs;
    double rv = base + gy * y;
    for (const Wave& w : wy) rv += w.amp * std::sin(w.k * y + w.phase);
    const float row_term = static_cast<float>(rv);
    const float row_cross = static_cast<float>(cross_amp * std::sin(cross_k * y + cross_p2));
    float* out = terrain->row_ptr(r);
    for (int c = 0; c < cols; ++c) out[c] = row_term + col_term[c] + row_cross * col_cross[c];
  }
  auto for_rect = [&](const Rect& rect, auto&& fn) {
    const int c0 = std::max(0, static_cast<int>(rect.x0 / cs) - 1);
    const int c1 = std::min(cols - 1, static_cast<int>(rect.x1 / cs) + 1);
    const int r0 = std::max(0, static_cast<int>((lay.height - rect.y1) / cs) - 1);
    const int r1 = std::min(rows - 1, static_cast<int>((lay.height - rect.y0) / cs) + 1);
    for (int r = r0; r <= r1; ++r) {
      const double y = (rows - r - 0.5) * cs;
      float* out = terrain->row_ptr(r);
      for (int c = c0; c <= c1; ++c) out[c] += static_cast<float>(fn((c + 0.5) * cs, y));
    }
  };
  for (const PitDef& p : lay.pits)
    for_rect(p.rect, [&](double x, double y) { return -PitDepth(p, p.depth0, x, y); });
  for (const EmbankmentDef& e : lay.embankments)
    for_rect(e.rect, [&](double x, double y) { return EmbankmentHeight(e, x, y); });
}

}  // namespace

// ---------------------------------------------------------------------------------------------
absl::StatusOr<SiteSimulator> SiteSimulator::Create(const SimConfig& config) {
  if (absl::Status st = config.Validate(); !st.ok()) return st;
  SiteSimulator sim;
  sim.config_ = config;
  SiteGrid& grid = sim.site_.grid;
  grid.crs = config.crs;
  grid.origin_x = config.origin_x;
  grid.origin_y = config.origin_y;
  grid.cell_size = config.cell_size;
  grid.rows = static_cast<int>(std::lround(config.height_m / config.cell_size));
  grid.cols = static_cast<int>(std::lround(config.width_m / config.cell_size));
  if (absl::Status st = grid.Validate(); !st.ok()) return absl::InvalidArgumentError(st.message());

  auto layout = std::make_shared<Layout>();
  BuildLayout(config, grid, layout.get());
  FillTerrain(config, grid, *layout, &sim.site_.true_terrain);

  auto world = [&](double x, double y) { return WorldPoint{grid.origin_x + x, grid.origin_y + y}; };
  for (const AreaDef& a : layout->areas) {
    UsualArea u;
    u.object_class = a.cls;
    u.polygon = {world(a.rect.x0, a.rect.y0), world(a.rect.x1, a.rect.y0),
                 world(a.rect.x1, a.rect.y1), world(a.rect.x0, a.rect.y1)};
    u.first_day = a.first_day;
    u.last_day = a.last_day;
    sim.site_.areas.push_back(std::move(u));
  }
  // Landmarks: centres of the areas valid on the last day, then the fixed things.
  const int last = config.num_days - 1;
  for (const AreaDef& a : layout->areas) {
    if (a.first_day > last || a.last_day < last) continue;
    sim.site_.landmarks.push_back(
        Landmark{std::string(ObjectClassName(a.cls)), world(a.rect.cx(), a.rect.cy())});
  }
  for (const StaticDef& s : layout->statics) {
    if (s.shape.kind == "site_office" || s.shape.kind == "toilet" || s.shape.kind == "pole")
      sim.site_.landmarks.push_back(Landmark{s.shape.kind, world(s.x, s.y)});
  }
  for (const auto& road : layout->roads) {
    std::vector<WorldPoint> w;
    for (const WorldPoint& p : road) w.push_back(world(p.x, p.y));
    sim.site_.roads.push_back(std::move(w));
  }
  // roads[0] is the route followed by the drive.
  {
    std::vector<WorldPoint> route;
    for (const WorldPoint& p : layout->route) route.push_back(world(p.x, p.y));
    sim.site_.roads.insert(sim.site_.roads.begin(), std::move(route));
  }
  sim.site_.road_width = kRoadWidth;
  const WorldPoint a = layout->route[0], b = layout->route[1];
  sim.site_.entrance.position = world(a.x, a.y);
  sim.site_.entrance.yaw = std::atan2(b.y - a.y, b.x - a.x);
  absl::CivilDay d;
  (void)absl::ParseCivilTime(config.first_date, &d);
  Rng date_rng(config.seed, {0x44415445ull});
  for (int k = 0; k < config.num_days; ++k) {
    sim.site_.dates.push_back(absl::FormatCivilTime(d));
    d += date_rng.Int(1, 3);
  }
  sim.site_.change_day = layout->change_day;
  sim.layout_ = std::move(layout);
  return sim;
}

// ---------------------------------------------------------------------------------------------
namespace {

Surface SurfaceOf(const Shape& s) {
  switch (s.object_class) {
    case ObjectClass::kBackhoe:
    case ObjectClass::kDumpTruck:
    case ObjectClass::kConstructionVehicle:
    case ObjectClass::kPersonalVehicle:
      return Surface::kVehicle;
    case ObjectClass::kConstructionMaterial:
      return Surface::kMaterial;
    case ObjectClass::kSediment:
      return Surface::kSediment;
    case ObjectClass::kNoise:
      break;
  }
  if (s.kind == "site_office" || s.kind == "toilet") return Surface::kBuilding;
  if (s.kind == "bush") return Surface::kVegetation;
  return Surface::kOther;
}

// Per-thread scratch reused across days (fresh pages are expensive).
struct Scratch {
  std::vector<std::int32_t> owner;
  std::vector<std::uint8_t> flags;
  Layer max, min;  // one-band runs: the internal max/min layers
};

Scratch& ThreadScratch() {
  thread_local Scratch s;
  return s;
}

struct Placed {
  Shape shape;
  WorldPoint center;  // local metres
  double yaw = 0.0;
  std::int64_t id = 0;
  bool in_usual_area = true;
  int allow_overlap_with = -1;  // index of a sediment pile it may touch
  // Filled by rasterization.
  int r0 = 0, r1 = -1, c0 = 0, c1 = -1;
  OrientedBox box_local;
};

// The day generator: holds the day's buffers and places/rasterizes objects.
class DayBuilder {
 public:
  DayBuilder(const SimConfig& cfg, const SiteTruth& site, const internal::LayoutData& lay, int day)
      : cfg_(cfg),
        site_(site),
        lay_(lay),
        grid_(site.grid),
        day_(day),
        rows_(grid_.rows),
        cols_(grid_.cols),
        cs_(grid_.cell_size),
        scratch_(ThreadScratch()) {
    local_grid_ = grid_;
    local_grid_.crs.clear();
    local_grid_.origin_x = local_grid_.origin_y = 0.0;
    const std::size_t n = static_cast<std::size_t>(grid_.num_cells());
    scratch_.owner.assign(n, -1);
    scratch_.flags.assign(n, 0);
  }

  // Fills `flight`, reusing its buffers.
  void Build(DayFlight* flight);

 private:
  // Ground of the day: terrain + mud + ruts + pit progress.
  void FillGround(Layer* ground);
  // Object placement.
  [[nodiscard]] bool Free(const OrientedBox& box, double margin, int allow) const;
  [[nodiscard]] bool InsideSite(const OrientedBox& box, double margin) const;
  [[nodiscard]] OrientedBox BoxOf(const Shape& s, double x, double y, double yaw) const;
  // Rasterizes object `idx` into the offset layers; false when it covers no cell.
  bool Rasterize(int idx);
  bool TryPlace(Placed p);
  // Places `shape` at (x, y, yaw) with a fresh id when its box is inside the site and at
  // least `margin` [m] from every placed object; true when placed.
  bool PlaceIfFree(Shape shape, double x, double y, double yaw, double margin, bool in_usual_area);
  void PlaceStatics();
  void PlaceDaily();
  void PlaceInArea(ObjectClass c, const Rect& area, double heading, int count, Rng& rng);
  void PlaceOutside(ObjectClass c, const Rect& avoid, const Rect& block, int count, Rng& rng);
  void PlaceNoise(const Rect& block, int count, Rng& rng);
  [[nodiscard]] const AreaDef* ActiveArea(int block, ObjectClass c) const;
  [[nodiscard]] double BlockScale(const Rect& block) const;
  void FinishObjects(DayFlight* flight);
  void SensorPass(DayFlight* flight);

  const SimConfig& cfg_;
  const SiteTruth& site_;
  const internal::LayoutData& lay_;
  const SiteGrid& grid_;
  const int day_;
  const int rows_, cols_;
  const double cs_;
  Scratch& scratch_;
  SiteGrid local_grid_;  // the grid in local metres (origin 0, 0)
  Layer max_, min_, mean_, ground_;
  std::vector<std::uint8_t> rgb_;
  std::vector<std::uint8_t> surface_;
  std::vector<Placed> placed_;
  std::vector<std::pair<std::int64_t, float>> blooms_;
  std::int64_t next_id_ = 0;
};

double DayBuilder::BlockScale(const Rect& block) const {
  return std::pow(block.w() * block.h() / 2400.0, 0.6) * cfg_.object_density;
}

void DayBuilder::FillGround(Layer* ground) {
  *ground = site_.true_terrain;
  // Mud: bilinear value noise on a 5 m lattice, new every day (+-2.5 cm), plus a slowly
  // drifting component.
  const double lattice = 5.0;
  const int nx = static_cast<int>(lay_.width / lattice) + 2,
            ny = static_cast<int>(lay_.height / lattice) + 2;
  std::vector<float> nodes(static_cast<std::size_t>(nx) * ny);
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const std::uint64_t h = HashOf(cfg_.seed, {static_cast<std::uint64_t>(day_), 0x4D5544ull,
                                                 static_cast<std::uint64_t>(j * nx + i)});
      nodes[static_cast<std::size_t>(j) * nx + i] = 0.025f * (2.0f * UnitFromBits(h, 0) - 1.0f);
    }
  }
  std::vector<int> ci(cols_);
  std::vector<float> cf(cols_);
  for (int c = 0; c < cols_; ++c) {
    const double x = (c + 0.5) * cs_ / lattice;
    ci[c] = static_cast<int>(x);
    cf[c] = static_cast<float>(x - ci[c]);
  }
  for (int r = 0; r < rows_; ++r) {
    const double y = (rows_ - r - 0.5) * cs_ / lattice;
    const int j = static_cast<int>(y);
    const float fy = static_cast<float>(y - j);
    const float* n0 = nodes.data() + static_cast<std::size_t>(j) * nx;
    const float* n1 = n0 + nx;
    float* out = ground->row_ptr(r);
    for (int c = 0; c < cols_; ++c) {
      const int i = ci[c];
      const float f = cf[c];
      const float a = n0[i] + (n0[i + 1] - n0[i]) * f;
      const float b = n1[i] + (n1[i + 1] - n1[i]) * f;
      out[c] += a + (b - a) * fy;
    }
  }
  // Ruts along the roads: two grooves, their depth changing by centimetres from day to day.
  Rng rut_rng(cfg_.seed, {static_cast<std::uint64_t>(day_), 0x52555453ull});
  const double half = kRoadWidth / 2;
  for (const auto& road : lay_.roads) {
    for (std::size_t k = 0; k + 1 < road.size(); ++k) {
      const WorldPoint a = road[k], b = road[k + 1];
      const double len = std::hypot(b.x - a.x, b.y - a.y);
      if (len <= 0) continue;
      const double ux = (b.x - a.x) / len, uy = (b.y - a.y) / len;
      const double depth = rut_rng.Uniform(0.03, 0.09), phase = rut_rng.Uniform(0, 2 * kPi);
      const double x0 = std::min(a.x, b.x) - half, x1 = std::max(a.x, b.x) + half;
      const double y0 = std::min(a.y, b.y) - half, y1 = std::max(a.y, b.y) + half;
      const int c0 = std::max(0, static_cast<int>(x0 / cs_)),
                c1 = std::min(cols_ - 1, static_cast<int>(x1 / cs_));
      const int r0 = std::max(0, static_cast<int>((lay_.height - y1) / cs_));
      const int r1 = std::min(rows_ - 1, static_cast<int>((lay_.height - y0) / cs_));
      for (int r = r0; r <= r1; ++r) {
        const double y = (rows_ - r - 0.5) * cs_;
        float* out = ground->row_ptr(r);
        std::uint8_t* fl = scratch_.flags.data() + static_cast<std::size_t>(r) * cols_;
        for (int c = c0; c <= c1; ++c) {
          const double x = (c + 0.5) * cs_;
          const double s = (x - a.x) * ux + (y - a.y) * uy;
          if (s < -half || s > len + half) continue;
          const double t = -(x - a.x) * uy + (y - a.y) * ux;
          if (std::abs(t) > half) continue;
          fl[c] |= kFlagRoad;
          const double d = std::abs(std::abs(t) - 0.95);
          if (d < 0.45) {
            const double g = std::exp(-d * d / (2 * 0.15 * 0.15));
            out[c] -= static_cast<float>(depth * (0.7 + 0.3 * std::sin(s / 7.0 + phase)) * g);
          }
        }
      }
    }
  }
  // Excavation progress: the pits deepen by a few centimetres per day.
  for (const PitDef& p : lay_.pits) {
    const double depth = std::min(p.max_depth, p.depth0 + p.rate * day_);
    const int c0 = std::max(0, static_cast<int>(p.rect.x0 / cs_)),
              c1 = std::min(cols_ - 1, static_cast<int>(p.rect.x1 / cs_));
    const int r0 = std::max(0, static_cast<int>((lay_.height - p.rect.y1) / cs_));
    const int r1 = std::min(rows_ - 1, static_cast<int>((lay_.height - p.rect.y0) / cs_));
    for (int r = r0; r <= r1; ++r) {
      const double y = (rows_ - r - 0.5) * cs_;
      float* out = ground->row_ptr(r);
      for (int c = c0; c <= c1; ++c) {
        const double x = (c + 0.5) * cs_;
        out[c] -= static_cast<float>(PitDepth(p, depth, x, y) - PitDepth(p, p.depth0, x, y));
      }
    }
  }
}

OrientedBox DayBuilder::BoxOf(const Shape& s, double x, double y, double yaw) const {
  double u0, u1, v0, v1;
  s.Bounds(&u0, &u1, &v0, &v1);
  const double cu = 0.5 * (u0 + u1), cv = 0.5 * (v0 + v1);
  const double c = std::cos(yaw), sn = std::sin(yaw);
  OrientedBox b;
  b.center = {x + cu * c - cv * sn, y + cu * sn + cv * c};
  b.length = u1 - u0;
  b.width = v1 - v0;
  b.yaw = yaw;
  return b;
}

bool DayBuilder::InsideSite(const OrientedBox& box, double margin) const {
  for (const WorldPoint& p : box.Corners()) {
    if (p.x < margin || p.y < margin || p.x > lay_.width - margin || p.y > lay_.height - margin)
      return false;
  }
  return true;
}

bool DayBuilder::Free(const OrientedBox& box, double margin, int allow) const {
  OrientedBox b = box;
  b.length += 2 * margin;
  b.width += 2 * margin;
  // Local-metre box on a grid with origin 0: visit cells.
  bool free = true;
  ForEachCellInBox(local_grid_, b, [&](CellIndex c) {
    if (!free) return;
    const std::int32_t o = scratch_.owner[static_cast<std::size_t>(c.row) * cols_ + c.col];
    if (o >= 0 && o != allow) free = false;
  });
  return free;
}

bool DayBuilder::Rasterize(int idx) {
  Placed& p = placed_[idx];
  const OrientedBox box = BoxOf(p.shape, p.center.x, p.center.y, p.yaw);
  p.box_local = box;
  double xmin = 1e30, xmax = -1e30, ymin = 1e30, ymax = -1e30;
  for (const WorldPoint& q : box.Corners()) {
    xmin = std::min(xmin, q.x);
    xmax = std::max(xmax, q.x);
    ymin = std::min(ymin, q.y);
    ymax = std::max(ymax, q.y);
  }
  p.c0 = std::max(0, static_cast<int>(std::floor(xmin / cs_)));
  p.c1 = std::min(cols_ - 1, static_cast<int>(std::floor(xmax / cs_)));
  p.r0 = std::max(0, static_cast<int>(std::floor((lay_.height - ymax) / cs_)));
  p.r1 = std::min(rows_ - 1, static_cast<int>(std::floor((lay_.height - ymin) / cs_)));
  const double c = std::cos(p.yaw), s = std::sin(p.yaw);
  const double q = cs_ * 0.25;
  static constexpr double kOff[5][2] = {{0, 0}, {-1, -1}, {1, -1}, {-1, 1}, {1, 1}};
  const bool ortho = !rgb_.empty();
  const auto surface = static_cast<std::uint8_t>(SurfaceOf(p.shape));
  bool any = false;
  for (int r = p.r0; r <= p.r1; ++r) {
    const double y = (rows_ - r - 0.5) * cs_;
    for (int col = p.c0; col <= p.c1; ++col) {
      const double x = (col + 0.5) * cs_;
      float hmax = 0.0f, hmin = std::numeric_limits<float>::infinity(), hsum = 0.0f;
      const std::uint8_t* top_rgb = nullptr;
      for (const auto& o : kOff) {
        const double dx = x + o[0] * q - p.center.x, dy = y + o[1] * q - p.center.y;
        const double u = dx * c + dy * s, v = -dx * s + dy * c;
        const std::uint8_t* rgb = nullptr;
        const float h = p.shape.HeightAt(u, v, &rgb);
        if (h > hmax) {
          hmax = h;
          top_rgb = rgb;
        }
        hmin = std::min(hmin, h);
        hsum += h;
      }
      if (hmax <= 0.0f) continue;
      const std::size_t li = static_cast<std::size_t>(r) * cols_ + col;
      const std::int32_t prev = scratch_.owner[li];
      if (prev >= 0) {
        if (prev != p.allow_overlap_with) continue;
        if (max_.data()[li] >= hmax) continue;  // the other pile is higher here
      }
      scratch_.owner[li] = idx;
      max_.data()[li] = hmax;
      min_.data()[li] = hmin;
      mean_.data()[li] = hsum * 0.2f;
      if (ortho && top_rgb != nullptr) {
        rgb_[3 * li] = top_rgb[0];
        rgb_[3 * li + 1] = top_rgb[1];
        rgb_[3 * li + 2] = top_rgb[2];
        surface_[li] = surface;
      }
      any = true;
    }
  }
  return any;
}

bool DayBuilder::TryPlace(Placed p) {
  placed_.push_back(std::move(p));
  if (!Rasterize(static_cast<int>(placed_.size()) - 1)) {
    placed_.pop_back();
    return false;
  }
  return true;
}

void DayBuilder::PlaceStatics() {
  for (const StaticDef& s : lay_.statics) {
    Placed p;
    p.shape = s.shape;
    p.center = {s.x, s.y};
    p.yaw = s.yaw;
    p.id = s.id;
    const OrientedBox box = BoxOf(p.shape, s.x, s.y, s.yaw);
    if (!InsideSite(box, 0.1) || !Free(box, 0.0, -1)) continue;
    (void)TryPlace(std::move(p));
  }
}

const AreaDef* DayBuilder::ActiveArea(int block, ObjectClass c) const {
  for (const AreaDef& a : lay_.areas) {
    if (a.block == block && a.cls == c && a.first_day <= day_ && day_ <= a.last_day) return &a;
  }
  return nullptr;
}

void DayBuilder::PlaceInArea(ObjectClass cls, const Rect& area, double heading, int count,
                             Rng& rng) {
  const bool rows_of_vehicles = cls == ObjectClass::kDumpTruck ||
                                cls == ObjectClass::kPersonalVehicle ||
                                (cls == ObjectClass::kConstructionVehicle && rng.Bernoulli(0.6));
  int placed = 0;
  int attempts = 0;
  const double max_pile = MaxPileHeight(area);
  const double max_crest = MaxCrestHalfLength(area);
  // Row state.
  bool in_row = false;
  WorldPoint row_pos{0, 0};
  double row_prev_half = 0.0;
  double row_heading = heading;
  while (placed < count && attempts < count * 12 + 10) {
    ++attempts;
    Shape shape = cls == ObjectClass::kSediment
                      ? (rng.Bernoulli(0.6) ? MakeSedimentCone(rng, max_pile)
                                            : MakeSedimentRidge(rng, max_pile, max_crest))
                      : MakeOfClass(cls, rng);
    Placed p;
    p.id = next_id_++;
    double x, y, yaw;
    if (rows_of_vehicles) {
      double u0, u1, v0, v1;
      shape.Bounds(&u0, &u1, &v0, &v1);
      const double half_w = 0.5 * (v1 - v0);
      const double flip = rng.Bernoulli(0.3) ? kPi : 0.0;
      if (!in_row) {
        row_heading = heading + rng.Uniform(-0.25, 0.25);
        x = rng.Uniform(area.x0, area.x1);
        y = rng.Uniform(area.y0, area.y1);
      } else {
        const double gap = rng.Uniform(0.5, 1.0);
        const double step = row_prev_half + gap + half_w;
        x = row_pos.x - std::sin(row_heading) * step;
        y = row_pos.y + std::cos(row_heading) * step;
      }
      yaw = row_heading + flip + rng.Normal() * 0.03;
      const OrientedBox box = BoxOf(shape, x, y, yaw);
      bool ok = InsideSite(box, 0.3) && Free(box, 0.12, -1);
      for (const WorldPoint& q : box.Corners()) ok = ok && area.Contains(q.x, q.y, 0.3);
      if (!ok) {
        in_row = false;
        continue;
      }
      p.shape = std::move(shape);
      p.center = {x, y};
      p.yaw = yaw;
      if (TryPlace(std::move(p))) {
        ++placed;
        in_row = true;
        row_pos = {x, y};
        row_prev_half = half_w;
      }
      continue;
    }
    yaw = rng.Uniform(-kPi, kPi);
    if (cls == ObjectClass::kConstructionMaterial && rng.Bernoulli(0.7)) {
      yaw = heading + kPi / 2 * rng.Int(0, 1) + rng.Normal() * 0.02;
    }
    x = rng.Uniform(area.x0, area.x1);
    y = rng.Uniform(area.y0, area.y1);
    int allow = -1;
    if (cls == ObjectClass::kSediment && placed > 0 && rng.Bernoulli(0.4)) {
      // A pile touching the previous one: bases overlap by 0.3-1.5 m.
      const Placed& prev = placed_.back();
      if (prev.shape.object_class == ObjectClass::kSediment) {
        double pu0, pu1, pv0, pv1, u0, u1, v0, v1;
        prev.shape.Bounds(&pu0, &pu1, &pv0, &pv1);
        shape.Bounds(&u0, &u1, &v0, &v1);
        const double r1 = 0.5 * std::min(pu1 - pu0, pv1 - pv0),
                     r2 = 0.5 * std::min(u1 - u0, v1 - v0);
        const double dir = rng.Uniform(-kPi, kPi);
        const double dist = r1 + r2 - rng.Uniform(0.3, 1.5);
        x = prev.center.x + std::cos(dir) * dist;
        y = prev.center.y + std::sin(dir) * dist;
        allow = static_cast<int>(placed_.size()) - 1;
      }
    }
    const OrientedBox box = BoxOf(shape, x, y, yaw);
    bool ok = InsideSite(box, 0.3) && Free(box, allow >= 0 ? 0.0 : 0.4, allow);
    for (const WorldPoint& q : box.Corners()) ok = ok && area.Contains(q.x, q.y, 1.0);
    if (!ok) continue;
    p.shape = std::move(shape);
    p.center = {x, y};
    p.yaw = yaw;
    p.allow_overlap_with = allow;
    if (TryPlace(std::move(p))) ++placed;
  }
}

bool DayBuilder::PlaceIfFree(Shape shape, double x, double y, double yaw, double margin,
                             bool in_usual_area) {
  const OrientedBox box = BoxOf(shape, x, y, yaw);
  if (!InsideSite(box, 0.3) || !Free(box, margin, -1)) return false;
  Placed p;
  p.shape = std::move(shape);
  p.center = {x, y};
  p.yaw = yaw;
  p.id = next_id_++;
  p.in_usual_area = in_usual_area;
  return TryPlace(std::move(p));
}

void DayBuilder::PlaceOutside(ObjectClass cls, const Rect& avoid, const Rect& block, int count,
                              Rng& rng) {
  int placed = 0;
  for (int attempt = 0; attempt < count * 20 && placed < count; ++attempt) {
    Shape shape = cls == ObjectClass::kSediment
                      ? (rng.Bernoulli(0.6) ? MakeSedimentCone(rng, MaxPileHeight(avoid))
                                            : MakeSedimentRidge(rng, MaxPileHeight(avoid),
                                                                MaxCrestHalfLength(avoid)))
                      : MakeOfClass(cls, rng);
    const double x = rng.Uniform(block.x0, block.x1), y = rng.Uniform(block.y0, block.y1);
    const double yaw = rng.Uniform(-kPi, kPi);
    if (avoid.Contains(x, y, 3.0)) continue;
    if (PlaceIfFree(std::move(shape), x, y, yaw, 0.5, false)) ++placed;
  }
}

void DayBuilder::PlaceNoise(const Rect& block, int count, Rng& rng) {
  int placed = 0;
  for (int attempt = 0; attempt < count * 10 && placed < count; ++attempt) {
    const int which = rng.Weighted(std::array<double, 3>{0.4, 0.25, 0.35});
    Shape shape = which == 0 ? MakePerson(rng) : which == 1 ? MakeBush(rng) : MakeSpike(rng);
    double x = rng.Uniform(block.x0, block.x1), y = rng.Uniform(block.y0, block.y1);
    if (shape.kind == "spike") {  // a single-cell artefact at a cell centre
      x = (std::floor(x / cs_) + 0.5) * cs_;
      y = (std::floor(y / cs_) + 0.5) * cs_;
    }
    const double yaw = rng.Uniform(-kPi, kPi);
    if (PlaceIfFree(std::move(shape), x, y, yaw, 0.3, true)) ++placed;
  }
}

void DayBuilder::PlaceDaily() {
  next_id_ = kDailyIdBase * (day_ + 1);
  Rng day_rng(cfg_.seed, {static_cast<std::uint64_t>(day_), 0x41545950ull});
  // Atypical days: several backhoes in the middle of a block (day 1 always, when there are
  // at least 3 days, so the default site has one).
  const bool atypical = day_ > 0 && (day_rng.Bernoulli(0.2) || (day_ == 1 && cfg_.num_days >= 3));
  struct ClassCount {
    ObjectClass cls;
    double per_block;
  };
  static constexpr ClassCount kCounts[] = {
      {ObjectClass::kSediment, 2.5},        {ObjectClass::kBackhoe, 1.3},
      {ObjectClass::kDumpTruck, 2.6},       {ObjectClass::kConstructionVehicle, 1.5},
      {ObjectClass::kPersonalVehicle, 4.0}, {ObjectClass::kConstructionMaterial, 4.0}};
  const int num_blocks = lay_.blocks_x * lay_.blocks_y;
  for (int block = 0; block < num_blocks; ++block) {
    Rng rng(cfg_.seed,
            {static_cast<std::uint64_t>(day_), static_cast<std::uint64_t>(block), 0x504C4143ull});
    const int bx = block % lay_.blocks_x, by = block / lay_.blocks_x;
    const Rect brect{bx * lay_.block_w, by * lay_.block_h, (bx + 1) * lay_.block_w,
                     (by + 1) * lay_.block_h};
    const double scale = BlockScale(brect);
    if (atypical && block == 0) {
      // Backhoes in the middle: around the road in the centre of the block.
      const Rect middle{brect.x0 + 0.35 * brect.w(), brect.y0 + 0.3 * brect.h(),
                        brect.x0 + 0.65 * brect.w(), brect.y0 + 0.7 * brect.h()};
      const int n = rng.Int(2, 3);
      int placed = 0;
      for (int attempt = 0; attempt < 40 && placed < n; ++attempt) {
        Shape shape = MakeBackhoe(rng);
        const double x = rng.Uniform(middle.x0, middle.x1), y = rng.Uniform(middle.y0, middle.y1);
        const double yaw = rng.Uniform(-kPi, kPi);
        if (PlaceIfFree(std::move(shape), x, y, yaw, 0.5, false)) ++placed;
      }
    }
    for (const ClassCount& cc : kCounts) {
      const AreaDef* area = ActiveArea(block, cc.cls);
      if (area == nullptr) continue;
      const double mean = cc.per_block * scale;
      int n = static_cast<int>(std::lround(mean * rng.Uniform(0.7, 1.3)));
      if (n == 0 && mean > 0.3) n = 1;
      // A few objects stray from their usual area.
      int outside = 0;
      for (int i = 0; i < n; ++i) outside += rng.Bernoulli(0.08) ? 1 : 0;
      PlaceInArea(cc.cls, area->rect, area->row_heading, n - outside, rng);
      PlaceOutside(cc.cls, area->rect, brect, outside, rng);
    }
    PlaceNoise(brect, static_cast<int>(std::lround(6.0 * scale * rng.Uniform(0.7, 1.3))), rng);
    // Puddles (no LiDAR return from water), marked on ground cells.
    const int puddles = rng.Int(0, 2 + static_cast<int>(scale));
    for (int k = 0; k < puddles; ++k) {
      const double px = rng.Uniform(brect.x0, brect.x1), py = rng.Uniform(brect.y0, brect.y1);
      const double rad = rng.Uniform(0.4, 1.8);
      ForEachCellInCircle(local_grid_, WorldPoint{px, py}, rad, [&](CellIndex c) {
        const std::size_t li = static_cast<std::size_t>(c.row) * cols_ + c.col;
        if (scratch_.owner[li] < 0) scratch_.flags[li] |= kFlagPuddle;
      });
    }
  }
}

void DayBuilder::FinishObjects(DayFlight* flight) {
  DayTruth& truth = flight->truth;
  truth.labels.Reset(rows_, cols_, kMissing);
  const double wx = grid_.origin_x, wy = grid_.origin_y;
  for (int idx = 0; idx < static_cast<int>(placed_.size()); ++idx) {
    const Placed& p = placed_[idx];
    TruthObject o;
    o.id = p.id;
    o.object_class = p.shape.object_class;
    o.kind = p.shape.kind;
    o.in_usual_area = p.in_usual_area;
    float hmax = 0.0f;
    for (int r = p.r0; r <= p.r1; ++r) {
      for (int c = p.c0; c <= p.c1; ++c) {
        const std::size_t li = static_cast<std::size_t>(r) * cols_ + c;
        if (scratch_.owner[li] != idx) continue;
        o.cells.push_back({r, c});
        hmax = std::max(hmax, max_.data()[li]);
        truth.labels.data()[li] = static_cast<float>(ToIndex(o.object_class));
      }
    }
    if (o.cells.empty()) continue;
    o.height = hmax;
    o.box = p.box_local;
    o.box.center = {p.box_local.center.x + wx, p.box_local.center.y + wy};
    o.footprint = TraceCellOutline(grid_, o.cells);
    // Occlusion shadow: the LiDAR looks from the nearest east-west flight line; ground cells
    // behind a tall object (away from the line) get no return.
    if (hmax > 1.0f) {
      const double cy = p.center.y;
      const double k = std::round((cy - lay_.flight_offset) / kFlightLineSpacing);
      const double dy = cy - (lay_.flight_offset + k * kFlightLineSpacing);
      const int dir = dy > 0 ? -1 : 1;  // rows grow southward
      const double ratio = std::abs(dy) / kFlightAltitude;
      for (const CellIndex& cell : o.cells) {
        const std::size_t li = static_cast<std::size_t>(cell.row) * cols_ + cell.col;
        const int n = static_cast<int>(max_.data()[li] * ratio / cs_);
        for (int s = 1; s <= n; ++s) {
          const int rr = cell.row + dir * s;
          if (rr < 0 || rr >= rows_) break;
          const std::size_t lj = static_cast<std::size_t>(rr) * cols_ + cell.col;
          if (scratch_.owner[lj] >= 0) continue;
          scratch_.flags[lj] |= kFlagShadow;
        }
      }
    }
    // Blooming: beam footprint and pose error smear object edges into neighbour cells.
    for (const CellIndex& cell : o.cells) {
      const std::size_t li = static_cast<std::size_t>(cell.row) * cols_ + cell.col;
      const float h = max_.data()[li];
      if (h < 0.5f) continue;
      static constexpr int kN[4][2] = {{-1, 0}, {1, 0}, {0, -1}, {0, 1}};
      for (const auto& d : kN) {
        const int rr = cell.row + d[0], cc = cell.col + d[1];
        if (rr < 0 || rr >= rows_ || cc < 0 || cc >= cols_) continue;
        const std::size_t lj = static_cast<std::size_t>(rr) * cols_ + cc;
        if (scratch_.owner[lj] >= 0) continue;
        const std::uint64_t hh =
            HashOf(cfg_.seed, {static_cast<std::uint64_t>(day_), 0x424Cull,
                               li * 4 + static_cast<std::uint64_t>(d[0] + 2 * d[1] + 3)});
        if (UnitFromBits(hh, 0) >= 0.45f) continue;
        blooms_.push_back(
            {static_cast<std::int64_t>(lj), h * (0.55f + 0.4f * UnitFromBits(hh, 1))});
        // Now and then the halo reaches a second cell.
        const int r2 = rr + d[0], c2 = cc + d[1];
        if (UnitFromBits(hh, 2) < 0.3f && r2 >= 0 && r2 < rows_ && c2 >= 0 && c2 < cols_) {
          const std::size_t lk = static_cast<std::size_t>(r2) * cols_ + c2;
          if (scratch_.owner[lk] < 0)
            blooms_.push_back(
                {static_cast<std::int64_t>(lk), h * (0.4f + 0.3f * UnitFromBits(hh, 1))});
        }
      }
    }
    truth.objects.push_back(std::move(o));
  }
}

void DayBuilder::SensorPass(DayFlight* flight) {
  const std::uint64_t key = HashOf(cfg_.seed, {static_cast<std::uint64_t>(day_), 0x53454E53ull});
  const float sigma = static_cast<float>(kLidarSigma);
  const bool ortho = !rgb_.empty();
  const double W = lay_.width, H = lay_.height;
  const std::vector<double>& ph = lay_.edge_phase;
  const float* gdata = ground_.data();
  for (int r = 0; r < rows_; ++r) {
    const bool even = (r % 2) == 0;
    const double y = (rows_ - r - 0.5) * cs_;
    const float* g = gdata + static_cast<std::size_t>(r) * cols_;
    const float* gn = gdata + static_cast<std::size_t>(std::max(r - 1, 0)) * cols_;
    const float* gs = gdata + static_cast<std::size_t>(std::min(r + 1, rows_ - 1)) * cols_;
    float* mx = max_.row_ptr(r);
    float* mn = min_.row_ptr(r);
    float* me = mean_.row_ptr(r);
    const std::int32_t* own = scratch_.owner.data() + static_cast<std::size_t>(r) * cols_;
    const std::uint8_t* fl = scratch_.flags.data() + static_cast<std::size_t>(r) * cols_;
    const double edge_y = std::min(y, H - y);
    for (int c = 0; c < cols_; ++c) {
      const std::size_t li = static_cast<std::size_t>(r) * cols_ + c;
      const std::uint64_t h1 = Mix64(key ^ li);
      bool missing = (fl[c] & (kFlagShadow | kFlagPuddle)) != 0 ||
                     UnitFromBits(h1, 2) < static_cast<float>(kDropoutRate);
      // Edge dropouts: a ragged band 0.5-2.5 m wide along the site border.
      const double x = (c + 0.5) * cs_;
      const double edge = std::min(edge_y, std::min(x, W - x));
      if (!missing && edge < 2.5) {
        const double along = (edge == x || edge == W - x) ? y : x;
        const double wband =
            0.3 + 0.8 * (1.0 + std::sin(along / 9.0 + ph[0]) * std::sin(along / 23.0 + ph[1]));
        if (edge < 0.5 * wband || (edge < wband && UnitFromBits(h1, 1) < 0.5f)) missing = true;
      }
      if (ortho && own[c] < 0) {
        // Ground colour: soil, gravel on roads, grass near the border; mud darkens.
        int cr = 128, cg = 104, cb = 78;
        Surface surf = Surface::kSoil;
        if (fl[c] & kFlagRoad) {
          cr = 150, cg = 148, cb = 140;
          surf = Surface::kRoad;
        } else if (edge < 4.0 + 2.0 * std::sin(x / 5.0 + y / 7.0 + ph[2])) {
          cr = 80, cg = 120, cb = 55;
          surf = Surface::kVegetation;
        }
        surface_[li] = static_cast<std::uint8_t>(surf);
        const float wet = (g[c] - site_.true_terrain.data()[li]) * 400.0f;
        // Sun from the north-west shades slopes.
        const float shade =
            (g[std::max(c - 1, 0)] - g[std::min(c + 1, cols_ - 1)] + gn[c] - gs[c]) *
            static_cast<float>(40.0 / cs_);
        const int n = static_cast<int>(UnitFromBits(h1, 1) * 16.0f) - 8 - static_cast<int>(wet) +
                      static_cast<int>(shade);
        std::uint8_t* px = rgb_.data() + 3 * li;
        px[0] = static_cast<std::uint8_t>(std::clamp(cr + n, 0, 255));
        px[1] = static_cast<std::uint8_t>(std::clamp(cg + n, 0, 255));
        px[2] = static_cast<std::uint8_t>(std::clamp(cb + n, 0, 255));
      }
      if (missing) {
        mx[c] = mn[c] = me[c] = kMissing;
        continue;
      }
      const std::uint64_t h2 = Mix64(h1 ^ 0xA5A5A5A5ull);
      const float e = sigma * NormalFromBits(h2);
      const float ground = g[c];
      if (even) {
        const float slope =
            0.25f * std::max(std::abs(g[std::min(c + 1, cols_ - 1)] - g[std::max(c - 1, 0)]),
                             std::abs(gn[c] - gs[c]));
        const float spread = sigma * (0.4f + 0.8f * UnitFromBits(h1, 0)) + slope;
        const float hi = ground + mx[c] + e + spread;
        const float lo = ground + mn[c] + e - spread;
        const float mid = ground + me[c] + e + 0.3f * sigma * NormalFromBits(Mix64(h2));
        mx[c] = hi;
        mn[c] = lo;
        me[c] = std::clamp(mid, lo, hi);
      } else {
        const float v = ground + me[c] + e;
        mx[c] = mn[c] = me[c] = v;
      }
    }
  }
  // Blooms raise the max (and a little of the mean) of cells beside object edges.
  for (const auto& [li, h] : blooms_) {
    const std::size_t i = static_cast<std::size_t>(li);
    if (std::isnan(max_.data()[i])) continue;
    const int r = static_cast<int>(li / cols_);
    const float top = gdata[i] + h;
    if (r % 2 == 0) {
      max_.data()[i] = std::max(max_.data()[i], top);
      mean_.data()[i] = std::max(mean_.data()[i], 0.7f * mean_.data()[i] + 0.3f * top);
    } else if (Mix64(static_cast<std::uint64_t>(li) ^ 0x77ull) % 3 == 0) {
      max_.data()[i] = min_.data()[i] = mean_.data()[i] = top;
    }
  }
  // Spikes are sensor artefacts: a lone high return in the max layer only... they are modelled
  // as noise objects above, so nothing more here.
  (void)flight;
}

void DayBuilder::Build(DayFlight* flight) {
  // Reuse the buffers the caller passed in (and, for one band, the thread's scratch).
  auto take = [&](std::string_view name, Layer* dst) {
    if (flight->dem.Has(name)) *dst = std::move(flight->dem.at(name));
  };
  if (cfg_.three_band) {
    take(layers::kMax, &max_);
    take(layers::kMin, &min_);
    take(layers::kMean, &mean_);
  } else {
    take(layers::kElevation, &mean_);
    max_ = std::move(scratch_.max);
    min_ = std::move(scratch_.min);
  }
  ground_ = std::move(flight->truth.ground);
  if (flight->ortho.has_value()) {
    rgb_ = std::move(flight->ortho->rgb);
    surface_ = std::move(flight->ortho->surface);
  }
  flight->date = site_.dates[day_];
  flight->truth.day = day_;
  flight->truth.objects.clear();
  FillGround(&ground_);
  max_.Reset(rows_, cols_, 0.0f);
  min_.Reset(rows_, cols_, 0.0f);
  mean_.Reset(rows_, cols_, 0.0f);
  if (cfg_.with_ortho) {
    rgb_.assign(static_cast<std::size_t>(rows_) * cols_ * 3, 0);
    surface_.assign(static_cast<std::size_t>(rows_) * cols_, 0);
  } else {
    rgb_.clear();
    surface_.clear();
  }
  PlaceStatics();
  PlaceDaily();
  FinishObjects(flight);
  SensorPass(flight);
  LayeredRaster dem(grid_);
  if (cfg_.three_band) {
    (void)dem.Add(layers::kMax, std::move(max_));
    (void)dem.Add(layers::kMin, std::move(min_));
    (void)dem.Add(layers::kMean, std::move(mean_));
  } else {
    (void)dem.Add(layers::kElevation, std::move(mean_));
    scratch_.max = std::move(max_);
    scratch_.min = std::move(min_);
  }
  flight->dem = std::move(dem);
  if (cfg_.with_ortho) {
    flight->ortho = Orthophoto{rows_, cols_, std::move(rgb_), std::move(surface_)};
  } else {
    flight->ortho.reset();
  }
  flight->truth.ground = std::move(ground_);
}

}  // namespace

absl::StatusOr<DayFlight> SiteSimulator::Day(int day) const {
  if (day < 0 || day >= config_.num_days)
    return absl::OutOfRangeError(
        absl::StrCat("day ", day, " is outside [0, ", config_.num_days, ")"));
  DayFlight flight;
  DayBuilder builder(config_, site_, *layout_, day);
  builder.Build(&flight);
  return flight;
}

absl::Status SiteSimulator::DayInto(int day, DayFlight* flight) const {
  if (flight == nullptr) return absl::InvalidArgumentError("DayInto: flight is null");
  if (day < 0 || day >= config_.num_days)
    return absl::OutOfRangeError(
        absl::StrCat("day ", day, " is outside [0, ", config_.num_days, ")"));
  DayBuilder builder(config_, site_, *layout_, day);
  builder.Build(flight);
  return absl::OkStatus();
}

// ---------------------------------------------------------------------------------------------
std::vector<DriveStep> SiteSimulator::Drive(double step_m, double max_range_m) const {
  std::vector<DriveStep> steps;
  if (!(step_m > 0.0) || site_.roads.empty()) return steps;
  const std::vector<WorldPoint>& route = site_.roads[0];
  double carry = 0.0;  // distance along the current segment of the next step
  for (std::size_t k = 0; k + 1 < route.size(); ++k) {
    const WorldPoint a = route[k], b = route[k + 1];
    const double len = std::hypot(b.x - a.x, b.y - a.y);
    if (len <= 0.0) continue;
    const double yaw = std::atan2(b.y - a.y, b.x - a.x);
    double s = carry;
    for (; s <= len + 1e-9; s += step_m) {
      DriveStep st;
      st.pose.position = {a.x + (b.x - a.x) * s / len, a.y + (b.y - a.y) * s / len};
      st.pose.yaw = yaw;
      steps.push_back(st);
    }
    carry = s - len;
  }
  const double r2max = max_range_m * max_range_m;
  for (std::size_t i = 0; i < steps.size(); ++i) {
    DriveStep& st = steps[i];
    if (i > 0) {
      const Pose2D& prev = steps[i - 1].pose;
      const double dx = st.pose.position.x - prev.position.x,
                   dy = st.pose.position.y - prev.position.y;
      const double c = std::cos(prev.yaw), s = std::sin(prev.yaw);
      st.odom_forward = dx * c + dy * s;
      st.odom_left = -dx * s + dy * c;
      st.odom_yaw = Wrap(st.pose.yaw - prev.yaw);
    }
    const double hc = std::cos(st.pose.yaw), hs = std::sin(st.pose.yaw);
    double best_left = r2max, best_right = r2max;
    for (std::size_t j = 0; j < site_.landmarks.size(); ++j) {
      const double dx = site_.landmarks[j].position.x - st.pose.position.x;
      const double dy = site_.landmarks[j].position.y - st.pose.position.y;
      const double d2 = dx * dx + dy * dy;
      const double cross = hc * dy - hs * dx;
      if (cross > 1e-9 && d2 <= best_left) {
        best_left = d2;
        st.left_landmark = static_cast<int>(j);
      } else if (cross < -1e-9 && d2 <= best_right) {
        best_right = d2;
        st.right_landmark = static_cast<int>(j);
      }
    }
    st.left_distance = st.left_landmark >= 0 ? std::sqrt(best_left) : -1.0;
    st.right_distance = st.right_landmark >= 0 ? std::sqrt(best_right) : -1.0;
  }
  return steps;
}

}  // namespace digmap::sim
