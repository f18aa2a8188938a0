// Site simulator: validates the config, builds the site (layout, terrain) and orchestrates
// each day (objects, ground, sensor); the drive along the site roads.
#include "core/sim/site_simulator.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/time/civil_time.h"
#include "core/sim/family_day.h"
#include "core/sim/layout.h"
#include "core/sim/objects.h"
#include "core/sim/objects_classic.h"
#include "core/sim/placement.h"
#include "core/sim/rng.h"
#include "core/sim/terrain.h"

namespace digmap::sim {
namespace {

using internal::kPi;

double Wrap(double a) {
  while (a > kPi) a -= 2 * kPi;
  while (a < -kPi) a += 2 * kPi;
  return a;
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

HeightRange ClassHeightRange(ObjectClass c, const SimConfig& config) {
  if (config.object_family == 0 && config.terrain_family == 0 && config.sensor_family == 0 &&
      config.layout != 2)
    return ClassHeightRange(c);
  auto [lo, hi] = FamilyHeightRange(config.object_family, c);
  HeightRange r{std::max(0.5f, lo - 0.6f), hi + 0.35f};
  if (c == ObjectClass::kNoise && config.sensor_family != 0) r.max = 61.0f;
  return r;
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
  if (layout < 0 || layout > 2)
    return absl::InvalidArgumentError(
        absl::StrCat("SimConfig.layout must be 0, 1 or 2, got ", layout));
  for (const auto& [name, v] : {std::pair<const char*, int>{"object_family", object_family},
                                {"terrain_family", terrain_family},
                                {"sensor_family", sensor_family}}) {
    if (v < 0 || v > 3)
      return absl::InvalidArgumentError(
          absl::StrCat("SimConfig.", name, " must be in [0, 3], got ", v));
  }
  if (density_pts_m2.has_value() && !(*density_pts_m2 >= 1.0 && *density_pts_m2 <= 1000.0))
    return absl::InvalidArgumentError("SimConfig.density_pts_m2 must be in [1, 1000]");
  if (range_noise_m.has_value() && !(*range_noise_m >= 0.0 && *range_noise_m <= 0.2))
    return absl::InvalidArgumentError("SimConfig.range_noise_m must be in [0, 0.2] m");
  if (sensor_family == 0 && (density_pts_m2 || range_noise_m || odd_rows || gap_fill))
    return absl::InvalidArgumentError(
        "SimConfig: density, range noise, odd-row mode and gap fill need sensor_family >= 1");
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

struct SiteSimulator::Layout : internal::LayoutData {
  bool classic = true;  // the classic engine (every family 0, layout 0 or 1)
  internal::FamilySite family;
};

namespace {

bool IsClassic(const SimConfig& c) {
  return c.object_family == 0 && c.terrain_family == 0 && c.sensor_family == 0 &&
         (c.layout == 0 || c.layout == 1) && !c.density_pts_m2 && !c.range_noise_m && !c.odd_rows &&
         !c.gap_fill;
}

}  // namespace

absl::StatusOr<SiteSimulator> SiteSimulator::Create(const SimConfig& config) {
  if (absl::Status st = config.Validate(); !st.ok()) return st;
  SiteSimulator sim;
  sim.config_ = config;
  if (config.one_band.has_value()) sim.config_.three_band = !*config.one_band;
  SiteGrid& grid = sim.site_.grid;
  grid.crs = config.crs;
  grid.origin_x = config.origin_x;
  grid.origin_y = config.origin_y;
  grid.cell_size = config.cell_size;
  grid.rows = static_cast<int>(std::lround(config.height_m / config.cell_size));
  grid.cols = static_cast<int>(std::lround(config.width_m / config.cell_size));
  if (absl::Status st = grid.Validate(); !st.ok()) return absl::InvalidArgumentError(st.message());

  auto layout = std::make_shared<Layout>();
  if (config.layout == 2) {
    internal::BuildRandomLayout(config, grid, layout.get());
  } else {
    internal::BuildClassicLayout(config, grid, layout.get());
  }
  layout->classic = IsClassic(config);
  internal::FamilySite& fs = layout->family;
  if (config.terrain_family == 0) {
    internal::FillClassicTerrain(config, grid, *layout, &sim.site_.true_terrain);
  } else {
    fs.terrain = internal::PlanFamilyTerrain(config, grid, *layout, &sim.site_.true_terrain);
  }
  if (!layout->classic) {
    for (int d = 0; d < config.num_days; ++d)
      fs.works.push_back(config.terrain_family == 0 ? internal::ClassicEarthworks(*layout, d)
                                                    : internal::FamilyEarthworks(fs.terrain, d));
    fs.plan = internal::PlanObjects(config, *layout, fs.works);
  }

  auto world = [&](double x, double y) { return WorldPoint{grid.origin_x + x, grid.origin_y + y}; };
  for (const internal::AreaDef& a : layout->areas) {
    UsualArea u;
    u.object_class = a.cls;
    if (!a.poly.empty()) {
      for (const WorldPoint& p : a.poly) u.polygon.push_back(world(p.x, p.y));
    } else if (a.hl > 0.0) {
      const double c = std::cos(a.yaw), s = std::sin(a.yaw);
      for (const auto& [su, sv] : {std::pair{-1.0, -1.0}, {1.0, -1.0}, {1.0, 1.0}, {-1.0, 1.0}})
        u.polygon.push_back(
            world(a.cx + su * a.hl * c - sv * a.hw * s, a.cy + su * a.hl * s + sv * a.hw * c));
    } else {
      u.polygon = {world(a.rect.x0, a.rect.y0), world(a.rect.x1, a.rect.y0),
                   world(a.rect.x1, a.rect.y1), world(a.rect.x0, a.rect.y1)};
    }
    u.first_day = a.first_day;
    u.last_day = a.last_day;
    sim.site_.areas.push_back(std::move(u));
  }
  // Landmarks: centres of the areas valid on the last day, then the fixed things.
  const int last = config.num_days - 1;
  for (const internal::AreaDef& a : layout->areas) {
    if (a.first_day > last || a.last_day < last) continue;
    const WorldPoint centre =
        a.hl > 0.0 ? WorldPoint{a.cx, a.cy} : WorldPoint{a.rect.cx(), a.rect.cy()};
    sim.site_.landmarks.push_back(
        Landmark{std::string(ObjectClassName(a.cls)), world(centre.x, centre.y)});
  }
  for (const internal::StaticDef& s : layout->statics) {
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
  sim.site_.road_width = layout->road_width;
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

absl::StatusOr<DayFlight> SiteSimulator::Day(int day) const {
  if (day < 0 || day >= config_.num_days)
    return absl::OutOfRangeError(
        absl::StrCat("day ", day, " is outside [0, ", config_.num_days, ")"));
  DayFlight flight;
  if (layout_->classic) {
    internal::BuildClassicDay(config_, site_, *layout_, day, &flight);
  } else {
    internal::BuildFamilyDay(config_, site_, *layout_, layout_->family, day, &flight);
  }
  return flight;
}

absl::Status SiteSimulator::DayInto(int day, DayFlight* flight) const {
  if (flight == nullptr) return absl::InvalidArgumentError("DayInto: flight is null");
  if (day < 0 || day >= config_.num_days)
    return absl::OutOfRangeError(
        absl::StrCat("day ", day, " is outside [0, ", config_.num_days, ")"));
  if (layout_->classic) {
    internal::BuildClassicDay(config_, site_, *layout_, day, flight);
  } else {
    internal::BuildFamilyDay(config_, site_, *layout_, layout_->family, day, flight);
  }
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
