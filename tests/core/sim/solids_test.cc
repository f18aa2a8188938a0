// Known answers of the family solids' height fields, their bounds, and the classic conversion.
#include "core/sim/solids.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/sim/rng.h"

namespace digmap::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(SolidTest, BlockTopBatterChamferTiltCorner) {
  Solid b = BlockSolid(0, 0, 2.0, 1.0, 0.0, 1.5);
  EXPECT_FLOAT_EQ(b.Top(0, 0), 1.5f);
  EXPECT_FLOAT_EQ(b.Top(1.9, 0.9), 1.5f);
  EXPECT_EQ(b.Top(2.1, 0), kNoTop);
  EXPECT_EQ(b.Top(0, -1.01), kNoTop);
  Solid battered = b;
  battered.batter = 0.5;  // 0.5 m run per metre: 0.1 m inside the edge -> 0.2 m high
  EXPECT_NEAR(battered.Top(1.9, 0), 0.2, 1e-6);
  EXPECT_FLOAT_EQ(battered.Top(0, 0), 1.5f);
  Solid chamfered = b;
  chamfered.chamfer = 0.3;  // 45 deg bevel: 0.1 m inside -> 1.5 - 0.3 + 0.1
  EXPECT_NEAR(chamfered.Top(1.9, 0), 1.3, 1e-6);
  EXPECT_FLOAT_EQ(chamfered.Top(1.0, 0), 1.5f);
  Solid tilted = b;
  tilted.tilt_u = 0.1;
  tilted.tilt_v = -0.2;
  EXPECT_NEAR(tilted.Top(1.0, 0.5), 1.5 + 0.1 - 0.1, 1e-6);
  EXPECT_NEAR(tilted.MaxTop(), 1.5 + 0.2 + 0.2, 1e-6);
  Solid rounded = b;
  rounded.corner = 0.5;
  EXPECT_EQ(rounded.Top(1.9, 0.9), kNoTop);  // 0.566 m from the corner centre > 0.5
  EXPECT_FLOAT_EQ(rounded.Top(1.8, 0.8), 1.5f);
  // A rotated block.
  Solid r = BlockSolid(1.0, 2.0, 2.0, 0.5, 0.0, 1.0, kPi / 2);
  EXPECT_FLOAT_EQ(r.Top(1.0, 3.9), 1.0f);
  EXPECT_EQ(r.Top(2.9, 2.0), kNoTop);
}

TEST(SolidTest, SuperellipsoidBlob) {
  Solid e = BlobSolid(0, 0, 2.0, 1.0, 1.0, 1.0);  // half ellipsoid on z = 1, 1 m high
  EXPECT_FLOAT_EQ(e.Top(0, 0), 2.0f);
  EXPECT_NEAR(e.Top(1.0, 0), 1.0 + std::sqrt(0.75), 1e-6);
  EXPECT_EQ(e.Top(2.01, 0), kNoTop);
  EXPECT_EQ(e.Top(1.5, 0.75), kNoTop);                       // outside the ellipse
  Solid sq = BlobSolid(0, 0, 2.0, 1.0, 1.0, 1.0, 4.0, 4.0);  // squarer in plan and profile
  EXPECT_GT(sq.Top(1.5, 0.75), 1.0f);
  EXPECT_GT(sq.Top(1.0, 0), e.Top(1.0, 0));
}

TEST(SolidTest, Cylinders) {
  Solid c = LyingCylinderSolid(0, 0, 2.0, 0.5, 0.5);
  EXPECT_FLOAT_EQ(c.Top(0, 0), 1.0f);
  EXPECT_NEAR(c.Top(1.0, 0.3), 0.9, 1e-6);
  EXPECT_EQ(c.Top(2.1, 0), kNoTop);
  EXPECT_EQ(c.Top(0, 0.5), kNoTop);
  Solid across = LyingCylinderSolid(0, 0, 2.0, 0.5, 0.5, kPi / 2);  // axis along v
  EXPECT_NEAR(across.Top(0.3, 1.5), 0.9, 1e-6);
  Solid u = UprightCylinderSolid(0, 0, 0.5, 0.0, 2.0, 0.2);
  EXPECT_NEAR(u.Top(0, 0), 2.2, 1e-6);
  EXPECT_NEAR(u.Top(0.3, 0), 2.0 + 0.2 * 0.8, 1e-6);
  EXPECT_EQ(u.Top(0.6, 0), kNoTop);
}

TEST(SolidTest, CapsuleHorizontalAndSloped) {
  Solid h = CapsuleSolid({0, 0, 1}, {4, 0, 1}, 0.5);
  EXPECT_NEAR(h.Top(2, 0), 1.5, 1e-6);
  EXPECT_NEAR(h.Top(2, 0.3), 1.4, 1e-6);
  EXPECT_NEAR(h.Top(-0.3, 0), 1.4, 1e-6);  // end cap
  EXPECT_EQ(h.Top(5, 0), kNoTop);
  Solid s = CapsuleSolid({0, 0, 0}, {4, 0, 4}, 0.5);  // 45 deg
  EXPECT_NEAR(s.Top(2, 0), 2.0 + 0.5 * std::sqrt(2.0), 1e-6);
  EXPECT_NEAR(s.MaxTop(), 4.5, 1e-6);
  Solid v = CapsuleSolid({1, 1, 0}, {1, 1, 6}, 0.2);  // a mast
  EXPECT_NEAR(v.Top(1, 1), 6.2, 1e-6);
  EXPECT_EQ(v.Top(1.3, 1), kNoTop);
}

TEST(SolidTest, PileConeRidgeTruncatedScoopedSkirt) {
  Solid p = PileSolid(0, 0, 0.0, 2.0, 0.7);
  EXPECT_FLOAT_EQ(p.Top(0, 0), 2.0f);
  EXPECT_NEAR(p.Top(1, 0), 1.3, 1e-6);
  EXPECT_EQ(p.Top(3.5, 0), kNoTop);  // no skirt: nothing below the seat
  p.skirt = 1.0;
  EXPECT_NEAR(p.Top(3.5, 0), 2.0 - 2.45, 1e-6);  // continues below the seating plane
  EXPECT_EQ(p.Top(5, 0), kNoTop);
  Solid t = p;
  t.trunc = 1.5;
  EXPECT_FLOAT_EQ(t.Top(0, 0), 1.5f);
  EXPECT_NEAR(t.Top(1, 0), 1.3, 1e-6);
  Solid r = PileSolid(0, 0, 3.0, 2.0, 0.7);
  EXPECT_FLOAT_EQ(r.Top(2.5, 0), 2.0f);
  EXPECT_NEAR(r.Top(3.5, 0.0), 2.0 - 0.35, 1e-6);
  Solid s = p;
  s.scoop_r = 1.0, s.scoop_dir = 0.0, s.scoop_dist = 1.5, s.scoop_z = 0.2;
  EXPECT_NEAR(s.Top(1.5, 0), 0.2, 1e-6);   // the scooped floor
  EXPECT_NEAR(s.Top(-1.0, 0), 1.3, 1e-6);  // the other side is untouched
  Solid h = p;
  h.harm_amp = {0.1, 0.0, 0.0, 0.0};  // k = 2: the outline is 10 % wider along u
  EXPECT_NEAR(h.Top(1.1, 0), 1.3, 1e-6);
  EXPECT_NEAR(h.Top(0, 0.9), 1.3, 1e-6);
  // Rough piles stay within the roughness of the smooth one.
  Solid rough = p;
  rough.rough = 0.05;
  rough.rough_seed = 7;
  for (double x = -2.0; x <= 2.0; x += 0.37) EXPECT_NEAR(rough.Top(x, 0.3), p.Top(x, 0.3), 0.0501);
}

TEST(SolidTest, TipperEmptyLoadedRaised) {
  Solid t = TipperSolid(0, 0, 2.0, 1.0, 1.0);
  t.floor = 0.15, t.wall = 0.5, t.thick = 0.1, t.head = 0.3;
  t.load = std::nan("");
  EXPECT_NEAR(t.Top(0, 0), 1.15, 1e-6);     // floor
  EXPECT_NEAR(t.Top(0, 0.95), 1.5, 1e-6);   // side wall
  EXPECT_NEAR(t.Top(1.95, 0), 1.8, 1e-6);   // headboard
  EXPECT_NEAR(t.Top(-1.95, 0), 1.5, 1e-6);  // tailgate
  EXPECT_EQ(t.Top(0, 1.1), kNoTop);
  Solid loaded = t;
  loaded.load = 0.4;
  EXPECT_NEAR(loaded.Top(0, 0), 1.9, 1e-6);  // heaped 0.4 m above the rim at the centre
  Solid raised = t;
  raised.raise = kPi / 4;
  const double s2 = std::sqrt(0.5);
  const double pu = -2.0 + 4.0 * s2 - 0.8 * s2, top = 1.0 + 4.0 * s2 + 0.8 * s2;
  EXPECT_NEAR(raised.Top(pu, 0), top, 1e-3);  // the headboard's top edge
  EXPECT_NEAR(raised.MaxTop(), top, 1e-6);
  EXPECT_NEAR(raised.Top(-2.0 + 1.0 * s2, 0), 1.0 + s2 + 0.15 * s2, 0.12);  // tilted floor
}

TEST(SolidTest, BoundsHoldEveryColumn) {
  Rng rng(5);
  std::vector<Solid> solids = {BlockSolid(0.5, -0.3, 1.2, 0.6, 0.0, 1.0, 0.4),
                               BlobSolid(0, 0, 1.0, 0.5, 0.2, 1.0, 3.0, 3.0, -0.8),
                               LyingCylinderSolid(1, 1, 1.5, 0.4, 0.4, 1.1),
                               UprightCylinderSolid(-1, 0.5, 0.3, 0.0, 3.0),
                               CapsuleSolid({0, 0, 1}, {2, 1.5, 3}, 0.3),
                               PileSolid(0, 0, 1.5, 2.0, 0.6, 0.7),
                               TipperSolid(0, 0, 2.0, 1.0, 1.0)};
  solids[5].skirt = 2.0;
  solids[5].harm_amp = {0.1, 0.05, 0.0, 0.02};
  solids[6].raise = 0.8;
  solids[6].load = std::nan("");
  for (const Solid& s : solids) {
    double u0, u1, v0, v1;
    s.Bounds(&u0, &u1, &v0, &v1);
    for (int i = 0; i < 4000; ++i) {
      const double u = rng.Uniform(u0 - 3, u1 + 3), v = rng.Uniform(v0 - 3, v1 + 3);
      const float h = s.Top(u, v);
      if (u < u0 || u > u1 || v < v0 || v > v1) {
        EXPECT_EQ(h, kNoTop) << static_cast<int>(s.type) << " at " << u << "," << v;
      } else if (h != kNoTop) {
        EXPECT_LE(h, s.MaxTop() + 1e-4f) << static_cast<int>(s.type);
      }
    }
  }
}

TEST(SolidTest, ModelTopIsTheHighestSolidAndClassicConversionMatches) {
  Model m;
  m.solids = {BlockSolid(0, 0, 1, 1, 0, 1), BlockSolid(0.5, 0, 0.2, 0.2, 0, 2)};
  int which = -1;
  EXPECT_FLOAT_EQ(m.Top(0.5, 0, &which), 2.0f);
  EXPECT_EQ(which, 1);
  EXPECT_FLOAT_EQ(m.Top(-0.5, 0, &which), 1.0f);
  EXPECT_EQ(which, 0);
  EXPECT_EQ(m.Top(3, 0, &which), kNoTop);
  EXPECT_EQ(which, -1);
  // Classic shapes keep their heights (inside their footprint).
  for (std::uint64_t seed = 1; seed < 40; ++seed) {
    Rng rng(seed);
    const Shape shape = MakeOfClass(static_cast<ObjectClass>(seed % 6), rng);
    const Model cm = ModelFromClassic(shape);
    Rng pts(seed + 100);
    double u0, u1, v0, v1;
    shape.Bounds(&u0, &u1, &v0, &v1);
    for (int i = 0; i < 200; ++i) {
      const double u = pts.Uniform(u0, u1), v = pts.Uniform(v0, v1);
      const float h = shape.HeightAt(u, v, nullptr);
      if (h > 0.05f) {
        EXPECT_NEAR(cm.Top(u, v), h, 1e-4) << shape.kind;
      }
    }
  }
}

}  // namespace
}  // namespace digmap::sim
