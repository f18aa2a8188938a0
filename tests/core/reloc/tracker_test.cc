// Known-answer tests of the relocalization tracker: intersections, scoring, odometry.
#include "core/reloc/tracker.h"

#include <cmath>
#include <random>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace digmap::reloc {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::shared_ptr<const RelocMap> MakeMap(
    const std::vector<std::pair<std::string, WorldPoint>>& nodes) {
  NodeMap m;
  for (const auto& [c, p] : nodes) EXPECT_TRUE(m.AddNode(c, p).ok());
  auto r = RelocMap::Create(std::move(m));
  EXPECT_TRUE(r.ok());
  return *r;
}

Observation Obs(const std::string& lc, double ld, const std::string& rc, double rd) {
  return {SideObservation{lc, ld}, SideObservation{rc, rd}};
}

// The paper's candidate creation (one per intersection point, heading at the middle of its
// left/right arc), with the default filter update.
TrackerParams PaperCreation() {
  TrackerParams p;
  p.filter.max_heading_slice_rad = 0.0;
  p.filter.glancing_sin = 0.0;
  return p;
}

TEST(IntersectCirclesTest, ExactPointsAtWorldCoordinates) {
  const WorldPoint c1{381000.0, 3951000.0}, c2{381008.0, 3951000.0};
  const CircleIntersection ci = IntersectCircles(c1, 5.0, c2, 5.0);
  ASSERT_EQ(ci.count, 2);
  EXPECT_DOUBLE_EQ(ci.points[0].x, 381004.0);  // left of c1 -> c2 (east): north
  EXPECT_DOUBLE_EQ(ci.points[0].y, 3951003.0);
  EXPECT_DOUBLE_EQ(ci.points[1].x, 381004.0);
  EXPECT_DOUBLE_EQ(ci.points[1].y, 3950997.0);
}

TEST(IntersectCirclesTest, ThreeFourFiveTriangle) {
  // d = 10, r1 = 6, r2 = 8: a right angle at the intersections.
  const CircleIntersection ci = IntersectCircles({0, 0}, 6.0, {6, 8}, 8.0);
  ASSERT_EQ(ci.count, 2);
  EXPECT_NEAR(ci.points[0].x, -1.68, 1e-12);
  EXPECT_NEAR(ci.points[0].y, 5.76, 1e-12);
  EXPECT_NEAR(ci.points[1].x, 6.0, 1e-12);
  EXPECT_NEAR(ci.points[1].y, 0.0, 1e-12);
}

TEST(IntersectCirclesTest, TangentSlackAndMiss) {
  CircleIntersection ci = IntersectCircles({0, 0}, 4.0, {10, 0}, 6.0);
  ASSERT_EQ(ci.count, 1);
  EXPECT_NEAR(ci.points[0].x, 4.0, 1e-12);
  EXPECT_NEAR(ci.points[0].y, 0.0, 1e-12);
  // Outer miss of 0.5 m: kept with slack 0.6 (splitting the miss), dropped with 0.4.
  ci = IntersectCircles({0, 0}, 4.0, {10, 0}, 5.5, 0.6);
  ASSERT_EQ(ci.count, 1);
  EXPECT_NEAR(ci.points[0].x, 4.25, 1e-12);
  EXPECT_EQ(IntersectCircles({0, 0}, 4.0, {10, 0}, 5.5, 0.4).count, 0);
  EXPECT_EQ(IntersectCircles({0, 0}, 4.0, {10, 0}, 5.5).count, 0);
  // Inner miss of 0.5 m: circle 2 inside circle 1.
  ci = IntersectCircles({0, 0}, 10.0, {3, 0}, 6.5, 0.6);
  ASSERT_EQ(ci.count, 1);
  EXPECT_NEAR(ci.points[0].x, 9.75, 1e-12);
  EXPECT_EQ(IntersectCircles({0, 0}, 10.0, {3, 0}, 6.5).count, 0);
  EXPECT_EQ(IntersectCircles({1, 1}, 3.0, {1, 1}, 3.0).count, 0);  // concentric
}

TEST(HeadingArcTest, AbeamAndAheadNodes) {
  HeadingArc arc = LeftRightHeadingArc({0, 0}, {0, 10}, {0, -10});
  EXPECT_NEAR(arc.center, 0.0, 1e-12);
  EXPECT_NEAR(arc.half_width, kPi / 2, 1e-12);
  arc = LeftRightHeadingArc({0, 0}, {10, 10}, {10, -10});  // both 45 deg ahead
  EXPECT_NEAR(arc.center, 0.0, 1e-12);
  EXPECT_NEAR(arc.half_width, kPi / 4, 1e-12);
  arc = LeftRightHeadingArc({0, 0}, {0, -10}, {0, 10});  // swapped: heading west
  EXPECT_NEAR(std::abs(arc.center), kPi, 1e-12);
  arc = LeftRightHeadingArc({0, 0}, {10, 0}, {20, 0});  // same direction: impossible
  EXPECT_LE(arc.half_width, 1e-12);
}

TEST(RelocTrackerTest, DifferentCategoriesGiveTwoCandidatesWithTheirHeadings) {
  auto map = MakeMap({{"pole", {0, 0}}, {"toilet", {8, 0}}});
  auto t = RelocTracker::Create(map, PaperCreation());
  ASSERT_TRUE(t.ok());
  auto r = t->Step(std::nullopt, Obs("pole", 5.0, "toilet", 5.0));
  ASSERT_TRUE(r.ok());
  const auto c = t->candidates();
  ASSERT_EQ(c.size(), 2u);
  // (4, 3): the pole (west) on the left means heading north; the mirror (4, -3) too.
  EXPECT_NEAR(c[0].position.x, 4.0, 1e-12);
  EXPECT_NEAR(c[0].position.y, 3.0, 1e-12);
  EXPECT_NEAR(c[0].heading, kPi / 2, 1e-12);
  EXPECT_NEAR(c[1].position.y, -3.0, 1e-12);
  EXPECT_NEAR(c[1].heading, kPi / 2, 1e-12);
  EXPECT_EQ(c[0].score, 1);  // 4 - 3
  EXPECT_EQ(r->pairs_kept, 1);
}

TEST(RelocTrackerTest, EqualCategoriesGiveFourCandidates) {
  auto map = MakeMap({{"pole", {0, 0}}, {"pole", {8, 0}}});
  auto t = RelocTracker::Create(map, PaperCreation());
  ASSERT_TRUE(t.ok());
  auto r = t->Step(std::nullopt, Obs("pole", 5.0, "pole", 5.0));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->pairs_kept, 2);  // (a, b) and (b, a)
  const auto c = t->candidates();
  ASSERT_EQ(c.size(), 4u);
  // (a left, b right): heading north at (4, +-3); (b left, a right): heading south.
  const double expect[4][3] = {
      {4, 3, kPi / 2}, {4, -3, kPi / 2}, {4, -3, -kPi / 2}, {4, 3, -kPi / 2}};
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(c[k].position.x, expect[k][0], 1e-12) << k;
    EXPECT_NEAR(c[k].position.y, expect[k][1], 1e-12) << k;
    EXPECT_NEAR(c[k].heading, expect[k][2], 1e-12) << k;
  }
}

TEST(RelocTrackerTest, OdometryMovesCandidatesExactly) {
  auto map = MakeMap({{"pole", {100, 104}}, {"toilet", {100, 96}}});
  auto t = RelocTracker::Create(map, PaperCreation());
  ASSERT_TRUE(t.ok());
  ASSERT_TRUE(t->Step(std::nullopt, Obs("pole", 4.0, "toilet", 4.0)).ok());
  ASSERT_EQ(t->num_candidates(), 1);  // tangent: (100, 100), heading east
  ASSERT_TRUE(t->Move({3.0, 4.0, kPi / 2}).ok());
  auto c = t->candidates();
  EXPECT_NEAR(c[0].position.x, 103.0, 1e-12);
  EXPECT_NEAR(c[0].position.y, 104.0, 1e-12);
  EXPECT_NEAR(c[0].heading, kPi / 2, 1e-12);
  ASSERT_TRUE(t->Move({2.0, 1.0, -kPi / 4}).ok());  // now north: forward = +y, left = -x
  c = t->candidates();
  EXPECT_NEAR(c[0].position.x, 102.0, 1e-12);
  EXPECT_NEAR(c[0].position.y, 106.0, 1e-12);
  EXPECT_NEAR(c[0].heading, kPi / 4, 1e-12);
  EXPECT_FALSE(t->Move({std::nan(""), 0, 0}).ok());
}

// The scoring of section 4.2, step by step, with heading correction off (the paper's plain
// mean of the moved old position and the new one), the strict triangle relation and the
// paper's distance rule alone.
// Map: poles P1 (0, 4), P2 (100, 4); toilets T1 (0, -4), T2 (100, -4), T3 (6, -5).
// The vehicle drives east from (0, 0), 3 m per step.
//
// step 1 at (0, 0), pole 4 / toilet 4: (P1,T1) tangent -> A (0,0) new 4; (P2,T2) -> B
//   (100,0) new 4; (P1,T3) d = 10.82 > 8 pruned.           after -3:  A 1, B 1
// step 2 at (3, 0), pole 5 / toilet 5: (P1,T1) -> (3,0) repeats A (1+3), (-3,0) new C 4;
//   (P2,T2) -> (103,0) repeats B, (97,0) new D.             after -3:  A 1, B 1, C 1, D 1
// step 3 at (6, 0), pole sqrt(52) / toilet 5 (T3 is now the nearest toilet):
//   (P1,T1): a = 91/16, h = sqrt(52 - a^2) = 4.43309 -> (4.43309, -1.6875) is 2.30 m from
//     A (6,0): A = (5.21655, -0.84375), 4; (-4.43309, -1.6875) is 4.75 m from C: new E 4;
//   (P1,T3): (6, 0) is 1.15 m from A: A = (5.60827, -0.421875), 7; its mirror
//     (18/13, -40/13) is 3.38 m from C: new F 4;
//   (P2,T2): (104.43309, -1.6875) repeats B = (105.21655, -0.84375), 4; (95.56691, -1.6875)
//     new G 4.                                  after -3: A 4, B 1, C -2 and D -2 dropped,
//                                                          E 1, F 1, G 1; best A, margin 3.
TEST(RelocTrackerTest, ScoringMatchesHandComputedTable) {
  auto map = MakeMap({{"pole", {0, 4}},
                      {"toilet", {0, -4}},
                      {"pole", {100, 4}},
                      {"toilet", {100, -4}},
                      {"toilet", {6, -5}}});
  TrackerParams params;
  params.update = RepeatUpdate::kMeanMerge;
  params.mean_merge.candidates.range_slack_m = 0.0;
  params.mean_merge.max_match_distance_m = 0.0;
  params.mean_merge.repeat_band_m = 0.0;
  params.mean_merge.candidates.heading_gate_sigmas = 1e-12;
  params.mean_merge.heading_memory = 0.0;
  auto t = RelocTracker::Create(map, params);
  ASSERT_TRUE(t.ok());
  struct Row {
    double x, y;
    int score;
  };
  const double h = std::sqrt(52.0 - (91.0 / 16) * (91.0 / 16));
  const std::vector<std::vector<Row>> table = {
      {{0, 0, 1}, {100, 0, 1}},
      {{3, 0, 1}, {103, 0, 1}, {-3, 0, 1}, {97, 0, 1}},
      {{0.5 * (0.5 * (6 + h) + 6), -0.421875, 4},
       {0.5 * (106 + 100 + h), -0.84375, 1},
       {-h, -1.6875, 1},
       {18.0 / 13, -40.0 / 13, 1},
       {100 - h, -1.6875, 1}},
  };
  const std::vector<Observation> obs = {Obs("pole", 4, "toilet", 4), Obs("pole", 5, "toilet", 5),
                                        Obs("pole", std::sqrt(52.0), "toilet", 5)};
  for (int s = 0; s < 3; ++s) {
    std::optional<Odometry> odo;
    if (s > 0) odo = Odometry{3.0, 0.0, 0.0};
    auto r = t->Step(odo, obs[s]);
    ASSERT_TRUE(r.ok());
    const auto c = t->candidates();
    ASSERT_EQ(c.size(), table[s].size()) << "step " << s + 1;
    for (std::size_t k = 0; k < c.size(); ++k) {
      EXPECT_NEAR(c[k].position.x, table[s][k].x, 1e-6) << "step " << s + 1 << " #" << k;
      EXPECT_NEAR(c[k].position.y, table[s][k].y, 1e-6) << "step " << s + 1 << " #" << k;
      EXPECT_EQ(c[k].score, table[s][k].score) << "step " << s + 1 << " #" << k;
    }
    if (s == 2) {
      ASSERT_TRUE(r->best.has_value());
      EXPECT_NEAR(r->best->position.x, table[2][0].x, 1e-6);
      EXPECT_EQ(r->margin, 3);
      EXPECT_EQ(r->repeats, 3);
      EXPECT_EQ(r->new_candidates, 3);
      EXPECT_FALSE(r->converged);
    }
  }
}

TEST(RelocTrackerTest, ConvergesWhenOneCandidateRemains) {
  auto map = MakeMap({{"pole", {0, 4}}, {"toilet", {0, -4}}});
  auto t = RelocTracker::Create(map, PaperCreation());
  ASSERT_TRUE(t.ok());
  auto r = t->Step(std::nullopt, Obs("pole", 4, "toilet", 4));
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->converged);
  EXPECT_EQ(r->margin, 1);
  EXPECT_NEAR(r->best->position.x, 0.0, 1e-12);
}

TEST(RelocTrackerTest, NoObservationMovesButKeepsScores) {
  auto map = MakeMap({{"pole", {0, 4}}, {"toilet", {0, -4}}});
  auto t = RelocTracker::Create(map, PaperCreation());
  ASSERT_TRUE(t.ok());
  ASSERT_TRUE(t->Step(std::nullopt, Obs("pole", 4, "toilet", 4)).ok());
  for (int i = 0; i < 5; ++i) {
    auto r = t->Step(Odometry{1.0, 0.0, 0.0}, Observation{});
    ASSERT_TRUE(r.ok());
    EXPECT_FALSE(r->observation_used);
  }
  const auto c = t->candidates();
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].score, 1);
  EXPECT_NEAR(c[0].position.x, 5.0, 1e-12);
  EXPECT_EQ(c[0].age, 6);
}

TEST(RelocTrackerTest, OneSidedObservationConfirmsOrDrops) {
  auto map = MakeMap({{"pole", {0, 4}},
                      {"toilet", {0, -4}},
                      {"pole", {100, 4}},
                      {"toilet", {100, -4}},
                      {"cone", {103, 3}}});
  TrackerParams params = PaperCreation();
  params.filter.candidates.heading_gate_sigmas = 1e-9;  // trust the headings: no turn of the travel allowed
  auto t = RelocTracker::Create(map, params);
  ASSERT_TRUE(t.ok());
  ASSERT_TRUE(t->Step(std::nullopt, Obs("pole", 4, "toilet", 4)).ok());
  ASSERT_EQ(t->num_candidates(), 2);
  // Only the candidate at (100, 0) moved to (103, 0) has a cone 3 m to its left.
  Observation one;
  one.left = SideObservation{"cone", 3.0};
  auto r = t->Step(Odometry{3.0, 0.0, 0.0}, one);
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->num_candidates, 1);
  EXPECT_TRUE(r->converged);
  EXPECT_NEAR(r->best->position.x, 103.0, 1e-12);
  EXPECT_EQ(r->best->score, 1);
  // The same cone seen on the right contradicts the heading: dropped.
  Observation wrong;
  wrong.right = SideObservation{"cone", 3.0};
  r = t->Step(Odometry{0.0, 0.0, 0.0}, wrong);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->num_candidates, 0);
  EXPECT_FALSE(r->best.has_value());
}

TEST(RelocTrackerTest, RejectsBadInput) {
  auto map = MakeMap({{"pole", {0, 4}}});
  EXPECT_FALSE(RelocTracker::Create(nullptr).ok());
  TrackerParams bad;
  bad.filter.candidates.merge_distance_m = -1;
  EXPECT_FALSE(RelocTracker::Create(map, bad).ok());
  TrackerParams bad_fork;
  bad_fork.filter.mirror_fork_sigmas = NAN;
  EXPECT_FALSE(RelocTracker::Create(map, bad_fork).ok());
  auto t = RelocTracker::Create(map);
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(t->Step(std::nullopt, Obs("pole", -1, "pole", 2)).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(t->Step(Odometry{INFINITY, 0, 0}, Obs("pole", 1, "pole", 2)).status().code(),
            absl::StatusCode::kInvalidArgument);
  // A category the map lacks matches nothing: no candidates, not an error.
  auto r = t->Step(std::nullopt, Obs("crane", 1, "pole", 2));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->num_candidates, 0);
}

// kFilter: a new position gets one candidate per slice of its heading arc.
TEST(RelocTrackerFilterTest, HeadingSlicesCoverTheArc) {
  auto map = MakeMap({{"pole", {0, 10}}, {"toilet", {0, -10}}});
  TrackerParams params;
  params.filter.glancing_sin = 0.0;
  auto t = RelocTracker::Create(map, params);
  ASSERT_TRUE(t.ok());
  ASSERT_TRUE(t->Step(std::nullopt, Obs("pole", 10.0, "toilet", 10.0)).ok());
  // Tangent at (0, 0); arc: east +- pi/2, in ceil(pi / 0.8) = 4 slices of pi/4.
  const auto c = t->candidates();
  ASSERT_EQ(c.size(), 4u);
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(c[k].position.x, 0.0, 1e-12);
    EXPECT_NEAR(c[k].position.y, 0.0, 1e-12);
    EXPECT_NEAR(c[k].heading, -kPi / 2 + (2 * k + 1) * kPi / 8, 1e-12) << k;
    EXPECT_NEAR(c[k].heading_sigma, (kPi / 8) / std::sqrt(3.0), 1e-12);
  }
}

// kFilter: where the circles only touch, the ranges moved by +-2 sigma seed candidates
// along the circles as well: here +0.6 m on both gives (+-sqrt(4.6^2 - 16), 0); the other
// three moves land within glancing_spacing_m (1.5 m) of the tangent point.
TEST(RelocTrackerFilterTest, GlancingPairSeedsAlongTheCircles) {
  auto map = MakeMap({{"pole", {0, 4}}, {"toilet", {0, -4}}});
  TrackerParams params;
  params.filter.max_heading_slice_rad = 0.0;
  auto t = RelocTracker::Create(map, params);
  ASSERT_TRUE(t.ok());
  ASSERT_TRUE(t->Step(std::nullopt, Obs("pole", 4.0, "toilet", 4.0)).ok());
  const auto c = t->candidates();
  ASSERT_EQ(c.size(), 3u);
  const double h = std::sqrt(4.6 * 4.6 - 16.0);
  const double xs[3] = {0.0, h, -h};
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(c[k].position.x, xs[k], 1e-9) << k;
    EXPECT_NEAR(c[k].position.y, 0.0, 1e-9) << k;
    EXPECT_NEAR(c[k].heading, 0.0, 1e-9) << k;  // east: the pole (north) on the left
  }
}

// kFilter on exact ranges, candidates spawned only while there are none: of the heading
// slices (+-0.34 rad off the true east) one is pulled onto the true pose and the other
// dies or merges into it; the mirror hypotheses at (20, 0) die once the ranges shrink.
class FilterTrackingTest : public ::testing::Test {
 protected:
  static constexpr WorldPoint kA{10, 8}, kB{10, -8};
  std::shared_ptr<const RelocMap> map_ = MakeMap({{"pole", kA}, {"toilet", kB}});
  static Observation At(double x) {
    return Obs("pole", std::hypot(kA.x - x, kA.y), "toilet", std::hypot(kB.x - x, kB.y));
  }
  static TrackerParams Tracking() {
    TrackerParams p;
    p.filter.candidates.spawn_every_step = false;
    return p;
  }
};

TEST_F(FilterTrackingTest, ConvergesOnTheTruePose) {
  auto t = RelocTracker::Create(map_, Tracking());
  ASSERT_TRUE(t.ok());
  auto r = t->Step(std::nullopt, At(0.0));
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->num_candidates, 4);  // 2 points x 2 slices of the arc (-0.675, 0.675)
  for (int s = 1; s <= 6; ++s) {
    r = t->Step(Odometry{1.0, 0.0, 0.0}, At(s));
    ASSERT_TRUE(r.ok());
  }
  ASSERT_TRUE(r->converged) << r->num_candidates;
  EXPECT_NEAR(r->best->position.x, 6.0, 0.02);
  EXPECT_NEAR(r->best->position.y, 0.0, 0.02);
  EXPECT_NEAR(r->best->heading, 0.0, 0.01);
  EXPECT_LT(r->best->position_sigma, 0.5);
  EXPECT_GT(r->best->position_sigma, 0.01);
  // Ranges 10 sigma off the prediction repeat nothing: the candidate decays away.
  Observation off = At(7.0);
  off.left->distance_m += 3.0;
  off.right->distance_m += 3.0;
  r = t->Step(Odometry{1.0, 0.0, 0.0}, off);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->repeats, 0);
  EXPECT_EQ(r->num_candidates, 0);
}

// The gate scales with the candidate's uncertainty: a range 1 m off (3.3 range sigmas)
// still repeats a candidate whose position is uncertain, and a one-sided range that fits
// updates it (one side missing is an allowed observation).
TEST_F(FilterTrackingTest, OneSideUpdatesAndGateFollowsUncertainty) {
  auto t = RelocTracker::Create(map_, Tracking());
  ASSERT_TRUE(t.ok());
  ASSERT_TRUE(t->Step(std::nullopt, At(0.0)).ok());
  for (int s = 1; s <= 6; ++s) ASSERT_TRUE(t->Step(Odometry{1.0, 0.0, 0.0}, At(s)).ok());
  ASSERT_EQ(t->num_candidates(), 1);
  Observation one = At(7.0);
  one.right.reset();
  auto r = t->Step(Odometry{1.0, 0.0, 0.0}, one);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->repeats, 1);
  EXPECT_NEAR(r->best->position.x, 7.0, 0.05);
  Observation noisy = At(8.0);
  noisy.left->distance_m += 1.0;
  r = t->Step(Odometry{1.0, 0.0, 0.0}, noisy);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->repeats, 1);
  EXPECT_TRUE(r->converged);
}

// kFilter, mirror fork. The vehicle drives east along y = 0 and first converges on a pole
// and a toilet abeam at x = 10; from x = 13 it sees a fence and an office whose line crosses
// the road at x = 40. Near that line their two ranges cannot tell its sides apart, so the
// candidate gets a twin mirrored across it -- the same distance to both nodes, the same
// heading and score -- once for this pair; once the twins agree the better fit stays, and
// the true candidate stays on the truth throughout (exact ranges).
TEST(RelocTrackerFilterTest, CandidateOnThePairLineForksItsMirrorTwinOnce) {
  const WorldPoint kA{10, 8}, kB{10, -8}, kL{20, 4}, kR{60, -4};
  auto map = MakeMap({{"pole", kA}, {"toilet", kB}, {"fence", kL}, {"office", kR}});
  auto at = [&](double x) {
    if (x <= 12.0) {
      return Obs("pole", std::hypot(kA.x - x, kA.y), "toilet", std::hypot(kB.x - x, kB.y));
    }
    return Obs("fence", std::hypot(kL.x - x, kL.y), "office", std::hypot(kR.x - x, kR.y));
  };
  // Reflection across the line L-R.
  const double lx = kR.x - kL.x, ly = kR.y - kL.y, len = std::hypot(lx, ly);
  const double nx = -ly / len, ny = lx / len;
  auto mirror = [&](WorldPoint p) {
    const double d = (p.x - kL.x) * nx + (p.y - kL.y) * ny;
    return WorldPoint{p.x - 2 * d * nx, p.y - 2 * d * ny};
  };
  // The candidate's distance to the line in sigmas of its position across it.
  auto sigmas_off_line = [&](const Candidate& c) {
    const double d = (c.position.x - kL.x) * nx + (c.position.y - kL.y) * ny;
    const auto& p = c.position_cov;
    return std::abs(d) / std::sqrt(nx * nx * p[0] + 2 * nx * ny * p[1] + ny * ny * p[2]);
  };
  auto mirrored_pairs = [&](const std::vector<Candidate>& c) {
    int n = 0;
    for (std::size_t a = 0; a < c.size(); ++a) {
      for (std::size_t b = a + 1; b < c.size(); ++b) {
        const WorldPoint m = mirror(c[a].position);
        if (std::hypot(m.x - c[b].position.x, m.y - c[b].position.y) < 1e-9 &&
            std::hypot(c[a].position.x - c[b].position.x, c[a].position.y - c[b].position.y) >
                1e-6) {
          ++n;
        }
      }
    }
    return n;
  };
  for (const double fork_sigmas : {3.0, 0.0}) {
    TrackerParams params;
    params.filter.candidates.spawn_every_step = false;
    params.filter.mirror_fork_sigmas = fork_sigmas;
    auto t = RelocTracker::Create(map, params);
    ASSERT_TRUE(t.ok());
    ASSERT_TRUE(t->Step(std::nullopt, at(0.0)).ok());
    int forks = 0, max_candidates = 0, two_steps = 0;
    double worst = 0.0, fork_x = NAN, sigmas_before = NAN;
    for (int s = 1; s <= 55; ++s) {
      auto r = t->Step(Odometry{1.0, 0.0, 0.0}, at(s));
      ASSERT_TRUE(r.ok());
      if (s == 12) {
        ASSERT_TRUE(r->converged) << r->num_candidates;
      }
      if (s < 12) continue;
      const std::vector<Candidate> c = t->candidates();
      max_candidates = std::max(max_candidates, r->num_candidates);
      if (r->num_candidates == 2) ++two_steps;
      if (const int m = mirrored_pairs(c); m > 0) {
        ++forks;
        ASSERT_EQ(c.size(), 2u);
        if (std::isnan(fork_x)) {
          fork_x = s;
          // At the first step within 3 sigma of the line.
          EXPECT_LE(sigmas_off_line(c[0]), 3.0);
          EXPECT_GT(sigmas_before, 3.0);
        }
        for (const WorldPoint n : {kL, kR}) {  // the twins fit both ranges equally
          EXPECT_NEAR(std::hypot(c[0].position.x - n.x, c[0].position.y - n.y),
                      std::hypot(c[1].position.x - n.x, c[1].position.y - n.y), 1e-9);
        }
        EXPECT_EQ(c[0].score, c[1].score);
        EXPECT_EQ(c[0].heading, c[1].heading);
      }
      if (c.size() == 1) sigmas_before = sigmas_off_line(c[0]);
      double nearest = INFINITY;
      for (const Candidate& k : c) {
        nearest = std::min(nearest, std::hypot(k.position.x - s, k.position.y));
      }
      worst = std::max(worst, nearest);
    }
    // The merge weighs the wrong twin by its worse fit since the fork: 0.11 m at x = 48.
    EXPECT_LT(worst, fork_sigmas > 0.0 ? 0.15 : 0.01) << fork_sigmas;
    const std::vector<Candidate> c = t->candidates();
    ASSERT_EQ(c.size(), 1u) << fork_sigmas;
    EXPECT_NEAR(c[0].position.x, 55.0, 0.1);
    EXPECT_NEAR(c[0].position.y, 0.0, 0.1);
    if (fork_sigmas > 0.0) {
      // Before the line (x = 40): 35, about 1 m from it at 0.4 m sigma. The twin lives
      // until x = 48, where the two agree within 2 sigma and the better fit stays.
      EXPECT_NEAR(fork_x, 35.0, 3.0);
      EXPECT_EQ(forks, 1);  // exact mirrors only at the fork: then each twin is updated
      EXPECT_GE(two_steps, 10);
      EXPECT_EQ(max_candidates, 2);
    } else {
      EXPECT_EQ(forks, 0);
      EXPECT_EQ(max_candidates, 1);
    }
  }
}

// The grid index must find exactly the pairs of the paper's all-pairs enumeration.
TEST(RelocTrackerTest, IndexedSearchEqualsAllPairs) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 500.0);
  const char* cats[] = {"pole", "toilet", "cone", "site_office"};
  NodeMap m;
  for (int i = 0; i < 400; ++i)
    ASSERT_TRUE(m.AddNode(cats[i % 4], {4e5 + u(rng), 4e6 + u(rng)}).ok());
  auto map = *RelocMap::Create(m);
  for (bool spawn_every_step : {true, false}) {
    TrackerParams pi, pa;
    pa.filter.candidates.pair_search = PairSearch::kAllPairs;
    pi.filter.candidates.spawn_every_step = pa.filter.candidates.spawn_every_step =
        spawn_every_step;
    auto ti = *RelocTracker::Create(map, pi);
    auto ta = *RelocTracker::Create(map, pa);
    std::uniform_real_distribution<double> r(2.0, 40.0);
    for (int s = 0; s < 12; ++s) {
      const Observation o = Obs(cats[s % 4], r(rng), cats[(s * 3 + 1) % 4], r(rng));
      const Odometry odo{2.0, 0.1, 0.05};
      auto ri = ti.Step(odo, o);
      auto ra = ta.Step(odo, o);
      ASSERT_TRUE(ri.ok() && ra.ok());
      if (spawn_every_step) {
        EXPECT_EQ(ri->pairs_kept, ra->pairs_kept);
      }
      EXPECT_LE(ri->pairs_checked, ra->pairs_checked);
      const auto ci = ti.candidates(), ca = ta.candidates();
      ASSERT_EQ(ci.size(), ca.size());
      for (std::size_t k = 0; k < ci.size(); ++k) {
        EXPECT_EQ(ci[k].position, ca[k].position);
        EXPECT_EQ(ci[k].score, ca[k].score);
      }
    }
  }
}

}  // namespace
}  // namespace digmap::reloc
