// Tests of the site simulator: determinism, ground truth against the rasters, sensor model,
// layout, change event and drive.
#include "core/sim/site_simulator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

namespace digmap::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

const SiteSimulator& Tiny() {
  static const SiteSimulator* sim = new SiteSimulator(*SiteSimulator::Create(SimConfig::Tiny()));
  return *sim;
}

const SiteSimulator& Default() {
  static const SiteSimulator* sim = new SiteSimulator(*SiteSimulator::Create(SimConfig::Default()));
  return *sim;
}

const DayFlight& DefaultDay(int day) {
  static std::vector<DayFlight>* days = [] {
    auto* v = new std::vector<DayFlight>();
    for (int d = 0; d < 3; ++d) v->push_back(*Default().Day(d));
    return v;
  }();
  return (*days)[day];
}

bool AreaValidOn(const UsualArea& a, int day) { return a.first_day <= day && day <= a.last_day; }

TEST(SimConfigTest, RejectsBadConfigs) {
  SimConfig c = SimConfig::Tiny();
  c.cell_size = 0.0;
  EXPECT_EQ(SiteSimulator::Create(c).status().code(), absl::StatusCode::kInvalidArgument);
  c = SimConfig::Tiny();
  c.num_days = 0;
  EXPECT_EQ(SiteSimulator::Create(c).status().code(), absl::StatusCode::kInvalidArgument);
  c = SimConfig::Tiny();
  c.layout = 3;
  EXPECT_EQ(SiteSimulator::Create(c).status().code(), absl::StatusCode::kInvalidArgument);
  c = SimConfig::Tiny();
  c.first_date = "April 1st";
  EXPECT_EQ(SiteSimulator::Create(c).status().code(), absl::StatusCode::kInvalidArgument);
  c = SimConfig::Tiny();
  c.width_m = 5.0;
  EXPECT_EQ(SiteSimulator::Create(c).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(SiteSimulatorTest, TinyGridAndDates) {
  const SiteTruth& site = Tiny().site();
  EXPECT_EQ(site.grid.rows, 160);
  EXPECT_EQ(site.grid.cols, 240);
  EXPECT_EQ(site.grid.crs, "EPSG:6691");
  EXPECT_DOUBLE_EQ(site.grid.origin_x, 381000.0);
  EXPECT_DOUBLE_EQ(site.grid.cell_size, 0.25);
  ASSERT_EQ(site.dates.size(), 2u);
  EXPECT_EQ(site.dates[0], "2026-04-01");
  EXPECT_LT(site.dates[0], site.dates[1]);
  EXPECT_EQ(site.true_terrain.rows(), 160);
  EXPECT_EQ(site.true_terrain.CountValid(), site.grid.num_cells());
  EXPECT_TRUE(site.grid.Contains(site.entrance.position));
}

TEST(SiteSimulatorTest, DayOutOfRange) {
  EXPECT_EQ(Tiny().Day(2).status().code(), absl::StatusCode::kOutOfRange);
  EXPECT_EQ(Tiny().Day(-1).status().code(), absl::StatusCode::kOutOfRange);
}

TEST(SiteSimulatorTest, SameSeedGivesIdenticalDays) {
  auto other = SiteSimulator::Create(SimConfig::Tiny());
  ASSERT_TRUE(other.ok());
  for (int d = 0; d < 2; ++d) {
    auto a = Tiny().Day(d);
    auto b = other->Day(d);
    ASSERT_TRUE(a.ok() && b.ok());
    for (const char* name : {"max", "min", "mean"}) EXPECT_TRUE(a->dem.at(name) == b->dem.at(name));
    EXPECT_TRUE(a->truth.labels == b->truth.labels);
    EXPECT_TRUE(a->truth.ground == b->truth.ground);
    ASSERT_EQ(a->truth.objects.size(), b->truth.objects.size());
    // Same simulator twice too.
    auto c = Tiny().Day(d);
    EXPECT_TRUE(a->dem.at("max") == c->dem.at("max"));
  }
}

TEST(SiteSimulatorTest, DayIntoReusesBuffersAndMatchesDay) {
  for (bool three : {true, false}) {
    SimConfig c = SimConfig::Tiny();
    c.three_band = three;
    c.with_ortho = true;
    auto sim = SiteSimulator::Create(c);
    ASSERT_TRUE(sim.ok());
    DayFlight reused;
    ASSERT_TRUE(sim->DayInto(0, &reused).ok());
    const float* before = reused.truth.ground.data();
    ASSERT_TRUE(sim->DayInto(1, &reused).ok());
    EXPECT_EQ(reused.truth.ground.data(), before);  // same allocation
    const DayFlight fresh = *sim->Day(1);
    EXPECT_EQ(reused.date, fresh.date);
    EXPECT_EQ(reused.dem.LayerNames(), fresh.dem.LayerNames());
    for (const std::string& name : fresh.dem.LayerNames())
      EXPECT_TRUE(reused.dem.at(name) == fresh.dem.at(name)) << name;
    EXPECT_TRUE(reused.truth.labels == fresh.truth.labels);
    EXPECT_TRUE(reused.truth.ground == fresh.truth.ground);
    ASSERT_EQ(reused.truth.objects.size(), fresh.truth.objects.size());
    ASSERT_TRUE(reused.ortho.has_value());
    EXPECT_EQ(reused.ortho->rgb, fresh.ortho->rgb);
    EXPECT_EQ(reused.ortho->surface, fresh.ortho->surface);
    EXPECT_EQ(sim->DayInto(5, &reused).code(), absl::StatusCode::kOutOfRange);
    EXPECT_EQ(sim->DayInto(0, nullptr).code(), absl::StatusCode::kInvalidArgument);
  }
}

TEST(SiteSimulatorTest, DifferentSeedDiffers) {
  SimConfig c = SimConfig::Tiny();
  c.seed = 2;
  auto other = SiteSimulator::Create(c);
  ASSERT_TRUE(other.ok());
  auto a = Tiny().Day(0);
  auto b = other->Day(0);
  EXPECT_FALSE(a->dem.at("max") == b->dem.at("max"));
  EXPECT_FALSE(a->truth.labels == b->truth.labels);
  EXPECT_FALSE(Tiny().site().true_terrain == other->site().true_terrain);
}

// Every object's height is in its class's stated range, and the DEM agrees with it.
void CheckHeights(const SiteSimulator& sim, const DayFlight& f) {
  const Layer& mx = f.dem.at("max");
  const Layer& g = f.truth.ground;
  int checked = 0;
  for (const TruthObject& o : f.truth.objects) {
    const HeightRange range = ClassHeightRange(o.object_class);
    EXPECT_GE(o.height, range.min) << o.kind << " " << o.id;
    EXPECT_LE(o.height, range.max) << o.kind << " " << o.id;
    if (o.object_class != ObjectClass::kNoise) {
      EXPECT_GE(o.height, 0.5f) << o.kind;
    }
    float measured = -1e9f;
    for (const CellIndex& c : o.cells) {
      const float v = mx.at(c);
      if (!std::isnan(v)) measured = std::max(measured, v - g.at(c));
    }
    if (measured < -1e8f) continue;  // all cells missing (a spike in a dropout)
    // The max layer carries each cell's highest return (+ noise <= 0.15 m); odd rows carry
    // the mean, so the measured max may be lower for one-row objects.
    EXPECT_LE(measured, o.height + 0.16f) << o.kind;
    if (o.cells.size() >= 12) {
      EXPECT_GE(measured, range.min - 0.35f) << o.kind << " " << o.id;
      EXPECT_GE(measured, 0.75f * o.height - 0.1f) << o.kind << " " << o.id;
    }
    ++checked;
  }
  EXPECT_GT(checked, 5);
  (void)sim;
}

// Table of unusual configs: invariants hold for any seed, size, cell size and layout.
TEST(SiteSimulatorTest, InvariantsHoldAcrossConfigs) {
  struct Case {
    std::uint64_t seed;
    double w, h, cell;
    int layout;
    bool three;
  };
  const Case cases[] = {{3, 30, 25, 0.25, 0, true},
                        {4, 90, 60, 0.25, 1, true},
                        {5, 220, 160, 0.5, 0, false},
                        {6, 120, 300, 1.0, 1, true},
                        {7, 45, 45, 0.1, 0, true}};
  for (const Case& k : cases) {
    SimConfig c = SimConfig::Tiny();
    c.seed = k.seed;
    c.width_m = k.w;
    c.height_m = k.h;
    c.cell_size = k.cell;
    c.layout = k.layout;
    c.three_band = k.three;
    c.num_days = 3;
    auto sim = SiteSimulator::Create(c);
    ASSERT_TRUE(sim.ok()) << sim.status();
    for (int d = 0; d < 3; ++d) {
      auto f = sim->Day(d);
      ASSERT_TRUE(f.ok());
      std::int64_t cells = 0;
      for (const TruthObject& o : f->truth.objects) {
        const HeightRange r = ClassHeightRange(o.object_class);
        EXPECT_GE(o.height, r.min) << o.kind << " seed " << k.seed;
        EXPECT_LE(o.height, r.max) << o.kind << " seed " << k.seed;
        EXPECT_FALSE(o.cells.empty());
        for (const CellIndex& cell : o.cells) {
          ASSERT_TRUE(sim->site().grid.Contains(cell));
          EXPECT_EQ(f->truth.labels.at(cell), static_cast<float>(ToIndex(o.object_class)));
        }
        cells += static_cast<std::int64_t>(o.cells.size());
      }
      EXPECT_EQ(f->truth.labels.CountValid(), cells);
      EXPECT_GT(f->truth.objects.size(), 3u);
      const Layer& top = f->dem.Has("max") ? f->dem.at("max") : f->dem.at("elevation");
      EXPECT_GT(top.CountValid(), top.size() * 8 / 10);
    }
    EXPECT_FALSE(sim->Drive().empty());
  }
}

TEST(SiteSimulatorTest, ObjectHeightsWithinClassRangesAndMatchDem) {
  for (int d = 0; d < 2; ++d) CheckHeights(Tiny(), *Tiny().Day(d));
  for (int d = 0; d < 3; ++d) CheckHeights(Default(), DefaultDay(d));
}

TEST(SiteSimulatorTest, FootprintsInsideSite) {
  const SiteGrid& grid = Default().site().grid;
  const double x1 = grid.origin_x + grid.width_m(), y1 = grid.origin_y + grid.height_m();
  for (int d = 0; d < 3; ++d) {
    for (const TruthObject& o : DefaultDay(d).truth.objects) {
      ASSERT_FALSE(o.cells.empty());
      ASSERT_GE(o.footprint.size(), 4u);
      for (const CellIndex& c : o.cells) EXPECT_TRUE(grid.Contains(c));
      for (const WorldPoint& p : o.footprint) {
        EXPECT_GE(p.x, grid.origin_x);
        EXPECT_LE(p.x, x1);
        EXPECT_GE(p.y, grid.origin_y);
        EXPECT_LE(p.y, y1);
      }
      for (const WorldPoint& p : o.box.Corners()) EXPECT_TRUE(grid.Contains(p)) << o.kind;
      // The box holds the object's cells (centre within half a cell).
      OrientedBox grown = o.box;
      grown.length += grid.cell_size * 1.5;
      grown.width += grid.cell_size * 1.5;
      for (const CellIndex& c : o.cells) EXPECT_TRUE(grown.Contains(grid.CellCenter(c))) << o.kind;
    }
  }
}

TEST(SiteSimulatorTest, LabelsMatchObjects) {
  const DayFlight& f = DefaultDay(0);
  std::int64_t object_cells = 0;
  std::set<std::int64_t> ids;
  for (const TruthObject& o : f.truth.objects) {
    EXPECT_TRUE(ids.insert(o.id).second) << "duplicate id " << o.id;
    for (const CellIndex& c : o.cells) {
      EXPECT_EQ(f.truth.labels.at(c), static_cast<float>(ToIndex(o.object_class)));
    }
    object_cells += static_cast<std::int64_t>(o.cells.size());
  }
  // No cell belongs to two objects and no label lacks an object.
  EXPECT_EQ(f.truth.labels.CountValid(), object_cells);
}

TEST(SiteSimulatorTest, EveryClassAppearsOnTheDefaultSite) {
  std::set<ObjectClass> seen;
  for (const TruthObject& o : DefaultDay(0).truth.objects) seen.insert(o.object_class);
  EXPECT_EQ(seen.size(), static_cast<std::size_t>(kNumObjectClasses));
}

TEST(SiteSimulatorTest, ThreeBandAlternateRows) {
  const DayFlight& f = DefaultDay(0);
  const Layer& mx = f.dem.at("max");
  const Layer& mn = f.dem.at("min");
  const Layer& me = f.dem.at("mean");
  std::int64_t even = 0, even_distinct = 0;
  for (int r = 0; r < mx.rows(); ++r) {
    for (int c = 0; c < mx.cols(); ++c) {
      const float a = mx.at(r, c), b = mn.at(r, c), m = me.at(r, c);
      EXPECT_EQ(std::isnan(a), std::isnan(b));
      EXPECT_EQ(std::isnan(a), std::isnan(m));
      if (std::isnan(a)) continue;
      if (r % 2 == 1) {
        ASSERT_EQ(a, b) << r << "," << c;
        ASSERT_EQ(a, m) << r << "," << c;
      } else {
        ASSERT_GE(a, m);
        ASSERT_GE(m, b);
        ++even;
        even_distinct += (a > m && m > b) ? 1 : 0;
      }
    }
  }
  EXPECT_GT(even_distinct, even * 9 / 10);
}

TEST(SiteSimulatorTest, OneBandOption) {
  SimConfig c = SimConfig::Tiny();
  c.three_band = false;
  c.with_ortho = true;
  auto sim = SiteSimulator::Create(c);
  ASSERT_TRUE(sim.ok());
  auto f = sim->Day(0);
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f->dem.LayerNames(), std::vector<std::string>{"elevation"});
  ASSERT_TRUE(f->ortho.has_value());
  EXPECT_EQ(f->ortho->rows, 160);
  EXPECT_EQ(f->ortho->cols, 240);
  EXPECT_EQ(f->ortho->rgb.size(), 160u * 240u * 3u);
  ASSERT_EQ(f->ortho->surface.size(), 160u * 240u);
  // Surface truth agrees with the object labels and the road.
  std::set<int> seen;
  for (int r = 0; r < 160; ++r) {
    for (int c = 0; c < 240; ++c) {
      const int s = f->ortho->surface[static_cast<std::size_t>(r) * 240 + c];
      seen.insert(s);
      const float l = f->truth.labels.at(r, c);
      if (l == static_cast<float>(ToIndex(ObjectClass::kDumpTruck)) ||
          l == static_cast<float>(ToIndex(ObjectClass::kPersonalVehicle))) {
        EXPECT_EQ(s, static_cast<int>(Surface::kVehicle));
      }
      if (std::isnan(l)) {
        EXPECT_LE(s, static_cast<int>(Surface::kVegetation));
      }
    }
  }
  for (Surface s : {Surface::kSoil, Surface::kRoad, Surface::kVegetation, Surface::kBuilding,
                    Surface::kVehicle, Surface::kMaterial})
    EXPECT_TRUE(seen.count(static_cast<int>(s))) << static_cast<int>(s);
  // Same objects as the 3-band run.
  const DayFlight three = *Tiny().Day(0);
  EXPECT_EQ(f->truth.objects.size(), three.truth.objects.size());
}

TEST(SiteSimulatorTest, MissingCellsPresentButRare) {
  for (int d = 0; d < 3; ++d) {
    const Layer& mx = DefaultDay(d).dem.at("max");
    const double missing = 1.0 - static_cast<double>(mx.CountValid()) / mx.size();
    EXPECT_GT(missing, 0.003);
    EXPECT_LT(missing, 0.08);
  }
  // Interior scattered dropouts (not only at the border).
  const Layer& mx = DefaultDay(0).dem.at("max");
  int interior = 0;
  for (int r = 40; r < mx.rows() - 40; ++r)
    for (int c = 40; c < mx.cols() - 40; ++c) interior += std::isnan(mx.at(r, c)) ? 1 : 0;
  EXPECT_GT(interior, 100);
}

TEST(SiteSimulatorTest, OcclusionShadowsBesideTallObjects) {
  // Some missing ground cells touch an object cell.
  const DayFlight& f = DefaultDay(0);
  const Layer& mx = f.dem.at("max");
  int beside = 0;
  for (int r = 1; r + 1 < mx.rows(); ++r) {
    for (int c = 0; c < mx.cols(); ++c) {
      if (!std::isnan(mx.at(r, c)) || !std::isnan(f.truth.labels.at(r, c))) continue;
      if (!std::isnan(f.truth.labels.at(r - 1, c)) || !std::isnan(f.truth.labels.at(r + 1, c)))
        ++beside;
    }
  }
  EXPECT_GT(beside, 50);
}

TEST(SiteSimulatorTest, AreaChangeEvent) {
  SimConfig c = SimConfig::Tiny();
  c.num_days = 6;
  auto sim = SiteSimulator::Create(c);
  ASSERT_TRUE(sim.ok());
  const SiteTruth& site = sim->site();
  ASSERT_EQ(site.change_day, 2);
  const UsualArea* old_area = nullptr;
  const UsualArea* new_area = nullptr;
  for (const UsualArea& a : site.areas) {
    if (a.last_day == site.change_day) old_area = &a;
    if (a.first_day == site.change_day + 1) new_area = &a;
  }
  ASSERT_NE(old_area, nullptr);
  ASSERT_NE(new_area, nullptr);
  EXPECT_EQ(old_area->object_class, new_area->object_class);
  // The objects of that class follow the area.
  auto count_in = [&](int day, const UsualArea& a) {
    int n = 0;
    const DayFlight f = *sim->Day(day);
    for (const TruthObject& o : f.truth.objects)
      if (o.object_class == a.object_class && PolygonContains(a.polygon, o.box.center)) ++n;
    return n;
  };
  // (A stray object may stand in the other zone.)
  EXPECT_GT(count_in(0, *old_area), count_in(0, *new_area) + 1);
  EXPECT_GT(count_in(4, *new_area), count_in(4, *old_area) + 1);
  // Tiny default (2 days): the change happens after day 0.
  EXPECT_EQ(Tiny().site().change_day, 0);
}

TEST(SiteSimulatorTest, MostObjectsInTheirUsualAreas) {
  const SiteTruth& site = Default().site();
  for (int d = 0; d < 3; ++d) {
    int total = 0, inside = 0, flagged_out = 0;
    for (const TruthObject& o : DefaultDay(d).truth.objects) {
      if (o.object_class == ObjectClass::kNoise) continue;
      ++total;
      bool in = false;
      for (const UsualArea& a : site.areas)
        if (a.object_class == o.object_class && AreaValidOn(a, d) &&
            PolygonContains(a.polygon, o.box.center))
          in = true;
      if (o.in_usual_area) {
        EXPECT_TRUE(in) << o.kind << " " << o.id;
      } else {
        ++flagged_out;
      }
      inside += in ? 1 : 0;
    }
    EXPECT_GT(total, 30);
    EXPECT_GT(inside, total * 3 / 4);
    if (d == 1) {
      EXPECT_GE(flagged_out, 2);  // day 1 of the default site is atypical
    }
  }
}

TEST(SiteSimulatorTest, VehiclesParkCloseTogether) {
  // Some pairs of vehicles of the same class stand 0.4-1.1 m apart (box to box).
  int close = 0;
  const auto& objs = DefaultDay(0).truth.objects;
  for (std::size_t i = 0; i < objs.size(); ++i) {
    for (std::size_t j = i + 1; j < objs.size(); ++j) {
      const TruthObject &a = objs[i], &b = objs[j];
      if (a.object_class != b.object_class) continue;
      if (a.object_class != ObjectClass::kDumpTruck &&
          a.object_class != ObjectClass::kPersonalVehicle)
        continue;
      const double dx = a.box.center.x - b.box.center.x, dy = a.box.center.y - b.box.center.y;
      const double lateral = std::abs(-dx * std::sin(a.box.yaw) + dy * std::cos(a.box.yaw));
      const double along = std::abs(dx * std::cos(a.box.yaw) + dy * std::sin(a.box.yaw));
      const double gap = lateral - 0.5 * (a.box.width + b.box.width);
      if (along < 1.5 && gap > 0.3 && gap < 1.2) ++close;
    }
  }
  EXPECT_GE(close, 3);
}

// 8-connected clusters of cells more than 0.5 m above the true ground (the paper's objects).
TEST(SiteSimulatorTest, CloseVehiclesSometimesMergeIntoOneCluster) {
  const DayFlight& f = DefaultDay(0);
  const Layer& mx = f.dem.at("max");
  const int rows = mx.rows(), cols = mx.cols();
  std::vector<int> owner(static_cast<std::size_t>(rows) * cols, -1);
  for (std::size_t i = 0; i < f.truth.objects.size(); ++i)
    for (const CellIndex& c : f.truth.objects[i].cells)
      owner[static_cast<std::size_t>(c.row) * cols + c.col] = static_cast<int>(i);
  std::vector<int> comp(owner.size(), -1);
  int merged_vehicles = 0, single = 0, multi = 0;
  std::vector<int> stack;
  for (int start = 0; start < rows * cols; ++start) {
    const int r0 = start / cols, c0 = start % cols;
    if (comp[start] >= 0 || !(mx.at(r0, c0) - f.truth.ground.at(r0, c0) > 0.5f)) continue;
    std::set<int> objs;
    stack.assign(1, start);
    comp[start] = start;
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      if (owner[i] >= 0) objs.insert(owner[i]);
      const int r = i / cols, c = i % cols;
      for (int dr = -1; dr <= 1; ++dr)
        for (int dc = -1; dc <= 1; ++dc) {
          const int rr = r + dr, cc = c + dc;
          if (rr < 0 || rr >= rows || cc < 0 || cc >= cols) continue;
          const int j = rr * cols + cc;
          if (comp[j] >= 0 || !(mx.at(rr, cc) - f.truth.ground.at(rr, cc) > 0.5f)) continue;
          comp[j] = start;
          stack.push_back(j);
        }
    }
    if (objs.size() == 1) ++single;
    if (objs.size() >= 2) {
      ++multi;
      int vehicles = 0;
      for (int o : objs) {
        const ObjectClass c = f.truth.objects[o].object_class;
        vehicles += (c == ObjectClass::kDumpTruck || c == ObjectClass::kPersonalVehicle ||
                     c == ObjectClass::kConstructionVehicle)
                        ? 1
                        : 0;
      }
      merged_vehicles += vehicles >= 2 ? 1 : 0;
    }
  }
  EXPECT_GE(merged_vehicles, 3);
  EXPECT_GT(single, 2 * multi);
}

TEST(SiteSimulatorTest, TerrainSlopesBelowThirtyDegrees) {
  for (const SiteSimulator* sim : {&Tiny(), &Default()}) {
    const Layer& t = sim->site().true_terrain;
    const double cs = sim->site().grid.cell_size;
    double max_slope = 0.0, relief = t.ComputeStats().max - t.ComputeStats().min;
    for (int r = 1; r + 1 < t.rows(); ++r) {
      for (int c = 1; c + 1 < t.cols(); ++c) {
        const double gx = (t.at(r, c + 1) - t.at(r, c - 1)) / (2 * cs);
        const double gy = (t.at(r - 1, c) - t.at(r + 1, c)) / (2 * cs);
        max_slope = std::max(max_slope, std::hypot(gx, gy));
      }
    }
    EXPECT_LT(std::atan(max_slope) * 180.0 / kPi, 30.0);
    EXPECT_GT(std::atan(max_slope) * 180.0 / kPi, 10.0);  // the pit / embankment flanks
    EXPECT_GT(relief, 1.0);
  }
}

TEST(SiteSimulatorTest, GroundChangesByCentimetresFromDayToDay) {
  const Layer& g0 = DefaultDay(0).truth.ground;
  const Layer& g1 = DefaultDay(1).truth.ground;
  double sum = 0.0, max_diff = 0.0;
  for (std::int64_t i = 0; i < g0.size(); ++i) {
    const double d = std::abs(g0.data()[i] - g1.data()[i]);
    sum += d;
    max_diff = std::max(max_diff, d);
  }
  const double mean = sum / static_cast<double>(g0.size());
  EXPECT_GT(mean, 0.005);
  EXPECT_LT(mean, 0.05);
  EXPECT_LT(max_diff, 0.3);
}

TEST(SiteSimulatorTest, LayoutOneDiffers) {
  SimConfig c = SimConfig::Tiny();
  c.layout = 1;
  auto sim = SiteSimulator::Create(c);
  ASSERT_TRUE(sim.ok());
  const SiteTruth& a = Tiny().site();
  const SiteTruth& b = sim->site();
  ASSERT_EQ(a.areas.size(), b.areas.size());
  // The personal-vehicle areas are far apart.
  auto centre = [](const UsualArea& u) {
    double x = 0, y = 0;
    for (const WorldPoint& p : u.polygon) x += p.x / u.polygon.size(), y += p.y / u.polygon.size();
    return WorldPoint{x, y};
  };
  for (std::size_t i = 0; i < a.areas.size(); ++i) {
    if (a.areas[i].object_class != ObjectClass::kPersonalVehicle) continue;
    const WorldPoint pa = centre(a.areas[i]), pb = centre(b.areas[i]);
    EXPECT_GT(std::hypot(pa.x - pb.x, pa.y - pb.y), 20.0);
  }
  EXPECT_GT(std::abs(a.entrance.yaw - b.entrance.yaw), 1.0);
  EXPECT_TRUE(sim->Day(1).ok());
}

TEST(SiteSimulatorTest, DriveObservationsMatchLandmarkGeometry) {
  const SiteSimulator& sim = Default();
  const auto steps = sim.Drive(2.0, 60.0);
  const auto& lm = sim.site().landmarks;
  ASSERT_GT(steps.size(), 50u);
  EXPECT_NEAR(steps[0].pose.position.x, sim.site().entrance.position.x, 1e-9);
  EXPECT_NEAR(steps[0].pose.position.y, sim.site().entrance.position.y, 1e-9);
  int observed = 0;
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const DriveStep& s = steps[i];
    if (i > 0) {
      const Pose2D& p = steps[i - 1].pose;
      const double x =
          p.position.x + s.odom_forward * std::cos(p.yaw) - s.odom_left * std::sin(p.yaw);
      const double y =
          p.position.y + s.odom_forward * std::sin(p.yaw) + s.odom_left * std::cos(p.yaw);
      EXPECT_NEAR(x, s.pose.position.x, 1e-6);
      EXPECT_NEAR(y, s.pose.position.y, 1e-6);
    }
    const double hc = std::cos(s.pose.yaw), hs = std::sin(s.pose.yaw);
    double best_left = 1e18, best_right = 1e18;
    for (const Landmark& l : lm) {
      const double dx = l.position.x - s.pose.position.x, dy = l.position.y - s.pose.position.y;
      const double d = std::hypot(dx, dy);
      if (d > 60.0) continue;
      const double cross = hc * dy - hs * dx;
      if (cross > 0) best_left = std::min(best_left, d);
      if (cross < 0) best_right = std::min(best_right, d);
    }
    if (s.left_landmark >= 0) {
      const Landmark& l = lm[s.left_landmark];
      const double dx = l.position.x - s.pose.position.x, dy = l.position.y - s.pose.position.y;
      EXPECT_GT(hc * dy - hs * dx, 0.0);
      EXPECT_NEAR(s.left_distance, std::hypot(dx, dy), 1e-9);
      EXPECT_NEAR(s.left_distance, best_left, 1e-9);
      ++observed;
    } else {
      EXPECT_EQ(best_left, 1e18);
    }
    if (s.right_landmark >= 0) {
      const Landmark& l = lm[s.right_landmark];
      const double dx = l.position.x - s.pose.position.x, dy = l.position.y - s.pose.position.y;
      EXPECT_LT(hc * dy - hs * dx, 0.0);
      EXPECT_NEAR(s.right_distance, best_right, 1e-9);
    } else {
      EXPECT_EQ(best_right, 1e18);
    }
  }
  EXPECT_GT(observed, static_cast<int>(steps.size()) / 2);
  // Landmark categories: area classes plus fixed things.
  std::set<std::string> cats;
  for (const Landmark& l : lm) cats.insert(l.category);
  EXPECT_TRUE(cats.count("site_office"));
  EXPECT_TRUE(cats.count("toilet"));
  EXPECT_TRUE(cats.count("pole"));
  EXPECT_TRUE(cats.count("dump_truck"));
}

TEST(SiteSimulatorTest, StaticObjectsKeepTheirIds) {
  const DayFlight d0v = *Tiny().Day(0);
  const DayFlight d1v = *Tiny().Day(1);
  const DayFlight* d0 = &d0v;
  const DayFlight* d1 = &d1v;
  std::set<std::int64_t> a, b;
  for (const TruthObject& o : d0->truth.objects)
    if (o.kind == "site_office" || o.kind == "pole") a.insert(o.id);
  for (const TruthObject& o : d1->truth.objects)
    if (o.kind == "site_office" || o.kind == "pole") b.insert(o.id);
  EXPECT_FALSE(a.empty());
  EXPECT_EQ(a, b);
}

}  // namespace
}  // namespace digmap::sim
