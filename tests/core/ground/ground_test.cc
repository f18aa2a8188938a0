// Known-answer tests of the ground chain: region growing, piles read as ground, the ground
// history of earlier flights, holes, HAG.
#include "core/ground/ground.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/ground/dem_layers.h"
#include "gtest/gtest.h"

namespace digmap::ground {
namespace {

constexpr double kCell = 0.25;

// z = ax * x + ay * y with x east, y north in metres from the lower-left corner.
float Plane(int rows, int r, int c, double ax, double ay) {
  const double x = (c + 0.5) * kCell, y = (rows - r - 0.5) * kCell;
  return static_cast<float>(ax * x + ay * y);
}

Layer TiltedPlane(int rows, int cols, double ax, double ay) {
  Layer l(rows, cols);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) l.at(r, c) = Plane(rows, r, c, ax, ay);
  return l;
}

TEST(GroundTest, ParamsValidate) {
  EXPECT_TRUE(GroundParams().Validate().ok());
  GroundParams p;
  p.max_inclination_deg = 95;
  EXPECT_EQ(p.Validate().code(), absl::StatusCode::kInvalidArgument);
  p = GroundParams();
  p.ring_width = 0;
  EXPECT_FALSE(p.Validate().ok());
  p = GroundParams();
  p.min_fit_cells = 2;
  EXPECT_FALSE(p.Validate().ok());
}

TEST(GroundTest, InclinationOfKnownPlane) {
  const double slope = std::tan(20.0 * 3.14159265358979 / 180.0);
  const Layer s = TiltedPlane(12, 12, slope * 0.6, slope * 0.8);
  auto incl = ComputeInclination(s, kCell, GroundParams());
  ASSERT_TRUE(incl.ok());
  for (int r = 0; r < 12; ++r)
    for (int c = 0; c < 12; ++c) EXPECT_NEAR(incl->at(r, c), 20.0, 1e-3);
}

TEST(GroundTest, SteepPlaneIsNotGround) {
  const double slope = std::tan(35.0 * 3.14159265358979 / 180.0);
  const Layer s = TiltedPlane(20, 20, slope, 0.0);
  GroundWorkspace ws;
  Layer g;
  auto n = ExtractDayGround(s, kCell, GroundParams(), ws, g);
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(*n, 0);
  EXPECT_EQ(g.CountValid(), 0);
}

TEST(GroundTest, TiltedPlaneWithBoxGivesExactGround) {
  const int rows = 80, cols = 100;
  const double ax = 0.25, ay = -0.15;  // ~16 deg
  Layer s = TiltedPlane(rows, cols, ax, ay);
  const int br0 = 30, br1 = 42, bc0 = 40, bc1 = 48;  // 12 x 8 cells box, 1.5 m high
  for (int r = br0; r < br1; ++r)
    for (int c = bc0; c < bc1; ++c) s.at(r, c) += 1.5f;
  GroundParams params;
  GroundWorkspace ws;
  Layer day;
  auto n = ExtractDayGround(s, kCell, params, ws, day);
  ASSERT_TRUE(n.ok()) << n.status();
  // Ground = everything but the box and the one-cell band whose window touches it.
  EXPECT_EQ(*n, rows * cols - (br1 - br0 + 2) * (bc1 - bc0 + 2));
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const bool near_box = r >= br0 - 1 && r <= br1 && c >= bc0 - 1 && c <= bc1;
      EXPECT_EQ(std::isnan(day.at(r, c)), near_box) << r << "," << c;
    }
  }
  Layer fused = day;
  auto holes = FillGroundHoles(fused, kCell, params, ws);
  ASSERT_TRUE(holes.ok()) << holes.status();
  EXPECT_EQ(holes->holes, 1);
  EXPECT_EQ(holes->unfilled_cells, 0);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) ASSERT_NEAR(fused.at(r, c), Plane(rows, r, c, ax, ay), 1e-3);
  Layer hag;
  ASSERT_TRUE(ComputeHeightAboveGround(s, day, fused, hag).ok());
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const bool in_box = r >= br0 && r < br1 && c >= bc0 && c < bc1;
      ASSERT_NEAR(hag.at(r, c), in_box ? 1.5f : 0.0f, 1e-3) << r << "," << c;
    }
  }
}

TEST(GroundTest, FillsEnclosedHoleWithPlane) {
  const int rows = 60, cols = 60;
  const double ax = 0.1, ay = 0.3;
  const Layer truth = TiltedPlane(rows, cols, ax, ay);
  Layer g = truth;
  int hole_cells = 0;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      if ((r - 30) * (r - 30) + (c - 25) * (c - 25) <= 64) {
        g.at(r, c) = kMissing;
        ++hole_cells;
      }
    }
  }
  // An open gap on the west border too.
  for (int r = 5; r < 10; ++r)
    for (int c = 0; c < 3; ++c) g.at(r, c) = kMissing;
  GroundWorkspace ws;
  auto st = FillGroundHoles(g, kCell, GroundParams(), ws);
  ASSERT_TRUE(st.ok()) << st.status();
  EXPECT_EQ(st->holes, 1);
  EXPECT_EQ(st->hole_cells, hole_cells);
  EXPECT_EQ(st->open_gap_cells, 15);
  EXPECT_EQ(st->unfilled_cells, 0);
  for (int r = 20; r <= 40; ++r)
    for (int c = 15; c <= 35; ++c) ASSERT_NEAR(g.at(r, c), truth.at(r, c), 1e-4);
  // The nearest fill of the open gap stays near the plane (0.3 m/m slope, <= 3 cells deep).
  for (int r = 5; r < 10; ++r)
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(g.at(r, c), truth.at(r, c), 0.25);
}

TEST(GroundTest, OpenGapFillNoneLeavesGap) {
  Layer g(10, 10, 1.0f);
  g.at(0, 0) = kMissing;
  GroundParams p;
  p.open_gap_fill = OpenGapFill::kNone;
  GroundWorkspace ws;
  auto st = FillGroundHoles(g, kCell, p, ws);
  ASSERT_TRUE(st.ok());
  EXPECT_EQ(st->unfilled_cells, 1);
  Layer empty(4, 4);
  EXPECT_EQ(FillGroundHoles(empty, kCell, p, ws).status().code(),
            absl::StatusCode::kFailedPrecondition);
}

// A cone pile of `height` at (r0, c0) with `radius` cells, added to a flat surface.
void AddPile(Layer& s, int r0, int c0, double radius, double height) {
  for (int r = 0; r < s.rows(); ++r) {
    for (int c = 0; c < s.cols(); ++c) {
      const double d = std::hypot(r - r0, c - c0);
      if (d < radius) s.at(r, c) += static_cast<float>(height * (1.0 - d / radius));
    }
  }
}

// Deterministic centimetre noise (so medians and planes are not degenerate).
float Noise(int r, int c, int d) {
  return 0.01f * static_cast<float>(((r * 7 + c * 13 + d * 5) % 5) - 2);
}

// The surface of one day: a flat site with noise; `edit` adds what stands on it.
template <typename Edit>
Layer Day(int rows, int cols, int d, Edit&& edit) {
  Layer s(rows, cols);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) s.at(r, c) = Noise(r, c, d);
  edit(s);
  return s;
}

// Runs EstimateFlightGround over the days in order, each seeing the earlier accepted grounds.
std::vector<FlightGround> RunDays(const std::vector<Layer>& surfaces,
                                  const GroundParams& params = GroundParams()) {
  std::vector<FlightGround> out(surfaces.size());
  GroundWorkspace ws;
  std::vector<const Layer*> earlier;
  for (std::size_t d = 0; d < surfaces.size(); ++d) {
    const absl::Status st =
        EstimateFlightGround(surfaces[d], surfaces[d], earlier, kCell, params, ws, out[d]);
    EXPECT_TRUE(st.ok()) << st;
    earlier.push_back(&out[d].day_ground);
  }
  return out;
}

TEST(GroundTest, PersistentPileReadAsGroundIsRemovedByItsShape) {
  // A 25-degree cone (1.5 m high, radius 3.2 m) stands on every day, from the first flight:
  // region growing takes its flanks for ground and no day differs, but its shape (a slope
  // region rising above the flat ring around it, with no flat top) marks it as a pile.
  const int rows = 80, cols = 80;
  const double radius = 3.2 / kCell, height = 1.5;
  std::vector<Layer> days;
  for (int d = 0; d < 2; ++d) {
    days.push_back(Day(rows, cols, d, [&](Layer& s) { AddPile(s, 40, 40, radius, height); }));
  }
  GroundWorkspace ws;
  Layer region;
  ASSERT_TRUE(ExtractDayGround(days[0], kCell, GroundParams(), ws, region).ok());
  EXPECT_FALSE(std::isnan(region.at(40, 46)));  // a flank cell is flat enough
  const auto out = RunDays(days);
  for (const FlightGround& g : out) {
    EXPECT_GT(g.bump_cells, 300);
    EXPECT_TRUE(std::isnan(g.day_ground.at(40, 46)));
    EXPECT_EQ(g.source[40 * cols + 40], static_cast<std::uint8_t>(GroundSource::kPlane));
    EXPECT_NEAR(g.ground.at(40, 40), 0.0, 0.03);
    EXPECT_NEAR(g.height_above_ground.at(40, 40), height, 0.05);
  }
}

TEST(GroundTest, LargeTruncatedStockpileIsAPileAndABermIsNot) {
  // A stockpile 22 m across, 4.4 m high, 31-degree flanks and a 6 m flat top, present from
  // the first flight, against a 60 m long, 2 m high berm with 20-degree sides.
  const int rows = 240, cols = 400;
  const double t31 = std::tan(31.0 * 3.14159265358979 / 180.0);
  const double t20 = std::tan(20.0 * 3.14159265358979 / 180.0);
  const Layer s = Day(rows, cols, 0, [&](Layer& l) {
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) {
        const double d = std::hypot(r - 70.0, c - 70.0) * kCell;  // [m] from the pile's axis
        const double pile = std::clamp((11.0 - d) * t31, 0.0, 4.4);
        const double across = std::abs(r - 180.0) * kCell;
        const double along = std::max(0.0, std::abs(c - 240.0) * kCell - 30.0);
        const double berm = std::clamp(2.0 - std::hypot(across, along) * t20, 0.0, 2.0);
        l.at(r, c) += static_cast<float>(pile + berm);
      }
    }
  });
  const auto out = RunDays({s});
  EXPECT_TRUE(std::isnan(out[0].day_ground.at(70, 70)));
  EXPECT_NEAR(out[0].height_above_ground.at(70, 70), 4.4, 0.1);
  EXPECT_NEAR(out[0].day_ground.at(180, 240), 2.0, 0.03);
  EXPECT_NEAR(out[0].height_above_ground.at(180, 240), 0.0, 0.03);
}

TEST(GroundTest, FillEmbankmentWithAFlatTopStaysGround) {
  // A 1.2 m fill pad with 22-degree sides and a 10 x 10 m top is terrain, not a pile.
  const int rows = 120, cols = 120;
  const double run = 1.2 / std::tan(22.0 * 3.14159265358979 / 180.0) / kCell;  // cells
  const Layer s = Day(rows, cols, 0, [&](Layer& l) {
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) {
        const double inside = 20.0 + run - std::max(std::abs(r - 60.0), std::abs(c - 60.0));
        l.at(r, c) += static_cast<float>(1.2 * std::clamp(inside / run, 0.0, 1.0));
      }
    }
  });
  const auto out = RunDays({s});
  EXPECT_EQ(out[0].bump_cells, 0);
  EXPECT_NEAR(out[0].day_ground.at(60, 60), 1.2, 0.03);
  EXPECT_EQ(out[0].source[60 * cols + 60], static_cast<std::uint8_t>(GroundSource::kObserved));
}

TEST(GroundTest, PileDumpedOnALaterDayIsRefusedByTheHistory) {
  // A pile (1.5 m, 26-degree flanks, below the 30-degree region-growing limit) dumped on day
  // 2 against the site's edge: its shape region touches the border, so only its rise above
  // the earlier flights' ground, sloping like a pile's flanks, marks it as placed.
  const int rows = 60, cols = 60;
  const double radius = 1.5 / std::tan(26.0 * 3.14159265358979 / 180.0) / kCell;  // cells
  std::vector<Layer> days;
  for (int d = 0; d < 3; ++d) {
    days.push_back(Day(rows, cols, d, [&](Layer& s) {
      if (d == 2) AddPile(s, 0, 30, radius, 1.5);
    }));
  }
  const auto out = RunDays(days);
  EXPECT_EQ(out[2].bump_cells, 0);
  EXPECT_GT(out[2].history.refused_cells, 0);
  // A flank cell rose > 0.5 m: not ground today, the history's ground stands in.
  const int r = static_cast<int>(0.4 * radius);
  EXPECT_TRUE(std::isnan(out[2].day_ground.at(r, 30)));
  EXPECT_EQ(out[2].source[r * cols + 30], static_cast<std::uint8_t>(GroundSource::kEarlierFlight));
  EXPECT_NEAR(out[2].ground.at(r, 30), 0.0, 0.03);
  EXPECT_NEAR(out[2].height_above_ground.at(r, 30), 1.5 * (1.0 - r / radius), 0.03);
}

// Two flights of a flat site; on the second, a square of half-side `half` cells around the
// centre is raised by `height` m, with ramps `run` cells wide around it.
std::vector<Layer> RaisedSquareOnDay1(int rows, int cols, double half, double run,
                                      double height) {
  std::vector<Layer> days;
  for (int d = 0; d < 2; ++d) {
    days.push_back(Day(rows, cols, d, [&](Layer& s) {
      if (d == 0) return;
      for (int r = 0; r < rows; ++r) {
        for (int c = 0; c < cols; ++c) {
          const double inside =
              half + run - std::max(std::abs(r - rows / 2.0), std::abs(c - cols / 2.0));
          s.at(r, c) += static_cast<float>(height * std::clamp(inside / run, 0.0, 1.0));
        }
      }
    }));
  }
  return days;
}

TEST(GroundTest, GentleFlatToppedPileIsRefusedByTheHistory) {
  // A truncated pile dumped on day 1: 2 m high, a 12 x 12 m flat top and 20-degree flanks.
  // Its flat top is too large a share for the shape test and its median slope is below the
  // angle of repose, but it stands well above the unchanged ground around it: placed.
  const int rows = 140, cols = 140;
  const double run = 2.0 / std::tan(20.0 * 3.14159265358979 / 180.0) / kCell;
  const auto out = RunDays(RaisedSquareOnDay1(rows, cols, 24.0, run, 2.0));
  EXPECT_GT(out[1].history.refused_cells, 2304);
  EXPECT_EQ(out[1].history.accepted_rise_cells, 0);
  EXPECT_NEAR(out[1].ground.at(70, 70), 0.0, 0.03);
  EXPECT_NEAR(out[1].height_above_ground.at(70, 70), 2.0, 0.03);
}

TEST(GroundTest, SmoothRiseIsTerrainWhateverItsSize) {
  // A 12 x 12 m area regraded 0.8 m up to a plane in one day, with gentle 10-degree edges:
  // smaller than rise_accept_m2 but smooth, so terrain.
  const int rows = 120, cols = 120;
  const double run = 0.8 / std::tan(10.0 * 3.14159265358979 / 180.0) / kCell;
  const auto out = RunDays(RaisedSquareOnDay1(rows, cols, 24.0, run, 0.8));
  EXPECT_EQ(out[1].history.refused_cells, 0);
  EXPECT_GT(out[1].history.accepted_rise_cells, 1000);
  EXPECT_NEAR(out[1].height_above_ground.at(60, 60), 0.0, 0.03);
}

TEST(GroundTest, HiddenGroundFollowsADeepeningPit) {
  // A 20 x 20 m pit floor deepens 0.25 m a day (banks 20 degrees); on day 3 a 4 x 3 m
  // machine stands on the floor. Its cells take day 2's floor moved by the change measured
  // around it (-0.25 m), not an old level.
  const int rows = 160, cols = 160;
  const double rate = 0.25;
  auto pit = [&](Layer& s, int d) {
    const double depth = 1.0 + rate * d;
    const double run = depth / std::tan(20.0 * 3.14159265358979 / 180.0) / kCell;
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) {
        const double inside = 40.0 + run - std::max(std::abs(r - 80.0), std::abs(c - 80.0));
        s.at(r, c) -= static_cast<float>(depth * std::clamp(inside / run, 0.0, 1.0));
      }
    }
  };
  std::vector<Layer> days;
  for (int d = 0; d < 4; ++d) {
    days.push_back(Day(rows, cols, d, [&](Layer& s) {
      pit(s, d);
      if (d == 3) {
        for (int r = 74; r < 86; ++r)
          for (int c = 72; c < 88; ++c) s.at(r, c) += 2.5f;
      }
    }));
  }
  const auto out = RunDays(days);
  const float floor3 = static_cast<float>(-(1.0 + 3 * rate));
  EXPECT_EQ(out[3].source[80 * cols + 80], static_cast<std::uint8_t>(GroundSource::kEarlierFlight));
  EXPECT_NEAR(out[3].ground.at(80, 80), floor3, 0.03);
  EXPECT_NEAR(out[3].height_above_ground.at(80, 80), 2.5, 0.03);
  // The observed floor is today's, and nothing was refused: the ground went down.
  EXPECT_NEAR(out[3].ground.at(60, 60), floor3, 0.03);
  EXPECT_EQ(out[3].history.refused_cells, 0);
}

// Bit-for-bit equality of two histories (NaN equals NaN).
void ExpectSameHistory(const GroundHistory& a, const GroundHistory& b) {
  ASSERT_EQ(a.flights, b.flights);
  ASSERT_EQ(a.age, b.age);
  ASSERT_EQ(a.estimate.size(), b.estimate.size());
  std::int64_t differ = 0;
  for (std::int64_t i = 0; i < a.estimate.size(); ++i) {
    const float x = a.estimate.data()[i], y = b.estimate.data()[i];
    differ += !(x == y || (std::isnan(x) && std::isnan(y)));
  }
  EXPECT_EQ(differ, 0);
}

TEST(GroundTest, AFoldedHistoryLimitedToTheWindowIsTheRebuiltOne) {
  // 14 flights of a site deepening by a different amount in every 8 m block, with machines
  // hiding cells for 1 to 12 flights at a time: the server folds each flight once
  // (FoldGroundHistory) and limits the fold to the newest `window` flights instead of
  // rebuilding the window's history on every upload.
  const int rows = 96, cols = 128, flights = 14;
  std::vector<Layer> grounds;
  for (int d = 0; d < flights; ++d) {
    Layer g(rows, cols);
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) {
        const int block = (r / 32) * 4 + c / 32;
        g.at(r, c) = Noise(r, c, d) - 0.02f * static_cast<float>(d * (block % 5));
        // A machine parked for (k % 12) + 1 flights, moving between blocks.
        const int k = (r / 16) * 8 + c / 16;
        const int stay = k % 12 + 1;
        if ((d + k) % (stay + 3) < stay && (r % 16) > 3 && (c % 16) > 5) g.at(r, c) = kMissing;
      }
    }
    grounds.push_back(std::move(g));
  }
  GroundParams params;
  GroundWorkspace ws;
  GroundHistory folded;
  for (int d = 0; d < flights; ++d) {
    ASSERT_TRUE(FoldGroundHistory(grounds[d], kCell, params, ws, folded).ok());
    for (int window : {1, 3, 10}) {
      std::vector<const Layer*> last;
      for (int k = std::max(0, d + 1 - window); k <= d; ++k) last.push_back(&grounds[k]);
      GroundHistory rebuilt, limited;
      ASSERT_TRUE(BuildGroundHistory(last, kCell, params, ws, rebuilt).ok());
      LimitGroundHistory(folded, window, limited);
      SCOPED_TRACE(testing::Message() << "flight " << d << ", window " << window);
      ExpectSameHistory(limited, rebuilt);
    }
  }
  // Hidden cells kept their last observation, moved: the history holds cells that the
  // newest flight does not see.
  EXPECT_GT(std::count_if(folded.age.begin(), folded.age.end(),
                          [](std::uint8_t a) { return a > 0 && a < 255; }),
            100);

  // EstimateFlightGround from the folded history equals the one from the grounds.
  const Layer today = Day(rows, cols, flights, [](Layer&) {});
  std::vector<const Layer*> last10;
  for (int k = flights - 10; k < flights; ++k) last10.push_back(&grounds[k]);
  FlightGround from_days, from_history;
  ASSERT_TRUE(EstimateFlightGround(today, today, last10, kCell, params, ws, from_days).ok());
  ASSERT_TRUE(EstimateFlightGround(today, today, EarlierGrounds(folded, 10), kCell, params, ws,
                                   from_history)
                  .ok());
  EXPECT_EQ(from_days.source, from_history.source);
  EXPECT_EQ(from_days.ground.values(), from_history.ground.values());
  EXPECT_EQ(from_days.history.moved_cells, from_history.history.moved_cells);
  // The history itself is not changed by being used.
  GroundHistory again;
  LimitGroundHistory(folded, 0, again);
  ExpectSameHistory(again, folded);

  Layer small(4, 4);
  EXPECT_EQ(FoldGroundHistory(small, kCell, params, ws, folded).code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(EstimateFlightGround(small, small, EarlierGrounds(folded, 10), kCell, params, ws,
                                 from_history)
                .code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(GroundTest, ASmallHoleInTodaysGroundTakesTodaysPlaneNotAnOlderFlight) {
  // A tilted plane; an earlier flight read one cell 0.9 m low (a return below the ground)
  // and a 6 x 6 block 0.2 m low. Today a one-cell post (1.5 m) stands on the first and a
  // 6 x 6 machine (2 m) on the second. The small hole takes today's plane through the
  // ground around it (height 1.5 m, not 2.4 m); the machine's cells keep the earlier flight's
  // ground (the history is what stands in under large objects).
  const int rows = 80, cols = 80;
  const Layer plane = TiltedPlane(rows, cols, 0.1, 0.05);
  Layer earlier = plane;
  earlier.at(30, 31) -= 0.9f;
  for (int r = 50; r < 56; ++r)
    for (int c = 50; c < 56; ++c) earlier.at(r, c) -= 0.2f;
  Layer today = plane;
  today.at(30, 31) += 1.5f;
  for (int r = 50; r < 56; ++r)
    for (int c = 50; c < 56; ++c) today.at(r, c) += 2.0f;
  GroundWorkspace ws;
  FlightGround out;
  const Layer* history[] = {&earlier};
  ASSERT_TRUE(EstimateFlightGround(today, today, history, kCell, GroundParams(), ws, out).ok());
  EXPECT_EQ(out.source[30 * cols + 31], static_cast<std::uint8_t>(GroundSource::kPlane));
  EXPECT_NEAR(out.ground.at(30, 31), plane.at(30, 31), 1e-3);
  EXPECT_NEAR(out.height_above_ground.at(30, 31), 1.5, 1e-3);
  EXPECT_EQ(out.source[52 * cols + 52], static_cast<std::uint8_t>(GroundSource::kEarlierFlight));
  EXPECT_NEAR(out.ground.at(52, 52), plane.at(52, 52) - 0.2f, 1e-3);
}

TEST(GroundTest, LargeFillLiftIsAcceptedAsTerrain) {
  // A 40 x 40 m area rises 0.6 m in one day (a fill lift with gentle edges): larger than
  // rise_accept_m2, so it is terrain, not an object.
  const int rows = 240, cols = 240;
  std::vector<Layer> days;
  for (int d = 0; d < 2; ++d) {
    days.push_back(Day(rows, cols, d, [&](Layer& s) {
      if (d == 0) return;
      for (int r = 0; r < rows; ++r) {
        for (int c = 0; c < cols; ++c) {
          const double inside = 80.0 + 8.0 - std::max(std::abs(r - 120.0), std::abs(c - 120.0));
          s.at(r, c) += static_cast<float>(0.6 * std::clamp(inside / 8.0, 0.0, 1.0));
        }
      }
    }));
  }
  const auto out = RunDays(days);
  EXPECT_GT(out[1].history.accepted_rise_cells, 20000);
  EXPECT_EQ(out[1].history.refused_cells, 0);
  EXPECT_NEAR(out[1].ground.at(120, 120), 0.6, 0.03);
  EXPECT_NEAR(out[1].height_above_ground.at(120, 120), 0.0, 0.03);
}

TEST(GroundTest, PitFloorBehindSteepBanksIsGround) {
  // 35-degree banks all round cut a round pit floor (6 m radius) 2 m down off the main
  // region; it is lower than the ground around it, so it is ground too (an object on it is
  // measured from it, not from the rim). (Round: a square pit's corner lines are flatter.)
  const int rows = 120, cols = 120;
  const double run = 2.0 / std::tan(35.0 * 3.14159265358979 / 180.0) / kCell;
  const Layer s = Day(rows, cols, 0, [&](Layer& l) {
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) {
        const double inside = 24.0 + run - std::hypot(r - 60.0, c - 60.0);
        l.at(r, c) -= static_cast<float>(2.0 * std::clamp(inside / run, 0.0, 1.0));
      }
    }
  });
  GroundParams paper_only;
  paper_only.extra_region_min_m2 = 1e9;  // the largest region only (paper)
  paper_only.plateau_min_m2 = 1e9;
  const auto paper = RunDays({s}, paper_only);
  EXPECT_TRUE(std::isnan(paper[0].day_ground.at(60, 60)));
  const auto out = RunDays({s});
  EXPECT_NEAR(out[0].day_ground.at(60, 60), -2.0, 0.03);
  EXPECT_NEAR(out[0].height_above_ground.at(60, 60), 0.0, 0.03);
}

TEST(GroundTest, NoGroundIsInventedForIsolatedCells) {
  // A patch of valid cells deep inside no-data (e.g. a roof seen through a gap) has no ground
  // within reach: its ground is NaN (source none), never 0.
  const int rows = 100, cols = 100;
  Layer s(rows, cols, 47.0f);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) s.at(r, c) += Noise(r, c, 0);
  for (int r = 30; r < 70; ++r)
    for (int c = 30; c < 70; ++c) s.at(r, c) = kMissing;
  for (int r = 48; r < 52; ++r)
    for (int c = 48; c < 52; ++c) s.at(r, c) = 52.0f;
  const auto out = RunDays({s});
  EXPECT_TRUE(std::isnan(out[0].ground.at(50, 50)));
  EXPECT_TRUE(std::isnan(out[0].height_above_ground.at(50, 50)));
  EXPECT_EQ(out[0].source[50 * cols + 50], static_cast<std::uint8_t>(GroundSource::kNone));
  // Cells just inside the no-data edge are within max_gap_fill_m of ground: filled.
  EXPECT_EQ(out[0].source[31 * cols + 50], static_cast<std::uint8_t>(GroundSource::kNearest));
  EXPECT_NEAR(out[0].ground.at(31, 50), 47.0, 0.05);
  EXPECT_EQ(out[0].source[10 * cols + 10], static_cast<std::uint8_t>(GroundSource::kObserved));
}

TEST(GroundTest, UnmeasuredCellsDoNotOpenAHole) {
  // A hole next to a no-return band (a LiDAR shadow) that runs to the grid border: with the
  // measured surfaces given, the hole is still enclosed and plane-filled.
  const int rows = 40, cols = 40;
  const double ax = 0.2, ay = 0.1;
  const Layer truth = TiltedPlane(rows, cols, ax, ay);
  Layer surface = truth;
  Layer g = truth;
  for (int r = 15; r < 25; ++r)
    for (int c = 15; c < 25; ++c) g.at(r, c) = kMissing;  // object: measured, no ground
  for (int c = 25; c < cols; ++c) {
    for (int r = 18; r < 21; ++r) {
      surface.at(r, c) = kMissing;  // shadow to the east border: no return at all
      g.at(r, c) = kMissing;
    }
  }
  GroundWorkspace ws;
  Layer open = g;
  auto st_open = FillGroundHoles(open, kCell, GroundParams(), ws);
  ASSERT_TRUE(st_open.ok());
  EXPECT_EQ(st_open->holes, 0);  // without the measured layer it all touches the border
  const Layer* measured[] = {&surface};
  auto st = FillGroundHoles(g, kCell, GroundParams(), ws, measured);
  ASSERT_TRUE(st.ok()) << st.status();
  EXPECT_EQ(st->holes, 1);
  EXPECT_EQ(st->hole_cells, 100);
  EXPECT_EQ(st->unfilled_cells, 0);
  for (int r = 15; r < 25; ++r)
    for (int c = 15; c < 25; ++c) ASSERT_NEAR(g.at(r, c), truth.at(r, c), 1e-4);
}

TEST(GroundTest, WorkspaceReusesBuffers) {
  const Layer s = TiltedPlane(64, 64, 0.1, 0.1);
  GroundWorkspace ws;
  Layer g;
  ASSERT_TRUE(ExtractDayGround(s, kCell, GroundParams(), ws, g).ok());
  const auto* parent = ws.parent.data();
  const float* gd = g.data();
  const std::size_t held = ws.BytesHeld();
  ASSERT_TRUE(ExtractDayGround(s, kCell, GroundParams(), ws, g).ok());
  EXPECT_EQ(ws.parent.data(), parent);
  EXPECT_EQ(g.data(), gd);
  EXPECT_EQ(ws.BytesHeld(), held);
}

TEST(GroundTest, EstimateGroundOnRasters) {
  SiteGrid grid;
  grid.rows = 40;
  grid.cols = 50;
  LayeredRaster dem(grid);
  Layer& e = dem.Add(layers::kElevation, 2.0f);
  for (int r = 10; r < 20; ++r)
    for (int c = 10; c < 20; ++c) e.at(r, c) = 3.0f;
  const LayeredRaster* days[] = {&dem, &dem};
  auto res = EstimateGround(days, GroundParams());
  ASSERT_TRUE(res.ok()) << res.status();
  ASSERT_EQ(res->size(), 2u);
  for (const FlightGround& g : *res) {
    EXPECT_NEAR(g.height_above_ground.at(15, 15), 1.0f, 1e-5);
    EXPECT_NEAR(g.height_above_ground.at(0, 0), 0.0f, 1e-5);
    EXPECT_EQ(g.ground.CountValid(), grid.num_cells());
  }
  LayeredRaster bad(grid);
  bad.Add("foo");
  const LayeredRaster* bad_days[] = {&bad};
  EXPECT_EQ(EstimateGround(bad_days, GroundParams()).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace digmap::ground
