// Solids of the family objects: height fields over an object frame, and models built of them.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/common/object_class.h"
#include "core/sim/shapes.h"

namespace digmap::sim {

// Top() of a column that misses the solid.
inline constexpr float kNoTop = -std::numeric_limits<float>::infinity();

// One solid seen from above: the height of its top surface over the object frame (u forward
// along the object's yaw, v to its left, z up from the seating plane) [m]. Everything is a
// 2.5-D height field: the space under an overhang counts as filled. Solids in the object frame
// have a centre (cx, cy) and a yaw (cs, sn) of their own, except capsules (object frame).
struct Solid {
  enum class Type : std::uint8_t {
    // Box |pu| <= hl, |pv| <= hw from zb up to the top plane zt + tilt_u pu + tilt_v pv, its
    // plan corners rounded by `corner`, walls battered (horizontal run `batter` per metre of
    // rise: 0 = vertical), top edges chamfered at 45 deg by `chamfer`.
    kBlock,
    // Superellipsoid blob: (|pu/hl|^e + |pv/hw|^e)^(1/e) = rho <= 1,
    // top zc + zr (1 - rho^n)^(1/n) (e = n = 2: half ellipsoid on its base plane zc).
    kBlob,
    // Cylinder lying along pu, |pu| <= hl, radius r, axis at height zc: top zc + sqrt(r^2-pv^2).
    kLyingCylinder,
    // Upright cylinder of radius r from zb to zt, with a domed cap of height `cap` on top.
    kUprightCylinder,
    // Capsule (3-D segment p0 -> p1 in the object frame, radius r): booms, arms, masts, pipes.
    kCapsule,
    // Tipper body: length 2 hl (rear pu = -hl, the hinge), outer width 2 hw, bottom at zb,
    // floor thickness `floor`, side walls `wall` high and `thick` thick, a headboard `head`
    // above the walls, an optional tailgate and canopy (over the cab, `canopy` long), a load
    // heaped `load` above the rim (< 0: below the rim; NaN: empty), raised by `raise` [rad]
    // about the rear hinge.
    kTipper,
    // Granular pile: a cone (crest half-length hl = 0) or ridge core, peak `zt`, flank slope
    // `slope` (tan), outline scaled by angular harmonics k = 2..5, top truncated at `trunc`,
    // a scooped face (bite of radius `scoop_r` at angle scoop_dir, floor scoop_z), roughness
    // `rough` [m] on a 0.7 m lattice (seeded), and a base that continues `skirt` below the
    // seating plane so the pile meets sloping ground.
    kPile,
    // Top piecewise linear through knots (ku[i], kz[i]) along pu, |pv| <= hw (classic booms).
    kProfile,
  };
  Type type = Type::kBlock;
  double cx = 0.0, cy = 0.0;  // centre in the object frame [m]
  double cs = 1.0, sn = 0.0;  // cos/sin of the solid's yaw in the object frame
  double hl = 0.5, hw = 0.5;  // half extents along / across [m]
  double zb = 0.0, zt = 1.0;  // base and top [m] (blob: zc = zb, zr = zt - zb)
  // Block.
  double batter = 0.0, chamfer = 0.0, corner = 0.0, tilt_u = 0.0, tilt_v = 0.0;
  // Blob exponents.
  double e = 2.0, n = 2.0;
  // Cylinders, capsules.
  double r = 0.5;
  double cap = 0.0;
  std::array<double, 3> p0{}, p1{};
  // Tipper.
  double floor = 0.15, wall = 0.5, thick = 0.1, head = 0.3, canopy = 0.0, load = 0.0, raise = 0.0;
  bool tailgate = true;
  // Pile.
  double slope = 0.7, trunc = 1e9, skirt = 0.0;
  std::array<double, 4> harm_amp{}, harm_phase{};
  double scoop_r = 0.0, scoop_dir = 0.0, scoop_dist = 0.0, scoop_z = 0.0;
  double rough = 0.0;
  std::uint64_t rough_seed = 0;
  // Profile.
  int num_knots = 0;
  std::array<float, 4> ku{};
  std::array<float, 4> kz{};

  std::array<std::uint8_t, 3> rgb{128, 128, 128};

  // Height of the top at solid-frame (pu, pv) [m]; kNoTop when the column misses it.
  [[nodiscard]] float TopLocal(double pu, double pv) const;
  // Height of the top at object-frame (u, v) [m]; kNoTop when the column misses it.
  [[nodiscard]] float Top(double u, double v) const {
    if (type == Type::kCapsule) return TopLocal(u, v);
    const double du = u - cx, dv = v - cy;
    return TopLocal(du * cs + dv * sn, -du * sn + dv * cs);
  }
  // Object-frame axis-aligned bounds of the columns where Top() > kNoTop (skirts included).
  void Bounds(double* u0, double* u1, double* v0, double* v1) const;
  // Upper bound of Top() [m].
  [[nodiscard]] float MaxTop() const;
};

// Builders (object frame; yaw in the object frame [rad]).
[[nodiscard]] Solid BlockSolid(double cx, double cy, double hl, double hw, double zb, double zt,
                               double yaw = 0.0);
// Block spanning u in [u0, u1], v in [v0, v1].
[[nodiscard]] Solid BlockSpan(double u0, double u1, double v0, double v1, double zb, double zt);
[[nodiscard]] Solid BlobSolid(double cx, double cy, double hl, double hw, double zc, double zr,
                              double e = 2.0, double n = 2.0, double yaw = 0.0);
[[nodiscard]] Solid LyingCylinderSolid(double cx, double cy, double hl, double r, double zc,
                                       double yaw = 0.0);
[[nodiscard]] Solid UprightCylinderSolid(double cx, double cy, double r, double zb, double zt,
                                         double cap = 0.0);
[[nodiscard]] Solid CapsuleSolid(std::array<double, 3> p0, std::array<double, 3> p1, double r);
[[nodiscard]] Solid PileSolid(double cx, double cy, double crest_half_length, double height,
                              double slope, double yaw = 0.0);
[[nodiscard]] Solid TipperSolid(double cx, double cy, double half_length, double half_width,
                                double bottom);

// An object of a family: solids in an object frame seated on a plane.
struct Model {
  ObjectClass object_class = ObjectClass::kNoise;
  std::string kind;  // "excavator_20t", "tipper_4t", "pile_ridge", ...
  std::string pose;  // key=value pairs, ';'-separated: "slew=35;boom=dig", "bed=raised:42"
  std::vector<Solid> solids;
  float dropout = 0.0f;  // share of LiDAR returns lost on its surface (dark paint, tarps)
  bool is_pile = false;  // granular: seated without lift (its skirt meets the ground)
  // Nominal footprint (where the object stands; skirts excluded), object frame [m].
  double fu0 = 0.0, fu1 = 0.0, fv0 = 0.0, fv1 = 0.0;

  // Top over all solids at object-frame (u, v) and the index of the top solid (-1: none).
  [[nodiscard]] float Top(double u, double v, int* solid = nullptr) const;
  [[nodiscard]] float MaxTop() const;
  // Sets the nominal footprint to the solids' bounds (without pile skirts).
  void FitFootprint();
};

// A classic shape as a model (boxes, profiles, cylinders, cones, ridges, domes; cones and
// ridges get a 2 m skirt).
[[nodiscard]] Model ModelFromClassic(const Shape& shape);

}  // namespace digmap::sim
