// Object shapes of the site simulator: primitive height fields and per-kind builders.
#include "core/sim/shapes.h"

#include <algorithm>
#include <cmath>

namespace digmap::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
using Rgb = std::array<std::uint8_t, 3>;

Prim Box(double cx, double cy, double hl, double hw, double top, Rgb rgb, double yaw = 0.0) {
  Prim p;
  p.type = Prim::Type::kBox;
  p.cx = cx;
  p.cy = cy;
  p.cs = std::cos(yaw);
  p.sn = std::sin(yaw);
  p.hl = hl;
  p.hw = hw;
  p.z0 = p.z1 = static_cast<float>(top);
  p.rgb = rgb;
  return p;
}

// Box spanning u in [u0, u1], v in [v0, v1] (object frame, no rotation).
Prim BoxSpan(double u0, double u1, double v0, double v1, double top, Rgb rgb) {
  return Box(0.5 * (u0 + u1), 0.5 * (v0 + v1), 0.5 * (u1 - u0), 0.5 * (v1 - v0), top, rgb);
}

Prim Cylinder(double cx, double cy, double hl, double radius, double bottom, Rgb rgb,
              double yaw = 0.0) {
  Prim p = Box(cx, cy, hl, radius, 0.0, rgb, yaw);
  p.type = Prim::Type::kCylinder;
  p.z0 = static_cast<float>(radius);
  p.z1 = static_cast<float>(bottom);
  return p;
}

Prim Dome(double cx, double cy, double hl, double hw, double top, double base, Rgb rgb,
          double yaw = 0.0) {
  Prim p = Box(cx, cy, hl, hw, 0.0, rgb, yaw);
  p.type = Prim::Type::kDome;
  p.z0 = static_cast<float>(top);
  p.z1 = static_cast<float>(base);
  return p;
}

Rgb Jitter(Rng& rng, Rgb c, int amount) {
  Rgb out;
  const int d = rng.Int(-amount, amount);
  for (int i = 0; i < 3; ++i) out[i] = static_cast<std::uint8_t>(std::clamp(c[i] + d, 0, 255));
  return out;
}

constexpr Rgb kYellow{230, 180, 30};
constexpr Rgb kDarkGrey{60, 60, 62};
constexpr Rgb kGlass{40, 60, 80};
constexpr Rgb kWhite{235, 235, 230};
constexpr Rgb kSoil{125, 100, 72};

}  // namespace

float Prim::HeightLocal(double pu, double pv) const {
  switch (type) {
    case Type::kBox: {
      if (std::abs(pu) > hl || std::abs(pv) > hw) return 0.0f;
      const double t = hl > 0.0 ? (pu + hl) / (2.0 * hl) : 0.0;
      return static_cast<float>(z0 + (z1 - z0) * t);
    }
    case Type::kProfile: {
      if (std::abs(pv) > hw || num_knots < 2) return 0.0f;
      if (pu < ku[0] || pu > ku[num_knots - 1]) return 0.0f;
      for (int i = 1; i < num_knots; ++i) {
        if (pu <= ku[i]) {
          const double span = ku[i] - ku[i - 1];
          const double t = span > 0.0 ? (pu - ku[i - 1]) / span : 0.0;
          return static_cast<float>(kz[i - 1] + (kz[i] - kz[i - 1]) * t);
        }
      }
      return 0.0f;
    }
    case Type::kCylinder: {
      if (std::abs(pu) > hl || std::abs(pv) >= z0) return 0.0f;
      return static_cast<float>(z1 + z0 + std::sqrt(z0 * z0 - pv * pv));
    }
    case Type::kCone: {
      const double d = std::sqrt(pu * pu + pv * pv);
      return static_cast<float>(z0 - d * z1);
    }
    case Type::kRidge: {
      const double du = std::max(std::abs(pu) - hl, 0.0);
      const double d = std::sqrt(du * du + pv * pv);
      return static_cast<float>(z0 - d * z1);
    }
    case Type::kDome: {
      const double q = (pu / hl) * (pu / hl) + (pv / hw) * (pv / hw);
      if (q >= 1.0) return 0.0f;
      return static_cast<float>(z1 + (z0 - z1) * std::sqrt(1.0 - q));
    }
  }
  return 0.0f;
}

double Prim::ExtentU() const {
  switch (type) {
    case Type::kCone:
      return z0 / z1;
    case Type::kRidge:
      return hl + z0 / z1;
    case Type::kProfile:
      return std::max(std::abs(ku[0]), std::abs(ku[std::max(num_knots - 1, 0)]));
    default:
      return hl;
  }
}

double Prim::ExtentV() const {
  switch (type) {
    case Type::kCone:
    case Type::kRidge:
      return z0 / z1;
    case Type::kCylinder:
      return z0;
    default:
      return hw;
  }
}

void Shape::Bounds(double* u0, double* u1, double* v0, double* v1) const {
  double a = 1e30, b = -1e30, c = 1e30, d = -1e30;
  for (const Prim& p : prims) {
    // Corners of the primitive's extent rectangle, rotated into the object frame.
    double eu0 = -p.ExtentU(), eu1 = p.ExtentU();
    if (p.type == Prim::Type::kProfile) {
      eu0 = p.ku[0];
      eu1 = p.ku[p.num_knots - 1];
    }
    const double ev = p.ExtentV();
    for (double pu : {eu0, eu1}) {
      for (double pv : {-ev, ev}) {
        const double u = p.cx + pu * p.cs - pv * p.sn;
        const double v = p.cy + pu * p.sn + pv * p.cs;
        a = std::min(a, u);
        b = std::max(b, u);
        c = std::min(c, v);
        d = std::max(d, v);
      }
    }
  }
  *u0 = a;
  *u1 = b;
  *v0 = c;
  *v1 = d;
}

float Shape::MaxHeight() const {
  float m = 0.0f;
  for (const Prim& p : prims) {
    switch (p.type) {
      case Prim::Type::kBox:
        m = std::max({m, p.z0, p.z1});
        break;
      case Prim::Type::kProfile:
        for (int i = 0; i < p.num_knots; ++i) m = std::max(m, p.kz[i]);
        break;
      case Prim::Type::kCylinder:
        m = std::max(m, p.z1 + 2.0f * p.z0);
        break;
      default:
        m = std::max(m, p.z0);
    }
  }
  return m;
}

Shape MakeBackhoe(Rng& rng) {
  Shape s;
  s.object_class = ObjectClass::kBackhoe;
  s.kind = "backhoe";
  const Rgb body = Jitter(rng, rng.Bernoulli(0.7) ? kYellow : Rgb{220, 110, 30}, 12);
  const double scale = rng.Uniform(0.85, 1.1);  // 10 t .. 25 t class
  const double track_l = 3.9 * scale, gauge = 2.6 * scale, track_w = 0.6 * scale;
  // Undercarriage: two tracks and the car body between them.
  s.prims.push_back(
      BoxSpan(-track_l / 2, track_l / 2, gauge / 2 - track_w, gauge / 2, 0.85 * scale, kDarkGrey));
  s.prims.push_back(BoxSpan(-track_l / 2, track_l / 2, -gauge / 2, -gauge / 2 + track_w,
                            0.85 * scale, kDarkGrey));
  s.prims.push_back(
      BoxSpan(-1.0, 1.0, -gauge / 2 + track_w, gauge / 2 - track_w, 0.7 * scale, kDarkGrey));
  // Upper structure, slewed by phi relative to the tracks.
  const double phi = rng.Uniform(-kPi, kPi);
  const double cp = std::cos(phi), sp = std::sin(phi);
  auto house_prim = [&](Prim p) {
    const double x = p.cx, y = p.cy;
    p.cx = x * cp - y * sp;
    p.cy = x * sp + y * cp;
    const double c = p.cs * cp - p.sn * sp, sn = p.sn * cp + p.cs * sp;
    p.cs = c;
    p.sn = sn;
    return p;
  };
  const double house_top = rng.Uniform(2.5, 2.8);
  const double house_w = 2.5 * scale;
  s.prims.push_back(house_prim(
      BoxSpan(-1.7 * scale, 1.2 * scale, -house_w / 2, house_w / 2, house_top - 0.25, body)));
  // Cab on the left front.
  s.prims.push_back(
      house_prim(BoxSpan(0.0, 1.2 * scale, 0.2 * scale, house_w / 2, house_top, kGlass)));
  // Counterweight at the rear, slightly rounded top.
  s.prims.push_back(house_prim(
      BoxSpan(-1.9 * scale, -1.5 * scale, -house_w / 2, house_w / 2, house_top - 0.35, body)));
  // Boom + arm as one profile along the house axis, then the bucket.
  const double reach = rng.Uniform(4.0, 7.0) * scale;
  const double peak = rng.Uniform(3.2, 5.2) * scale;
  const double bucket_top = rng.Uniform(0.6, 2.2);
  Prim boom;
  boom.type = Prim::Type::kProfile;
  boom.cx = 0.0;
  boom.cy = -0.25 * scale;
  boom.hw = 0.35 * scale;
  boom.num_knots = 4;
  const double root = 1.1 * scale;
  boom.ku = {static_cast<float>(root), static_cast<float>(root + 0.15 * reach),
             static_cast<float>(root + 0.5 * reach), static_cast<float>(root + reach)};
  boom.kz = {static_cast<float>(house_top - 0.4), static_cast<float>(peak * 0.8),
             static_cast<float>(peak), static_cast<float>(bucket_top + 0.3)};
  boom.rgb = body;
  s.prims.push_back(house_prim(boom));
  s.prims.push_back(
      house_prim(Box(root + reach + 0.3, -0.25 * scale, 0.5, 0.55 * scale, bucket_top, kDarkGrey)));
  return s;
}

Shape MakeDumpTruck(Rng& rng) {
  Shape s;
  s.object_class = ObjectClass::kDumpTruck;
  s.kind = "dump_truck";
  const double len = rng.Uniform(7.0, 8.0), w = rng.Uniform(2.4, 2.5);
  const Rgb cab = Jitter(rng, rng.Bernoulli(0.6) ? kWhite : Rgb{40, 90, 160}, 10);
  const Rgb bed = Jitter(rng, Rgb{150, 150, 145}, 15);
  const double cab_top = rng.Uniform(2.9, 3.1), rim = rng.Uniform(2.5, 2.7);
  s.prims.push_back(BoxSpan(len / 2 - 1.7, len / 2, -w / 2, w / 2, cab_top, cab));
  // Side mirrors.
  s.prims.push_back(
      BoxSpan(len / 2 - 0.6, len / 2 - 0.35, -w / 2 - 0.3, w / 2 + 0.3, 2.1, kDarkGrey));
  s.prims.push_back(
      BoxSpan(len / 2 - 1.95, len / 2 - 1.7, -w / 2 + 0.2, w / 2 - 0.2, 1.3, kDarkGrey));
  const double bed_u0 = -len / 2, bed_u1 = len / 2 - 1.95;
  constexpr double kWall = 0.12;
  // Bed: floor plus four thin walls up to the rim (an empty bed is a tray).
  s.prims.push_back(BoxSpan(bed_u0, bed_u1, -w / 2, w / 2, 1.5, bed));
  s.prims.push_back(BoxSpan(bed_u0, bed_u1, w / 2 - kWall, w / 2, rim, bed));
  s.prims.push_back(BoxSpan(bed_u0, bed_u1, -w / 2, -w / 2 + kWall, rim, bed));
  s.prims.push_back(BoxSpan(bed_u0, bed_u0 + kWall, -w / 2, w / 2, rim, bed));
  s.prims.push_back(BoxSpan(bed_u1 - kWall, bed_u1, -w / 2, w / 2, rim + 0.2, bed));
  if (rng.Bernoulli(0.45)) {
    s.kind = "dump_truck_loaded";
    const double top = rim + rng.Uniform(0.25, 0.6);
    s.prims.push_back(Dome(0.5 * (bed_u0 + bed_u1), 0.0, 0.5 * (bed_u1 - bed_u0) - kWall,
                           w / 2 - kWall, top, rim - 0.5, Jitter(rng, kSoil, 12)));
  }
  return s;
}

Shape MakeConstructionVehicle(Rng& rng) {
  Shape s;
  s.object_class = ObjectClass::kConstructionVehicle;
  const Rgb body = Jitter(rng, kYellow, 15);
  const int which = rng.Int(0, 2);
  if (which == 0) {
    s.kind = "bulldozer";
    const double len = rng.Uniform(4.8, 5.8), w = rng.Uniform(2.6, 3.1);
    const double tl = len - 1.0;
    s.prims.push_back(BoxSpan(-len / 2, -len / 2 + tl, w / 2 - 0.6, w / 2, 0.85, kDarkGrey));
    s.prims.push_back(BoxSpan(-len / 2, -len / 2 + tl, -w / 2, -w / 2 + 0.6, 0.85, kDarkGrey));
    s.prims.push_back(
        BoxSpan(-len / 2 + 0.2, -len / 2 + tl - 0.2, -w / 2 + 0.6, w / 2 - 0.6, 1.9, body));
    s.prims.push_back(
        BoxSpan(-len / 2 + 0.4, -len / 2 + 1.9, -0.9, 0.9, rng.Uniform(2.95, 3.2), kGlass));
    s.prims.push_back(
        BoxSpan(len / 2 - 0.45, len / 2, -w / 2 - 0.15, w / 2 + 0.15, rng.Uniform(1.0, 1.3), body));
  } else if (which == 1) {
    s.kind = "roller";
    const double len = rng.Uniform(5.4, 6.0), w = rng.Uniform(2.1, 2.3);
    s.prims.push_back(Cylinder(len / 2 - 0.8, 0.0, w / 2, 0.75, 0.0, kDarkGrey, kPi / 2));
    s.prims.push_back(
        BoxSpan(len / 2 - 1.6, len / 2 - 0.2, -w / 2 - 0.05, w / 2 + 0.05, 1.1, body));
    s.prims.push_back(BoxSpan(-len / 2, len / 2 - 1.7, -w / 2, w / 2, 1.7, body));
    s.prims.push_back(
        BoxSpan(-len / 2 + 0.5, -len / 2 + 1.9, -0.9, 0.9, rng.Uniform(2.9, 3.1), kGlass));
  } else {
    s.kind = "wheel_loader";
    const double len = rng.Uniform(6.5, 7.5), w = rng.Uniform(2.5, 2.7);
    const double bucket = rng.Uniform(0.9, 2.8);
    s.prims.push_back(
        BoxSpan(len / 2 - 0.9, len / 2, -w / 2 - 0.1, w / 2 + 0.1, bucket, kDarkGrey));
    s.prims.push_back(
        BoxSpan(len / 2 - 2.6, len / 2 - 0.9, -0.9, 0.9, std::max(1.5, bucket - 0.2), body));
    s.prims.push_back(BoxSpan(-0.2, len / 2 - 0.9, -1.0, 1.0, 1.4, body));
    s.prims.push_back(BoxSpan(-len / 2, 0.0, -w / 2, w / 2, rng.Uniform(2.0, 2.3), body));
    s.prims.push_back(BoxSpan(-1.3, 0.2, -0.85, 0.85, rng.Uniform(3.2, 3.4), kGlass));
  }
  return s;
}

Shape MakePersonalVehicle(Rng& rng) {
  Shape s;
  s.object_class = ObjectClass::kPersonalVehicle;
  static constexpr std::array<Rgb, 6> kPaint = {Rgb{240, 240, 240}, Rgb{190, 192, 196},
                                                Rgb{25, 25, 30},    Rgb{40, 70, 150},
                                                Rgb{170, 30, 35},   Rgb{120, 120, 110}};
  const Rgb paint = Jitter(rng, kPaint[rng.Int(0, 5)], 8);
  const int which = rng.Weighted(std::array<double, 3>{0.55, 0.2, 0.25});
  if (which == 0) {
    s.kind = "car";
    const double len = rng.Uniform(4.2, 4.8), w = rng.Uniform(1.7, 1.8);
    s.prims.push_back(BoxSpan(-len / 2, len / 2, -w / 2, w / 2, rng.Uniform(0.75, 0.85), paint));
    s.prims.push_back(BoxSpan(-len / 2 + 0.5, len / 2 - 1.3, -w / 2 + 0.1, w / 2 - 0.1,
                              rng.Uniform(1.42, 1.55), paint));
    s.prims.push_back(
        BoxSpan(len / 2 - 1.6, len / 2 - 1.45, -w / 2 - 0.18, w / 2 + 0.18, 1.0, paint));
  } else if (which == 1) {
    s.kind = "van";
    const double len = rng.Uniform(4.6, 4.9), w = rng.Uniform(1.7, 1.88);
    s.prims.push_back(
        BoxSpan(-len / 2, len / 2 - 0.5, -w / 2, w / 2, rng.Uniform(1.9, 2.1), paint));
    s.prims.push_back(BoxSpan(len / 2 - 0.5, len / 2, -w / 2, w / 2, 1.05, paint));
    s.prims.push_back(
        BoxSpan(len / 2 - 0.75, len / 2 - 0.6, -w / 2 - 0.18, w / 2 + 0.18, 1.2, paint));
  } else {
    s.kind = "kei_truck";
    const double len = 3.39, w = 1.47;
    s.prims.push_back(
        BoxSpan(len / 2 - 1.0, len / 2, -w / 2, w / 2, rng.Uniform(1.75, 1.82), paint));
    s.prims.push_back(BoxSpan(-len / 2, len / 2 - 1.05, -w / 2, w / 2, 0.95, paint));
    if (rng.Bernoulli(0.4)) {
      s.prims.push_back(BoxSpan(-len / 2 + 0.3, len / 2 - 1.3, -w / 2 + 0.15, w / 2 - 0.15,
                                rng.Uniform(1.2, 1.6), Jitter(rng, Rgb{150, 120, 80}, 20)));
    }
  }
  return s;
}

Shape MakeMaterial(Rng& rng) {
  Shape s;
  s.object_class = ObjectClass::kConstructionMaterial;
  const int which = rng.Weighted(std::array<double, 6>{0.2, 0.25, 0.15, 0.15, 0.15, 0.1});
  const Rgb wood = Jitter(rng, Rgb{190, 150, 100}, 15);
  switch (which) {
    case 0: {
      s.kind = "pallet_stack";
      const double top = 0.55 * rng.Int(1, 4);
      s.prims.push_back(Box(0, 0, 0.55, 0.55, top, wood));
      break;
    }
    case 1: {
      s.kind = "pallet_row";
      const int n = rng.Int(3, 7);
      const double pitch = 1.1 + rng.Uniform(0.05, 0.2);
      for (int i = 0; i < n; ++i) {
        s.prims.push_back(Box((i - 0.5 * (n - 1)) * pitch, 0, 0.55, 0.55, 0.55 * rng.Int(1, 3),
                              Jitter(rng, wood, 10)));
      }
      break;
    }
    case 2: {
      s.kind = "pipes";
      const double r = rng.Uniform(0.3, 0.5), len = rng.Uniform(4.0, 6.0);
      const int n = rng.Int(2, 5);
      const Rgb col = Jitter(rng, rng.Bernoulli(0.5) ? Rgb{120, 125, 135} : Rgb{60, 110, 170}, 10);
      for (int i = 0; i < n; ++i)
        s.prims.push_back(Cylinder(0, (i - 0.5 * (n - 1)) * 2 * r, len / 2, r, 0.0, col));
      if (n >= 3 && rng.Bernoulli(0.5)) {
        for (int i = 0; i + 1 < n; ++i)
          s.prims.push_back(Cylinder(0, (i + 0.5 - 0.5 * (n - 1)) * 2 * r, len / 2, r,
                                     r * (std::sqrt(3.0) - 1.0), col));
      }
      break;
    }
    case 3: {
      s.kind = "rebar";
      const double len = rng.Uniform(6.0, 10.0), w = rng.Uniform(0.8, 1.6);
      s.prims.push_back(
          Box(0, 0, len / 2, w / 2, rng.Uniform(0.55, 0.9), Jitter(rng, Rgb{140, 75, 45}, 12)));
      break;
    }
    case 4: {
      s.kind = "plates";
      const double len = rng.Bernoulli(0.5) ? 3.0 : 6.0;
      s.prims.push_back(
          Box(0, 0, len / 2, 0.75, rng.Uniform(0.55, 1.0), Jitter(rng, Rgb{80, 80, 85}, 8)));
      break;
    }
    default: {
      s.kind = "container";
      static constexpr std::array<Rgb, 3> kCol = {Rgb{40, 80, 150}, Rgb{40, 120, 70},
                                                  Rgb{160, 50, 40}};
      s.prims.push_back(Box(0, 0, 3.03, 1.22, 2.59, Jitter(rng, kCol[rng.Int(0, 2)], 10)));
      break;
    }
  }
  return s;
}

Shape MakeSedimentCone(Rng& rng, double max_height) {
  Shape s;
  s.object_class = ObjectClass::kSediment;
  s.kind = "sediment_cone";
  Prim p;
  p.type = Prim::Type::kCone;
  p.z0 = static_cast<float>(rng.Uniform(1.0, std::max(1.1, max_height)));
  p.z1 = static_cast<float>(std::tan(rng.Uniform(25.0, 34.0) * kPi / 180.0));
  p.rgb = Jitter(rng, kSoil, 15);
  s.prims.push_back(p);
  return s;
}

Shape MakeSedimentRidge(Rng& rng, double max_height, double max_half_length) {
  Shape s;
  s.object_class = ObjectClass::kSediment;
  s.kind = "sediment_ridge";
  Prim p;
  p.type = Prim::Type::kRidge;
  p.hl = rng.Uniform(std::min(2.0, 0.5 * max_half_length), std::max(1.0, max_half_length));
  p.z0 = static_cast<float>(rng.Uniform(1.0, std::max(1.1, std::min(max_height, 2.5))));
  p.z1 = static_cast<float>(std::tan(rng.Uniform(25.0, 34.0) * kPi / 180.0));
  p.rgb = Jitter(rng, kSoil, 15);
  s.prims.push_back(p);
  return s;
}

Shape MakePerson(Rng& rng) {
  Shape s;
  s.kind = "person";
  s.prims.push_back(Dome(0, 0, 0.28, 0.22, rng.Uniform(1.6, 1.85), 1.2, Rgb{250, 120, 20}));
  return s;
}

Shape MakeToilet(Rng& rng) {
  Shape s;
  s.kind = "toilet";
  s.prims.push_back(Box(0, 0, 0.5, 0.45, rng.Uniform(2.3, 2.5), Jitter(rng, Rgb{60, 140, 90}, 10)));
  return s;
}

Shape MakePole(Rng& rng) {
  Shape s;
  s.kind = "pole";
  s.prims.push_back(Box(0, 0, 0.18, 0.18, rng.Uniform(5.0, 9.0), Rgb{150, 150, 150}));
  return s;
}

Shape MakeFence(Rng& rng, double length) {
  Shape s;
  s.kind = "fence";
  s.prims.push_back(Box(0, 0, length / 2, 0.15, rng.Uniform(1.8, 2.0), Rgb{235, 235, 235}));
  return s;
}

Shape MakeBush(Rng& rng) {
  Shape s;
  s.kind = "bush";
  const double r = rng.Uniform(0.5, 1.5);
  s.prims.push_back(Dome(0, 0, r, r * rng.Uniform(0.7, 1.0), rng.Uniform(0.4, 2.0), 0.0,
                         Jitter(rng, Rgb{60, 110, 45}, 15)));
  return s;
}

Shape MakeSpike(Rng& rng) {
  Shape s;
  s.kind = "spike";
  s.prims.push_back(Box(0, 0, 0.06, 0.06, rng.Uniform(0.8, 6.0), kSoil));
  return s;
}

Shape MakeSiteOffice(Rng& rng) {
  Shape s;
  s.kind = "site_office";
  s.prims.push_back(Box(0, 0, 2.7, 1.15, rng.Bernoulli(0.3) ? 5.3 : 2.7, Rgb{225, 228, 232}));
  return s;
}

Shape MakeOfClass(ObjectClass c, Rng& rng) {
  switch (c) {
    case ObjectClass::kSediment:
      return rng.Bernoulli(0.6) ? MakeSedimentCone(rng, 3.0) : MakeSedimentRidge(rng, 2.5);
    case ObjectClass::kBackhoe:
      return MakeBackhoe(rng);
    case ObjectClass::kDumpTruck:
      return MakeDumpTruck(rng);
    case ObjectClass::kConstructionVehicle:
      return MakeConstructionVehicle(rng);
    case ObjectClass::kPersonalVehicle:
      return MakePersonalVehicle(rng);
    case ObjectClass::kConstructionMaterial:
      return MakeMaterial(rng);
    case ObjectClass::kNoise:
      break;
  }
  switch (rng.Int(0, 3)) {
    case 0:
      return MakePerson(rng);
    case 1:
      return MakeBush(rng);
    case 2:
      return MakeSpike(rng);
    default:
      return MakeToilet(rng);
  }
}

}  // namespace digmap::sim
