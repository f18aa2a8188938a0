// Composed solids for simulated objects: primitives in an object frame and their height field.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/common/object_class.h"
#include "core/sim/rng.h"

namespace digmap::sim {

// One solid part of an object, seen from above as a height field over its footprint.
// Coordinates are in the object frame (u forward along the object's yaw, v to its left) [m].
struct Prim {
  enum class Type : std::uint8_t {
    kBox,       // |pu| <= hl, |pv| <= hw; top z0 at pu = -hl rising linearly to z1 at +hl
    kProfile,   // |pv| <= hw; top piecewise linear through knots (ku[i], kz[i]) along pu
    kCylinder,  // lying along pu (|pu| <= hl), radius z0, bottom at z1
    kCone,      // peak z0 at the centre, flanks with slope z1 (tan of the angle)
    kRidge,     // crest |pu| <= hl at z0, flanks with slope z1
    kDome,      // half-ellipsoid with semi-axes hl, hw; top z0, base z1
  };
  Type type = Type::kBox;
  double cx = 0.0, cy = 0.0;  // centre in the object frame [m]
  double cs = 1.0, sn = 0.0;  // cos/sin of the primitive's yaw in the object frame
  double hl = 0.5, hw = 0.5;  // half extents along / across the primitive [m]
  float z0 = 1.0f, z1 = 1.0f;
  int num_knots = 0;
  std::array<float, 4> ku{};
  std::array<float, 4> kz{};
  std::array<std::uint8_t, 3> rgb{128, 128, 128};

  // Height of the top surface at primitive-frame point (pu, pv); <= 0 when outside.
  [[nodiscard]] float HeightLocal(double pu, double pv) const;
  // Height at an object-frame point.
  [[nodiscard]] float HeightAt(double u, double v) const {
    const double du = u - cx, dv = v - cy;
    return HeightLocal(du * cs + dv * sn, -du * sn + dv * cs);
  }
  // Half extent of the footprint along the primitive axes (cones: radius at ground).
  [[nodiscard]] double ExtentU() const;
  [[nodiscard]] double ExtentV() const;
};

// An object as a union of primitives (top surface = max over them).
struct Shape {
  ObjectClass object_class = ObjectClass::kNoise;
  std::string kind;
  std::vector<Prim> prims;

  // Max height over primitives at object-frame (u, v) and the colour of the top one.
  [[nodiscard]] float HeightAt(double u, double v, const std::uint8_t** rgb) const {
    float best = 0.0f;
    const std::uint8_t* col = nullptr;
    for (const Prim& p : prims) {
      const float h = p.HeightAt(u, v);
      if (h > best) {
        best = h;
        col = p.rgb.data();
      }
    }
    if (rgb != nullptr) *rgb = col;
    return best;
  }
  // Axis-aligned bounds of the footprint in the object frame [m].
  void Bounds(double* u0, double* u1, double* v0, double* v1) const;
  // Max height of any primitive (an upper bound of HeightAt) [m].
  [[nodiscard]] float MaxHeight() const;
};

// Builders. Sizes are realistic for Japanese sites (metres); yaw is applied by the caller.
[[nodiscard]] Shape MakeBackhoe(Rng& rng);
[[nodiscard]] Shape MakeDumpTruck(Rng& rng);
[[nodiscard]] Shape MakeConstructionVehicle(Rng& rng);  // bulldozer, roller, wheel_loader
[[nodiscard]] Shape MakePersonalVehicle(Rng& rng);      // car, van, kei_truck
[[nodiscard]] Shape MakeMaterial(Rng& rng);             // pallet stacks/rows, pipes, ...
[[nodiscard]] Shape MakeSedimentCone(Rng& rng, double max_height);
// max_half_length: longest crest half-length [m].
[[nodiscard]] Shape MakeSedimentRidge(Rng& rng, double max_height, double max_half_length = 6.0);
[[nodiscard]] Shape MakePerson(Rng& rng);
[[nodiscard]] Shape MakeToilet(Rng& rng);
[[nodiscard]] Shape MakePole(Rng& rng);
[[nodiscard]] Shape MakeFence(Rng& rng, double length);
[[nodiscard]] Shape MakeBush(Rng& rng);
[[nodiscard]] Shape MakeSpike(Rng& rng);
[[nodiscard]] Shape MakeSiteOffice(Rng& rng);

// Shape of a class chosen at random among its kinds (sediment: cone or ridge).
[[nodiscard]] Shape MakeOfClass(ObjectClass c, Rng& rng);

}  // namespace digmap::sim
