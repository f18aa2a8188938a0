// Object families: kinds in their height ranges, seating on tilted ground, truth invariants,
// determinism, persistence and how the families differ.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "core/sim/family_day.h"
#include "core/sim/objects.h"
#include "core/sim/site_simulator.h"

namespace digmap::sim {
namespace {

SimConfig FamilyConfig(int object_family, std::uint64_t seed = 1) {
  SimConfig c = SimConfig::Default();
  c.num_days = 3;
  c.seed = seed;
  c.object_family = object_family;
  return c;
}

const DayFlight& FamilyDay(int family, int day) {
  static std::map<std::pair<int, int>, DayFlight>* cache =
      new std::map<std::pair<int, int>, DayFlight>();
  auto key = std::make_pair(family, day);
  auto it = cache->find(key);
  if (it == cache->end()) {
    static std::map<int, SiteSimulator>* sims = new std::map<int, SiteSimulator>();
    if (!sims->count(family)) sims->emplace(family, *SiteSimulator::Create(FamilyConfig(family)));
    it = cache->emplace(key, *sims->at(family).Day(day)).first;
  }
  return it->second;
}

TEST(ObjectKindsTest, EveryFamilyCoversEveryClassWithSeveralKinds) {
  for (int f = 1; f <= 3; ++f) {
    for (ObjectClass c : kAllObjectClasses) {
      const auto kinds = FamilyKinds(f, c);
      EXPECT_GE(kinds.size(), 3u) << "family " << f << " " << ObjectClassName(c);
      for (const auto& [k, w] : kinds) {
        ASSERT_NE(k, nullptr);
        EXPECT_EQ(k->object_class, c) << k->name;
        EXPECT_GT(w, 0.0);
      }
    }
  }
}

TEST(ObjectKindsTest, ModelsStayInTheirKindsHeightRanges) {
  const PoseHint hints[] = {{},
                            {PoseHint::Where::kParked, 0, 0},
                            {PoseHint::Where::kPitRim, 3.0, 0},
                            {PoseHint::Where::kInPit, 0, 0},
                            {PoseHint::Where::kQueued, 0, 0},
                            {PoseHint::Where::kDumping, 0, 0}};
  for (int f = 1; f <= 3; ++f) {
    for (ObjectClass c : kAllObjectClasses) {
      for (const auto& [k, w] : FamilyKinds(f, c)) {
        for (std::uint64_t seed = 0; seed < 24; ++seed) {
          const Model m = BuildModel(f, *k, seed, hints[seed % 6]);
          ASSERT_FALSE(m.solids.empty()) << k->name;
          EXPECT_EQ(m.kind, k->name);
          EXPECT_EQ(m.object_class, c);
          EXPECT_FALSE(m.pose.empty()) << k->name;
          EXPECT_LT(m.fu0, m.fu1);
          EXPECT_LT(m.fv0, m.fv1);
          // The highest top sampled on an 8 cm grid.
          float top = kNoTop;
          for (double u = m.fu0; u <= m.fu1; u += 0.08)
            for (double v = m.fv0; v <= m.fv1; v += 0.08) top = std::max(top, m.Top(u, v));
          for (const Solid& s : m.solids) top = std::max(top, m.Top(s.cx, s.cy));  // cone tips
          EXPECT_GE(top, k->min_height - 0.02f) << k->name << " family " << f << " seed " << seed;
          EXPECT_LE(top, k->max_height) << k->name << " family " << f << " seed " << seed;
          EXPECT_LE(top, m.MaxTop() + 1e-4f) << k->name;
        }
      }
    }
  }
}

TEST(ObjectKindsTest, SameSeedSameModel) {
  const KindSpec* k = FindKind("excavator_20t");
  ASSERT_NE(k, nullptr);
  const Model a = BuildModel(2, *k, 42), b = BuildModel(2, *k, 42), c = BuildModel(2, *k, 43);
  EXPECT_EQ(a.pose, b.pose);
  ASSERT_EQ(a.solids.size(), b.solids.size());
  for (double u = -4; u < 8; u += 0.5) EXPECT_EQ(a.Top(u, 0.3), b.Top(u, 0.3));
  EXPECT_NE(a.pose + std::to_string(a.Top(2, 0)), c.pose + std::to_string(c.Top(2, 0)));
}

TEST(SeatTest, RigidObjectsSitOnTheFittedPlaneOfTiltedGround) {
  constexpr double kCs = 0.25;
  Layer ground(200, 200);
  for (int r = 0; r < 200; ++r)
    for (int c = 0; c < 200; ++c) {
      const double x = (c + 0.5) * kCs, y = (200 - r - 0.5) * kCs;
      ground.at(r, c) = static_cast<float>(20.0 + 0.08 * x - 0.05 * y);
    }
  OrientedBox box;
  box.center = {25.0, 20.0};
  box.length = 6.0, box.width = 2.5, box.yaw = 0.6;
  const internal::SeatPlane p = internal::FitSeat(ground, kCs, box, 24.0, 21.0, true);
  EXPECT_NEAR(p.gx, 0.08, 1e-4);
  EXPECT_NEAR(p.gy, -0.05, 1e-4);
  EXPECT_NEAR(p.z0, 20.0 + 0.08 * 24.0 - 0.05 * 21.0, 2e-3);
  // A 0.4 m hump under a tenth of the footprint lifts a rigid object by at most 0.15 m; a pile
  // is not lifted.
  for (int r = 0; r < 200; ++r)
    for (int c = 0; c < 200; ++c) {
      const double x = (c + 0.5) * kCs, y = (200 - r - 0.5) * kCs;
      if (std::hypot(x - 25.5, y - 20.2) < 0.9) ground.at(r, c) += 0.4f;
    }
  const internal::SeatPlane lifted = internal::FitSeat(ground, kCs, box, 24.0, 21.0, true);
  const internal::SeatPlane pile = internal::FitSeat(ground, kCs, box, 24.0, 21.0, false);
  EXPECT_LE(lifted.z0 - pile.z0, 0.1501);
  EXPECT_GE(lifted.z0, pile.z0);
}

TEST(FamilySiteTest, TruthInvariants) {
  for (int f = 1; f <= 3; ++f) {
    for (int d = 0; d < 2; ++d) {
      const DayFlight& day = FamilyDay(f, d);
      const DayTruth& t = day.truth;
      EXPECT_TRUE(t.cells_are_true_surface);
      std::set<std::int64_t> ids;
      std::set<std::pair<int, int>> seen;
      std::int64_t cells = 0;
      std::set<ObjectClass> classes;
      for (const TruthObject& o : t.objects) {
        EXPECT_TRUE(ids.insert(o.id).second) << "duplicate id " << o.id;
        ASSERT_FALSE(o.cells.empty());
        classes.insert(o.object_class);
        for (const CellIndex& c : o.cells) {
          EXPECT_TRUE(seen.insert({c.row, c.col}).second) << "cell in two objects";
          EXPECT_EQ(t.labels.at(c), static_cast<float>(ToIndex(o.object_class)));
        }
        cells += static_cast<std::int64_t>(o.cells.size());
        // Height above the true ground, within the kind's range (seating on uneven ground
        // moves it by up to ~0.3 m).
        EXPECT_GT(o.height, 0.5f) << o.kind;
        const HeightRange range = ClassHeightRange(o.object_class, FamilyConfig(f));
        EXPECT_GE(o.height, range.min) << o.kind;
        EXPECT_LE(o.height, range.max) << o.kind;
        if (const KindSpec* k = FindKind(o.kind)) {
          // Cell-centre samples of a small or thin object may miss its peak.
          if (o.cells.size() >= 6 && o.box.width >= 0.8) {
            EXPECT_GE(o.height, k->min_height - 0.35f) << o.kind << " " << o.pose;
          }
          EXPECT_LE(o.height, k->max_height + 0.35f) << o.kind << " " << o.pose;
          EXPECT_FALSE(o.pose.empty());
        }
      }
      EXPECT_EQ(t.labels.CountValid(), cells);
      EXPECT_EQ(classes.size(), static_cast<std::size_t>(kNumObjectClasses)) << "family " << f;
    }
  }
}

TEST(FamilySiteTest, DemSeesTheObjectsOverTheirTruthCells) {
  for (int f = 1; f <= 3; ++f) {
    const DayFlight& day = FamilyDay(f, 0);
    const Layer& mx = day.dem.at("max");
    std::int64_t raised = 0, total = 0;
    for (const TruthObject& o : day.truth.objects) {
      for (const CellIndex& c : o.cells) {
        const float v = mx.at(c);
        if (std::isnan(v)) continue;
        ++total;
        raised += v - day.truth.ground.at(c) > 0.4f ? 1 : 0;
      }
    }
    EXPECT_GT(raised, total * 95 / 100) << "family " << f;
  }
}

TEST(FamilySiteTest, Deterministic) {
  for (int f = 1; f <= 3; ++f) {
    auto a = SiteSimulator::Create(FamilyConfig(f, 5));
    auto b = SiteSimulator::Create(FamilyConfig(f, 5));
    ASSERT_TRUE(a.ok() && b.ok());
    const DayFlight x = *a->Day(1), y = *b->Day(1), z = *a->Day(1);
    EXPECT_TRUE(x.dem.at("max") == y.dem.at("max"));
    EXPECT_TRUE(x.dem.at("min") == z.dem.at("min"));
    EXPECT_TRUE(x.truth.labels == y.truth.labels);
    ASSERT_EQ(x.truth.objects.size(), y.truth.objects.size());
    for (std::size_t i = 0; i < x.truth.objects.size(); ++i) {
      EXPECT_EQ(x.truth.objects[i].id, y.truth.objects[i].id);
      EXPECT_EQ(x.truth.objects[i].pose, y.truth.objects[i].pose);
    }
    DayFlight reused;
    ASSERT_TRUE(a->DayInto(0, &reused).ok());
    ASSERT_TRUE(a->DayInto(1, &reused).ok());
    EXPECT_TRUE(reused.dem.at("max") == x.dem.at("max"));
    EXPECT_TRUE(reused.truth.ground == x.truth.ground);
  }
}

TEST(FamilySiteTest, StaticObjectsPersistAndTrucksMove) {
  for (int f = 1; f <= 3; ++f) {
    // Days 1 -> 2 (the material yard moves after day 0 on a 3-day site).
    std::map<std::int64_t, const TruthObject*> day0;
    for (const TruthObject& o : FamilyDay(f, 1).truth.objects) day0[o.id] = &o;
    std::map<ObjectClass, std::pair<int, int>> kept;  // class -> (kept, total on day 0)
    for (const auto& [id, o] : day0) ++kept[o->object_class].second;
    for (const TruthObject& o : FamilyDay(f, 2).truth.objects) {
      auto it = day0.find(o.id);
      if (it == day0.end()) continue;
      ++kept[o.object_class].first;
      EXPECT_EQ(it->second->kind, o.kind);
      EXPECT_EQ(it->second->pose, o.pose);
      EXPECT_NEAR(it->second->box.center.x, o.box.center.x, 1e-9);
    }
    const auto frac = [&](ObjectClass c) {
      return kept[c].second ? static_cast<double>(kept[c].first) / kept[c].second : 0.0;
    };
    EXPECT_GT(frac(ObjectClass::kConstructionMaterial), 0.5) << f;
    EXPECT_LT(frac(ObjectClass::kDumpTruck), 0.5) << f;
  }
}

TEST(FamilySiteTest, FamiliesDrawDifferentKinds) {
  std::map<int, std::set<std::string>> kinds;
  for (int f = 1; f <= 3; ++f)
    for (const TruthObject& o : FamilyDay(f, 0).truth.objects)
      if (FindKind(o.kind) != nullptr && o.object_class != ObjectClass::kNoise)
        kinds[f].insert(o.kind);
  for (int a = 1; a <= 3; ++a) {
    EXPECT_GT(kinds[a].size(), 12u);
    for (int b = a + 1; b <= 3; ++b) {
      std::vector<std::string> both;
      std::set_intersection(kinds[a].begin(), kinds[a].end(), kinds[b].begin(), kinds[b].end(),
                            std::back_inserter(both));
      EXPECT_LT(both.size() * 10, std::min(kinds[a].size(), kinds[b].size()) * 6)
          << a << " vs " << b;
    }
  }
}

TEST(FamilySiteTest, CountsScaleWithTheSite) {
  // Four blocks: about four times the objects of one, a few machines per backhoe area.
  for (int f = 1; f <= 3; ++f) {
    SimConfig c = FamilyConfig(f, 2);
    c.width_m = 400.0, c.height_m = 300.0, c.num_days = 1;
    auto sim = SiteSimulator::Create(c);
    ASSERT_TRUE(sim.ok());
    const DayFlight day = *sim->Day(0);
    std::map<ObjectClass, int> n;
    for (const TruthObject& o : day.truth.objects) ++n[o.object_class];
    EXPECT_LE(n[ObjectClass::kBackhoe], 4 * 14) << f;
    EXPECT_GE(n[ObjectClass::kBackhoe], 4) << f;
    EXPECT_GE(n[ObjectClass::kSediment], 4) << f;
    EXPECT_LE(static_cast<int>(day.truth.objects.size()), 4 * 450) << f;
  }
}

TEST(FamilySiteTest, SomeObjectsOutsideTheirAreasAndExcavatorsAtPits) {
  int outside = 0, rim = 0;
  for (int f = 1; f <= 3; ++f) {
    for (int d = 0; d < 3; ++d) {
      for (const TruthObject& o : FamilyDay(f, d).truth.objects) {
        outside += o.in_usual_area ? 0 : 1;
        rim += o.pose.find("reach_down") != std::string::npos ? 1 : 0;
      }
    }
  }
  EXPECT_GT(outside, 10);
  EXPECT_GT(rim, 0);
}

}  // namespace
}  // namespace digmap::sim

namespace digmap::sim {
namespace {

TEST(SensorFamilySiteTest, LineScanDaysAreDeterministicAndSeeTheirObjects) {
  for (int f = 1; f <= 3; ++f) {
    SimConfig c = SimConfig::Tiny();
    c.width_m = 100.0, c.height_m = 80.0;
    c.object_family = f;
    c.sensor_family = f;
    c.seed = 11;
    auto sim = SiteSimulator::Create(c);
    ASSERT_TRUE(sim.ok()) << sim.status();
    const DayFlight a = *sim->Day(1), b = *sim->Day(1);
    ASSERT_EQ(a.dem.LayerNames(), b.dem.LayerNames());
    for (const std::string& name : a.dem.LayerNames())
      EXPECT_TRUE(a.dem.at(name) == b.dem.at(name));
    EXPECT_TRUE(a.truth.labels == b.truth.labels);
    EXPECT_TRUE(a.truth.cells_are_true_surface);
    const Layer& top = a.dem.Has("max") ? a.dem.at("max") : a.dem.at("elevation");
    std::int64_t raised = 0, seen = 0, artefacts = 0;
    for (const TruthObject& o : a.truth.objects) {
      if (o.kind == "multipath" || o.kind == "flying_point") {
        ++artefacts;
        ASSERT_EQ(o.cells.size(), 1u);
        EXPECT_GT(top.at(o.cells[0]) - a.truth.ground.at(o.cells[0]), 0.5f);
        continue;
      }
      for (const CellIndex& cell : o.cells) {
        const float v = top.at(cell);
        if (std::isnan(v)) continue;
        ++seen;
        raised += v - a.truth.ground.at(cell) > 0.3f ? 1 : 0;
      }
    }
    EXPECT_GT(seen, 1000);
    EXPECT_GT(raised, seen * 85 / 100) << "family " << f;
    (void)artefacts;
  }
}

TEST(SensorFamilySiteTest, OverridesReachTheProduct) {
  SimConfig c = SimConfig::Tiny();
  c.object_family = 1;
  c.sensor_family = 2;
  c.one_band = false;
  c.odd_rows = SimConfig::OddRows::kNearest;
  auto sim = SiteSimulator::Create(c);
  ASSERT_TRUE(sim.ok());
  const DayFlight f = *sim->Day(0);
  ASSERT_TRUE(f.dem.Has("max"));
  const Layer& mx = f.dem.at("max");
  const Layer& mn = f.dem.at("min");
  for (int r = 1; r < mx.rows(); r += 2)
    for (int col = 0; col < mx.cols(); ++col)
      if (!std::isnan(mx.at(r, col))) {
        ASSERT_EQ(mx.at(r, col), mn.at(r, col));
      }
  c.one_band = true;
  c.gap_fill = true;
  auto one = SiteSimulator::Create(c);
  const DayFlight g = *one->Day(0);
  EXPECT_EQ(g.dem.LayerNames(), std::vector<std::string>{"elevation"});
  const Layer& e = g.dem.at("elevation");
  EXPECT_GT(e.CountValid(), e.size() * 99 / 100);
  // Sensor overrides need a sensor family.
  SimConfig bad = SimConfig::Tiny();
  bad.density_pts_m2 = 50.0;
  EXPECT_EQ(SiteSimulator::Create(bad).status().code(), absl::StatusCode::kInvalidArgument);
  bad.sensor_family = 1;
  bad.density_pts_m2 = 5000.0;
  EXPECT_EQ(SiteSimulator::Create(bad).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace digmap::sim
