// Object families: kinds, dimension ranges (spec sheets), construction styles and poses.
#include "core/sim/objects.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_format.h"
#include "core/sim/rng.h"
#include "core/sim/shapes.h"
#include "core/sim/site_simulator.h"

namespace digmap::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
using Rgb = std::array<std::uint8_t, 3>;

constexpr Rgb kDark{55, 55, 58};
constexpr Rgb kSteel{120, 122, 126};
constexpr Rgb kGlass{40, 60, 80};
constexpr Rgb kSoilRgb{125, 100, 72};

// How a family builds bodies: sharp-edged boxes (1), rounded bodies (2), faceted, battered
// bodies (3). Drawn per object from the family's ranges.
struct Style {
  int family = 1;
  double chamfer = 0.0;  // [m] top edge bevel
  double batter = 0.0;   // wall run per metre of rise
  double corner = 0.0;   // [m] plan-view corner radius
  bool round_cab = false;
  double scale = 1.0;  // dimension jitter of this object
};

Style DrawStyle(int family, Rng& rng) {
  Style s;
  s.family = family;
  switch (family) {
    case 1:
      s.chamfer = rng.Uniform(0.0, 0.04);
      s.batter = rng.Uniform(0.0, 0.02);
      s.corner = rng.Uniform(0.0, 0.05);
      break;
    case 2:
      s.batter = rng.Uniform(0.0, 0.04);
      s.corner = rng.Uniform(0.15, 0.5);
      s.round_cab = rng.Bernoulli(0.75);
      break;
    default:
      s.chamfer = rng.Uniform(0.08, 0.3);
      s.batter = rng.Uniform(0.04, 0.18);
      break;
  }
  s.scale = rng.Uniform(0.94, 1.06);
  return s;
}

Rgb Jitter(Rng& rng, Rgb c, int amount) {
  Rgb out;
  const int d = rng.Int(-amount, amount);
  for (int i = 0; i < 3; ++i) out[i] = static_cast<std::uint8_t>(std::clamp(c[i] + d, 0, 255));
  return out;
}

Rgb MachinePaint(Rng& rng, int family) {
  static constexpr Rgb kF1[] = {{235, 120, 20}, {230, 180, 30}, {240, 240, 235}, {60, 120, 190}};
  static constexpr Rgb kF2[] = {{235, 185, 25}, {240, 200, 40}, {220, 110, 30}};
  static constexpr Rgb kF3[] = {{80, 140, 70}, {230, 180, 30}, {200, 60, 40}, {235, 235, 230}};
  switch (family) {
    case 1:
      return Jitter(rng, kF1[rng.Int(0, 3)], 12);
    case 2:
      return Jitter(rng, kF2[rng.Int(0, 2)], 12);
    default:
      return Jitter(rng, kF3[rng.Int(0, 3)], 12);
  }
}

// Moves a solid by a rotation `yaw` about the object origin, then (ox, oy).
void Transform(Solid* s, double ox, double oy, double yaw) {
  const double c = std::cos(yaw), sn = std::sin(yaw);
  if (s->type == Solid::Type::kCapsule) {
    for (auto* p : {&s->p0, &s->p1}) {
      const double x = (*p)[0], y = (*p)[1];
      (*p)[0] = ox + x * c - y * sn;
      (*p)[1] = oy + x * sn + y * c;
    }
    return;
  }
  const double x = s->cx, y = s->cy;
  s->cx = ox + x * c - y * sn;
  s->cy = oy + x * sn + y * c;
  const double cs = s->cs * c - s->sn * sn, ss = s->sn * c + s->cs * sn;
  s->cs = cs;
  s->sn = ss;
}

// Builds one model: solids with the object's style.
class Builder {
 public:
  Builder(int family, const KindSpec& kind, std::uint64_t seed, const PoseHint& hint)
      : rng_(seed, {0x4D4F44454Cull}), hint_(hint) {
    st_ = DrawStyle(family, rng_);
    m_.object_class = kind.object_class;
    m_.kind = kind.name;
  }
  Rng& rng() { return rng_; }
  const Style& st() const { return st_; }
  const PoseHint& hint() const { return hint_; }
  int family() const { return st_.family; }
  double U(double lo, double hi) { return rng_.Uniform(lo, hi); }
  bool B(double p) { return rng_.Bernoulli(p); }
  double S(double x) const { return x * st_.scale; }  // a jittered dimension

  // A body block in the family's style, spanning [u0, u1] x [v0, v1] from zb to zt.
  Solid& Body(double u0, double u1, double v0, double v1, double zb, double zt, Rgb rgb) {
    Solid s = BlockSpan(u0, u1, v0, v1, zb, zt);
    ApplyStyle(&s, zt - zb);
    s.rgb = rgb;
    m_.solids.push_back(s);
    return m_.solids.back();
  }
  // A cab: a superellipsoid in the rounded style, else a body with a bevelled windscreen.
  Solid& Cab(double u0, double u1, double v0, double v1, double zb, double zt, Rgb rgb) {
    if (st_.round_cab) {
      Solid s = BlobSolid(0.5 * (u0 + u1), 0.5 * (v0 + v1), 0.5 * (u1 - u0), 0.5 * (v1 - v0), zb,
                          zt - zb, rng_.Uniform(3.5, 6.0), rng_.Uniform(3.0, 5.0));
      s.rgb = rgb;
      m_.solids.push_back(s);
      return m_.solids.back();
    }
    Solid& s = Body(u0, u1, v0, v1, zb, zt, rgb);
    s.chamfer = std::max(s.chamfer, std::min(0.25, 0.3 * (zt - zb)));
    return s;
  }
  Solid& Add(Solid s, Rgb rgb) {
    s.rgb = rgb;
    m_.solids.push_back(s);
    return m_.solids.back();
  }
  void Pose(const std::string& p) { m_.pose = p; }
  void Dropout(float d) { m_.dropout = d; }
  Model& model() { return m_; }
  Model Finish() {
    m_.FitFootprint();
    return std::move(m_);
  }

 private:
  void ApplyStyle(Solid* s, double height) const {
    const double half_min = std::min(s->hl, s->hw);
    s->corner = std::min(st_.corner, 0.45 * half_min);
    s->chamfer = std::min(st_.chamfer, std::min(0.3 * half_min, 0.4 * height));
    s->batter = height > 0.0 ? std::min(st_.batter, 0.25 * half_min / height) : 0.0;
  }

  Rng rng_;
  PoseHint hint_;
  Style st_;
  Model m_;
};

// Two-link inverse kinematics in a vertical plane (x forward, z up), elbow up: boom of
// length b from `foot`, arm of length a to the target (clamped to the reachable ring).
// Returns the boom tip and the (clamped) arm end.
void TwoLink(double fx, double fz, double b, double a, double tx, double tz, double* kx, double* kz,
             double* ex, double* ez) {
  double vx = tx - fx, vz = tz - fz;
  double d = std::hypot(vx, vz);
  const double dmin = std::abs(b - a) + 0.2, dmax = 0.97 * (a + b);
  const double phi = std::atan2(vz, vx);
  d = std::clamp(d, dmin, dmax);
  const double ca = std::clamp((b * b + d * d - a * a) / (2.0 * b * d), -1.0, 1.0);
  const double th = phi + std::acos(ca);
  *kx = fx + b * std::cos(th);
  *kz = fz + b * std::sin(th);
  *ex = fx + d * std::cos(phi);
  *ez = fz + d * std::sin(phi);
}

// ---------------------------------------------------------------------------------------------
// Hydraulic excavators (spec sheets: Kubota U15/U35, Cat 305/307/320/330/349, Komatsu
// PC128/PC200/PC300/PC450, Hitachi ZX135/ZX200, Cat M315 wheeled).
struct ExcSpec {
  const char* kind;
  double track_l, width, shoe, track_h;       // crawler length, overall width, shoe, height
  double house_w, house_front, tail, hood_h;  // house width, front / tail radius, hood top
  double cab_h, cab_l, boom, arm, bucket_w, boom_r;
  bool wheeled;
};
constexpr ExcSpec kExcavators[] = {
    {"excavator_mini_1.5t", 1.55, 1.0, 0.23, 0.36, 1.0, 0.55, 0.7, 1.25, 2.3, 0.85, 1.8, 1.0, 0.35,
     0.1, false},
    {"excavator_mini_3.5t", 2.1, 1.7, 0.3, 0.45, 1.55, 0.75, 0.85, 1.45, 2.5, 1.0, 2.6, 1.4, 0.55,
     0.13, false},
    {"excavator_mini_5t", 2.5, 1.96, 0.4, 0.5, 1.9, 0.9, 1.0, 1.6, 2.55, 1.1, 3.0, 1.6, 0.7, 0.15,
     false},
    {"excavator_7t", 2.8, 2.3, 0.45, 0.6, 2.3, 1.0, 1.25, 1.8, 2.7, 1.2, 3.7, 1.9, 0.8, 0.18,
     false},
    {"excavator_13t", 3.6, 2.49, 0.5, 0.75, 2.49, 1.2, 1.9, 2.0, 2.8, 1.5, 4.6, 2.5, 1.0, 0.24,
     false},
    {"excavator_20t", 4.45, 2.9, 0.7, 0.9, 2.75, 1.4, 2.8, 2.3, 3.0, 1.6, 5.7, 2.9, 1.1, 0.3,
     false},
    {"excavator_30t", 4.9, 3.2, 0.7, 1.0, 2.95, 1.6, 3.2, 2.5, 3.15, 1.7, 6.45, 3.2, 1.4, 0.36,
     false},
    {"excavator_45t", 5.4, 3.4, 0.75, 1.1, 3.2, 1.8, 3.6, 2.7, 3.4, 1.8, 7.0, 3.4, 1.6, 0.42,
     false},
    {"excavator_wheeled_15t", 4.3, 2.5, 0.55, 1.1, 2.5, 1.2, 2.0, 2.3, 3.1, 1.5, 4.6, 2.5, 1.0,
     0.26, true},
};

Model BuildExcavator(Builder& b, const ExcSpec& e) {
  const Rgb paint = MachinePaint(b.rng(), b.family());
  const double L = b.S(e.track_l), W = b.S(e.width), shoe = b.S(e.shoe), th = b.S(e.track_h);
  // Undercarriage along u.
  if (e.wheeled) {
    b.Body(-L / 2 + 0.3, L / 2 - 0.3, -W / 2 + 0.35, W / 2 - 0.35, 0.0, th, kDark);
    for (double u : {-L / 2 + 0.75, L / 2 - 0.75})
      for (double side : {-1.0, 1.0})
        b.Add(LyingCylinderSolid(u, side * (W / 2 - shoe / 2), shoe / 2, 0.55, 0.55, kPi / 2),
              kDark);
  } else {
    for (double side : {-1.0, 1.0}) {
      Solid& t = b.Body(-L / 2, L / 2, side > 0 ? W / 2 - shoe : -W / 2,
                        side > 0 ? W / 2 : -W / 2 + shoe, 0.0, th, kDark);
      t.chamfer = std::max(t.chamfer, 0.35 * th);  // rounded track ends
    }
    b.Body(-0.35 * L, 0.35 * L, -W / 2 + shoe, W / 2 - shoe, 0.0, th - 0.1, kDark);
  }
  std::string pose;
  const bool blade =
      e.wheeled ? b.B(0.5) : (e.track_l <= 3.6 ? b.B(b.family() == 2 ? 0.2 : 0.65) : false);
  if (blade) {
    const double bz = b.B(0.7) ? 0.0 : b.U(0.1, 0.4);
    b.Body(L / 2 + 0.05, L / 2 + 0.4, -W / 2, W / 2, bz, bz + b.S(0.35 + 0.1 * e.track_h), paint);
  }
  // Pose of the front.
  enum { kRest, kDig, kCarry, kReach, kRaised } mode;
  using W2 = PoseHint::Where;
  if (b.hint().where == W2::kParked) {
    mode = kRest;
  } else if (b.hint().where == W2::kPitRim && b.hint().pit_depth > 0.5) {
    mode = b.B(0.8) ? kReach : kDig;
  } else if (b.hint().where == W2::kInPit) {
    mode = b.B(0.7) ? kDig : kCarry;
  } else {
    mode = static_cast<decltype(mode)>(
        b.rng().Weighted(std::array<double, 5>{0.35, 0.3, 0.2, 0.0, 0.15}));
  }
  const double slew = mode == kRest                   ? (b.B(0.7) ? 0.0 : kPi) + b.U(-0.15, 0.15)
                      : b.hint().where == W2::kPitRim ? b.U(-0.4, 0.4)
                                                      : b.U(-kPi, kPi);
  const double cs = std::cos(slew), sn = std::sin(slew);
  const double hb = th + 0.1;  // house bottom
  const double hw = b.S(e.house_w) / 2, front = b.S(e.house_front), tail = b.S(e.tail);
  const double hood = b.S(e.hood_h), cab = b.S(e.cab_h), cab_l = b.S(e.cab_l);
  // House solids in the house frame, then slewed.
  const std::size_t first = b.model().solids.size();
  b.Body(-tail + 0.5, front, -hw, hw, hb, hood, paint);
  Solid& cw = b.Body(-tail, -tail + 0.9, -hw, hw, hb, hood + 0.05, paint);
  if (b.family() == 2) cw.corner = std::min(hw, 0.6);
  const double cab_w = std::min(1.0, 1.6 * hw);
  b.Cab(front - cab_l, front, hw - cab_w, hw, hood - 0.2, cab, kGlass);
  for (std::size_t i = first; i < b.model().solids.size(); ++i)
    Transform(&b.model().solids[i], 0.0, 0.0, slew);
  // Boom and arm (2-link), bucket.
  const double bl = b.S(e.boom), al = b.S(e.arm), reach = bl + al;
  const double fx = front - 0.15, fz = hood - 0.15, fy = -0.15 * hw;
  double kx, kz, ex, ez;
  const char* what = "rest";
  switch (mode) {
    case kRest:
      TwoLink(fx, fz, bl, al, fx + b.U(0.45, 0.75) * reach, 0.35, &kx, &kz, &ex, &ez);
      break;
    case kDig:
      what = "dig";
      TwoLink(fx, fz, bl, al, fx + b.U(0.55, 0.9) * reach, b.U(-0.6, 0.5), &kx, &kz, &ex, &ez);
      break;
    case kCarry:
      what = "carry";
      TwoLink(fx, fz, bl, al, fx + b.U(0.35, 0.6) * reach, b.U(0.3, 0.65) * (hood + 0.5 * bl), &kx,
              &kz, &ex, &ez);
      break;
    case kReach:
      what = "reach_down";
      TwoLink(fx, fz, bl, al, fx + b.U(0.5, 0.85) * reach,
              -std::min(b.hint().pit_depth, 0.9 * reach) + b.U(0.2, 0.8), &kx, &kz, &ex, &ez);
      break;
    case kRaised: {
      what = "raised";
      const double tb = b.U(45.0, 62.0) * kDeg, ta = tb - b.U(70.0, 130.0) * kDeg;
      kx = fx + bl * std::cos(tb), kz = fz + bl * std::sin(tb);
      ex = kx + al * std::cos(ta), ez = kz + al * std::sin(ta);
      break;
    }
  }
  auto rot = [&](double x, double y, double z) {
    return std::array<double, 3>{x * cs - y * sn, x * sn + y * cs, z};
  };
  const double br = b.S(e.boom_r);
  b.Add(CapsuleSolid(rot(fx, fy, fz), rot(kx, fy, kz), br), paint);
  b.Add(CapsuleSolid(rot(kx, fy, kz), rot(ex, fy, ez), 0.75 * br), paint);
  const double bw = b.S(e.bucket_w), bd = 0.6 * std::sqrt(bw + 0.3);
  Solid bucket = BlockSolid(ex + 0.15, fy, bd / 2, bw / 2, ez - 0.55 * bd, ez + 0.25 * bd);
  Transform(&bucket, 0.0, 0.0, slew);
  b.Add(bucket, kDark);
  b.Pose(absl::StrFormat("slew=%.0f;front=%s;blade=%s", slew / kDeg, what, blade ? "yes" : "no"));
  return b.Finish();
}

// ---------------------------------------------------------------------------------------------
// Dump trucks. The bed state: empty, heaped load, partly loaded, raised (tipping).
struct BedState {
  double load = std::numeric_limits<double>::quiet_NaN();
  double raise = 0.0;
  const char* name = "empty";
};

BedState DrawBed(Builder& b, double heap_lo, double heap_hi) {
  BedState s;
  using W = PoseHint::Where;
  double p_raise = 0.15;
  if (b.hint().where == W::kQueued || b.hint().where == W::kParked) p_raise = 0.0;
  if (b.hint().where == W::kDumping) p_raise = 1.0;
  if (b.B(p_raise)) {
    s.raise = b.U(25.0, 52.0) * kDeg;
    s.name = "raised";
    return s;
  }
  const int which = b.rng().Weighted(std::array<double, 3>{0.45, 0.4, 0.15});
  if (which == 1) {
    s.load = b.U(heap_lo, heap_hi);
    s.name = "heaped";
  } else if (which == 2) {
    s.load = -b.U(0.1, 0.35);
    s.name = "part_loaded";
  }
  return s;
}

Solid& AddTipper(Builder& b, double u_rear, double len, double width, double bottom, double wall,
                 double head, bool tailgate, double canopy, const BedState& bed, Rgb rgb) {
  Solid t = TipperSolid(u_rear + len / 2, 0.0, len / 2, width / 2, bottom);
  t.floor = 0.15;
  t.wall = wall;
  t.thick = b.family() == 3 ? 0.15 : 0.1;
  t.head = head;
  t.tailgate = tailgate;
  t.canopy = canopy;
  t.load = bed.load;
  t.raise = bed.raise;
  return b.Add(t, rgb);
}

// Road tippers: Japanese 2 t (Isuzu Elf), 4 t (Hino Ranger), 10 t (Hino Profia FS), EU 3-axle
// 26 t (MAN TGS) with high sides.
struct TipperSpec {
  const char* kind;
  double len, width, cab_l, cab_h, chassis_h, bed_l, bed_w, wall, head;
};
constexpr TipperSpec kTippers[] = {
    {"tipper_2t", 4.7, 1.7, 1.6, 2.0, 0.85, 3.0, 1.6, 0.35, 0.15},
    {"tipper_4t", 6.4, 2.2, 1.75, 2.55, 1.0, 3.4, 2.06, 0.45, 0.2},
    {"tipper_10t", 7.7, 2.49, 2.0, 3.05, 1.25, 5.1, 2.3, 0.55, 0.3},
    {"tipper_3axle", 8.2, 2.55, 2.2, 3.25, 1.3, 5.4, 2.4, 1.1, 0.25},
};

Model BuildRoadTipper(Builder& b, const TipperSpec& t) {
  const double L = b.S(t.len), W = std::min(2.55, b.S(t.width));
  const Rgb cab_rgb = Jitter(b.rng(), b.B(0.6) ? Rgb{240, 240, 235} : Rgb{40, 110, 70}, 10);
  const double cab_u0 = L / 2 - b.S(t.cab_l);
  b.Cab(cab_u0, L / 2, -W / 2, W / 2, 0.0, b.S(t.cab_h), cab_rgb);
  b.Body(L / 2 - 0.25, L / 2 + 0.05, -W / 2, W / 2, 0.3, 0.75, kDark);  // bumper
  for (double side : {-1.0, 1.0})                                       // mirrors
    b.Body(L / 2 - 0.45, L / 2 - 0.3, side * W / 2, side * (W / 2 + 0.25), 1.6, 1.85, kDark);
  const double bed_l = std::min(b.S(t.bed_l), cab_u0 + L / 2 - 0.25);
  const double u_rear = -L / 2 + 0.1;
  b.Body(u_rear, cab_u0, -0.45, 0.45, 0.3, b.S(t.chassis_h), kDark);  // frame
  const BedState bed = DrawBed(b, 0.15, std::min(0.8, 0.35 + t.wall));
  AddTipper(b, u_rear, bed_l, std::min(W, b.S(t.bed_w)), b.S(t.chassis_h), b.S(t.wall), b.S(t.head),
            true, 0.0, bed, Jitter(b.rng(), kSteel, 15));
  if (b.B(0.12)) b.Dropout(static_cast<float>(b.U(0.2, 0.6)));
  b.Pose(absl::StrFormat("bed=%s;raise=%.0f", bed.name, bed.raise / kDeg));
  return b.Finish();
}

// Rigid off-highway haulers, 15-40 t payload (Komatsu HD325, Cat 770/772 scaled down).
Model BuildRigidHauler(Builder& b) {
  const double p = b.U(15.0, 40.0);
  const double L = 6.5 + 0.07 * p, W = 3.0 + 0.035 * p, H = 3.2 + 0.025 * p;
  const double wheel_r = 0.7 + 0.012 * p;
  const Rgb paint = MachinePaint(b.rng(), b.family());
  const double deck_u = L / 2 - 2.1;
  b.Body(deck_u, L / 2, -W / 2 + 0.5, W / 2 - 0.5, 0.4, H - 1.3, paint);  // engine, radiator
  b.Cab(deck_u + 0.2, L / 2 - 0.6, W / 2 - 1.4, W / 2 - 0.25, H - 1.3, H - 0.45, kGlass);
  for (double side : {-1.0, 1.0})
    b.Add(LyingCylinderSolid(L / 2 - 1.1, side * (W / 2 - 0.4), 0.4, wheel_r, wheel_r, kPi / 2),
          kDark);
  const double bottom = 1.2 + 0.015 * p;
  const double body_l = deck_u + L / 2 - 0.1;
  const BedState bed = DrawBed(b, 0.3, 1.0);
  AddTipper(b, -L / 2, body_l, W, bottom, H - 0.35 - bottom - 0.4, 0.4, false, L / 2 - deck_u - 0.2,
            bed, paint);
  b.Pose(absl::StrFormat("payload=%.0ft;bed=%s;raise=%.0f", p, bed.name, bed.raise / kDeg));
  return b.Finish();
}

// Articulated haulers (Volvo A25-A40, Bell B30): tractor unit and a trailer with the body.
Model BuildArticulated(Builder& b) {
  const double L = b.U(9.9, 11.5), W = b.U(2.9, 3.4), H = b.U(3.4, 3.75);
  const Rgb paint = MachinePaint(b.rng(), b.family());
  const double hitch = L / 2 - b.U(3.6, 4.1);
  const double art = b.B(0.5) ? b.U(-0.55, 0.55) : b.U(-0.05, 0.05);
  const std::size_t first = b.model().solids.size();
  const double fl = L / 2 - hitch;  // front unit length, from the hitch (origin) forward
  b.Body(0.4, fl, -W / 2 + 0.45, W / 2 - 0.45, 0.5, H - 1.0, paint);  // engine hood
  b.Cab(0.5, 0.5 + 1.8, -1.0, 1.0, 1.4, H, kGlass);
  for (double side : {-1.0, 1.0})
    b.Add(LyingCylinderSolid(fl - 1.3, side * (W / 2 - 0.35), 0.35, 0.8, 0.8, kPi / 2), kDark);
  for (std::size_t i = first; i < b.model().solids.size(); ++i)
    Transform(&b.model().solids[i], hitch, 0.0, art);
  for (double u : {-L / 2 + 0.9, -L / 2 + 2.6})
    for (double side : {-1.0, 1.0})
      b.Add(LyingCylinderSolid(u, side * (W / 2 - 0.35), 0.35, 0.8, 0.8, kPi / 2), kDark);
  const BedState bed = DrawBed(b, 0.3, 0.9);
  const double bottom = b.U(1.5, 1.75);
  AddTipper(b, -L / 2 + 0.1, hitch + L / 2 - 0.6, W - 0.1, bottom, b.U(3.0, 3.4) - bottom, 0.3,
            b.B(0.3), 0.4, bed, paint);
  b.Pose(absl::StrFormat("articulation=%.0f;bed=%s;raise=%.0f", art / kDeg, bed.name,
                         bed.raise / kDeg));
  return b.Finish();
}

// Crawler carriers, 3-11 t (Morooka MST-800/1500/2200, Yanmar C30R with a rotating upper).
Model BuildCrawlerCarrier(Builder& b) {
  const double f = b.U(0.0, 1.0);
  const double L = 4.0 + 2.9 * f, W = 2.0 + 1.0 * f, H = 2.5 + 0.7 * f, th = 0.6 + 0.2 * f;
  const Rgb paint = MachinePaint(b.rng(), b.family());
  for (double side : {-1.0, 1.0}) {
    Solid& t = b.Body(-L / 2, L / 2, side > 0 ? W / 2 - 0.5 - 0.2 * f : -W / 2,
                      side > 0 ? W / 2 : -W / 2 + 0.5 + 0.2 * f, 0.0, th, kDark);
    t.chamfer = std::max(t.chamfer, 0.3 * th);
  }
  const double slew = b.B(0.3) ? b.U(-kPi, kPi) : 0.0;
  const std::size_t first = b.model().solids.size();
  b.Body(-L / 2 + 0.1, L / 2, -W / 2, W / 2, th, th + 0.25, kDark);  // deck
  b.Cab(L / 2 - 1.5, L / 2, W / 2 - 1.15, W / 2, th + 0.2, H, kGlass);
  b.Body(L / 2 - 1.4, L / 2, -W / 2 + 0.1, W / 2 - 1.2, th + 0.2, H - 0.7, paint);
  const BedState bed = DrawBed(b, 0.15, 0.6);
  AddTipper(b, -L / 2, L - 1.7, W, th + 0.25, 0.5 + 0.2 * f, 0.15, true, 0.0, bed, paint);
  for (std::size_t i = first; i < b.model().solids.size(); ++i)
    Transform(&b.model().solids[i], 0.0, 0.0, slew);
  b.Pose(absl::StrFormat("payload=%.0ft;slew=%.0f;bed=%s;raise=%.0f", 3.0 + 8.0 * f, slew / kDeg,
                         bed.name, bed.raise / kDeg));
  return b.Finish();
}

// ---------------------------------------------------------------------------------------------
// Construction vehicles.

// Bulldozers: small (Cat D3, Komatsu D31), medium (D6, D65), large (D8, D9, D155).
Model BuildDozer(Builder& b, int size) {
  static constexpr double kL[3][2] = {{3.6, 4.0}, {4.2, 4.6}, {5.0, 5.5}};   // without blade
  static constexpr double kW[3][2] = {{2.2, 2.4}, {2.5, 2.8}, {2.9, 3.3}};   // tracks
  static constexpr double kBw[3][2] = {{2.6, 3.0}, {3.2, 3.9}, {4.0, 4.7}};  // blade width
  static constexpr double kH[3][2] = {{2.75, 2.95}, {3.05, 3.3}, {3.45, 3.9}};
  const double L = b.U(kL[size][0], kL[size][1]), W = b.U(kW[size][0], kW[size][1]);
  const double bw = b.U(kBw[size][0], kBw[size][1]), H = b.U(kH[size][0], kH[size][1]);
  const double th = 0.75 + 0.12 * size, shoe = 0.5 + 0.1 * size;
  const Rgb paint = MachinePaint(b.rng(), b.family());
  for (double side : {-1.0, 1.0}) {
    Solid& t = b.Body(-L / 2, L / 2 - 0.4, side > 0 ? W / 2 - shoe : -W / 2,
                      side > 0 ? W / 2 : -W / 2 + shoe, 0.0, th, kDark);
    t.chamfer = std::max(t.chamfer, 0.3 * th);
  }
  b.Body(-L / 2 + 0.3, L / 2 - 0.2, -W / 2 + shoe, W / 2 - shoe, 0.2, 0.55 * H + 0.3, paint);
  b.Cab(-L / 2 + 0.3, -L / 2 + 0.3 + 0.42 * L, -0.5 * W + shoe * 0.6, 0.5 * W - shoe * 0.6,
        0.55 * H, H, kGlass);
  const double blade_up = b.B(0.6) ? 0.0 : b.U(0.2, 0.8);
  const double blade_h = 0.95 + 0.35 * size + b.U(-0.05, 0.1);
  b.Body(L / 2 + 0.3, L / 2 + 0.85, -bw / 2, bw / 2, blade_up, blade_up + blade_h, paint);
  for (double side : {-1.0, 1.0})  // push arms
    b.Body(L / 2 - 0.6, L / 2 + 0.35, side * (W / 2 - shoe / 2) - 0.15,
           side * (W / 2 - shoe / 2) + 0.15, 0.3, 0.3 + 0.5 * (blade_up + blade_h), paint);
  const bool ripper = size > 0 && b.B(0.5);
  if (ripper) b.Body(-L / 2 - 0.9, -L / 2 - 0.1, -0.5, 0.5, 0.0, b.U(1.2, 1.9), kDark);
  b.Pose(absl::StrFormat("blade=%.1f;ripper=%s", blade_up, ripper ? "yes" : "no"));
  return b.Finish();
}

// Wheel loaders: small (Cat 906, Kubota R640), medium (Cat 950, Komatsu WA380), large (Cat 980).
Model BuildWheelLoader(Builder& b, int size) {
  static constexpr double kL[3][2] = {{4.9, 5.4}, {7.6, 8.3}, {9.0, 9.8}};
  static constexpr double kW[3][2] = {{1.8, 2.0}, {2.6, 2.9}, {3.1, 3.4}};
  static constexpr double kH[3][2] = {{2.45, 2.75}, {3.3, 3.5}, {3.55, 3.85}};
  const double L = b.U(kL[size][0], kL[size][1]), W = b.U(kW[size][0], kW[size][1]);
  const double H = b.U(kH[size][0], kH[size][1]);
  const double wheel_r = 0.45 + 0.27 * size, tire = 0.35 + 0.12 * size;
  const Rgb paint = MachinePaint(b.rng(), b.family());
  const double art = b.B(0.35) ? b.U(-0.6, 0.6) : 0.0;
  const double joint = -0.05 * L;
  // Rear frame: engine, counterweight, cab.
  b.Body(-L / 2, joint, -W / 2 + tire, W / 2 - tire, 0.4, 0.62 * H, paint);
  Solid& cw = b.Body(-L / 2 - 0.1, -L / 2 + 0.6, -W / 2 + tire, W / 2 - tire, 0.3, 0.55 * H, paint);
  if (b.family() == 2) cw.corner = 0.5 * (W / 2 - tire);
  b.Cab(joint - 0.3 * L * 0.5 - 0.6, joint - 0.1, -0.7 * W / 2, 0.7 * W / 2, 0.55 * H, H, kGlass);
  for (double u : {-L / 2 + 0.22 * L})
    for (double side : {-1.0, 1.0})
      b.Add(LyingCylinderSolid(u, side * (W / 2 - tire / 2), tire / 2, wheel_r, wheel_r, kPi / 2),
            kDark);
  // Front frame with lift arms and bucket, articulated.
  const std::size_t first = b.model().solids.size();
  const double front_len = L / 2 - joint;
  b.Body(0.0, 0.45 * front_len, -0.35 * W, 0.35 * W, 0.4, 0.4 * H, paint);
  for (double side : {-1.0, 1.0})
    b.Add(LyingCylinderSolid(0.33 * front_len, side * (W / 2 - tire / 2), tire / 2, wheel_r,
                             wheel_r, kPi / 2),
          kDark);
  const int bucket_mode = b.rng().Weighted(std::array<double, 3>{0.55, 0.3, 0.15});
  const double bucket_z = bucket_mode == 0   ? 0.0
                          : bucket_mode == 1 ? b.U(0.3, 1.0)
                                             : b.U(2.0, 2.8 + size);
  const double bd = 0.8 + 0.25 * size, bh = 0.7 + 0.25 * size;
  const double bu = front_len - bd;
  for (double side : {-1.0, 1.0})
    b.Add(CapsuleSolid({0.1 * front_len, side * 0.35 * W, 0.62 * H},
                       {bu + 0.1, side * 0.35 * W, bucket_z + 0.6 * bh}, 0.12 + 0.05 * size),
          paint);
  Solid& bucket =
      b.Body(bu, front_len, -W / 2 - 0.05, W / 2 + 0.05, bucket_z, bucket_z + bh, kDark);
  if (bucket_mode == 2) bucket.tilt_u = -0.6;  // tipped forward
  const bool loaded = bucket_mode == 1 && b.B(0.5);
  if (loaded)
    b.Add(BlobSolid(bu + bd / 2, 0.0, bd / 2, W / 2 - 0.1, bucket_z + bh - 0.1, b.U(0.2, 0.5)),
          Jitter(b.rng(), kSoilRgb, 12));
  for (std::size_t i = first; i < b.model().solids.size(); ++i)
    Transform(&b.model().solids[i], joint, 0.0, art);
  static constexpr const char* kModes[] = {"lowered", "carry", "raised"};
  b.Pose(absl::StrFormat("articulation=%.0f;bucket=%s%s", art / kDeg, kModes[bucket_mode],
                         loaded ? ";loaded" : ""));
  return b.Finish();
}

// Tandem rollers (Bomag BW120, BW161).
Model BuildTandemRoller(Builder& b) {
  const double f = b.U(0.0, 1.0);
  const double L = 2.4 + 2.2 * f, W = 1.3 + 0.6 * f, H = 2.5 + 0.5 * f;
  const double drum_r = 0.3 + 0.28 * f;
  const Rgb paint = MachinePaint(b.rng(), b.family());
  for (double u : {-L / 2 + drum_r, L / 2 - drum_r})
    b.Add(LyingCylinderSolid(u, 0.0, W / 2, drum_r, drum_r, kPi / 2), kDark);
  b.Body(-L / 2 + 0.3, L / 2 - 0.3, -W / 2 + 0.05, W / 2 - 0.05, 0.3, 1.35 + 0.4 * f, paint);
  const bool cab = f > 0.5 && b.B(0.5);
  Solid& roof = b.Body(-0.35 * L * 0.6, 0.35 * L * 0.6, -W / 2 + 0.1, W / 2 - 0.1, H - 0.15, H,
                       cab ? kGlass : paint);
  if (cab) roof.zb = 1.35 + 0.4 * f;
  b.Pose(cab ? "roof=cab" : "roof=rops");
  return b.Finish();
}

// Single-drum soil compactors, 10-14 t (Bomag BW211/213, Cat CS56).
Model BuildSoilCompactor(Builder& b) {
  const double L = b.U(5.7, 6.3), W = b.U(2.25, 2.4), H = b.U(2.85, 3.05);
  const double drum_r = b.U(0.72, 0.8);
  const Rgb paint = MachinePaint(b.rng(), b.family());
  b.Add(LyingCylinderSolid(L / 2 - drum_r, 0.0, W / 2 - 0.05, drum_r, drum_r, kPi / 2), kDark);
  b.Body(L / 2 - 2 * drum_r - 0.1, L / 2 + 0.05, -W / 2, W / 2, 0.9, 1.7, paint);  // drum frame
  const double art = b.B(0.3) ? b.U(-0.5, 0.5) : 0.0;
  const std::size_t first = b.model().solids.size();
  const double j = L / 2 - 2 * drum_r - 0.3;
  b.Body(-L / 2 - j, 0.0, -0.8, 0.8, 0.5, 2.0, paint);
  b.Cab(-1.8, -0.2, -0.8, 0.8, 1.9, H, kGlass);
  for (double side : {-1.0, 1.0})
    b.Add(LyingCylinderSolid(-L / 2 - j + 1.0, side * (W / 2 - 0.3), 0.3, 0.75, 0.75, kPi / 2),
          kDark);
  for (std::size_t i = first; i < b.model().solids.size(); ++i)
    Transform(&b.model().solids[i], j, 0.0, art);
  b.Pose(absl::StrFormat("articulation=%.0f", art / kDeg));
  return b.Finish();
}

// Motor graders (Cat 140, Komatsu GD655): long arched frame, moldboard, rear cab and engine.
Model BuildGrader(Builder& b) {
  const double L = b.U(8.5, 9.6), W = b.U(2.45, 2.7), H = b.U(3.25, 3.5);
  const Rgb paint = MachinePaint(b.rng(), b.family());
  for (double side : {-1.0, 1.0}) {
    b.Add(LyingCylinderSolid(L / 2 - 0.6, side * (W / 2 - 0.2), 0.22, 0.65, 0.65, kPi / 2), kDark);
    for (double u : {-L / 2 + 0.8, -L / 2 + 2.3})
      b.Add(LyingCylinderSolid(u, side * (W / 2 - 0.25), 0.25, 0.65, 0.65, kPi / 2), kDark);
  }
  b.Add(CapsuleSolid({L / 2 - 0.5, 0.0, 1.45}, {-L / 2 + 3.6, 0.0, 1.75}, 0.28), paint);
  b.Cab(-L / 2 + 2.6, -L / 2 + 4.2, -W / 2 + 0.35, W / 2 - 0.35, 1.4, H, kGlass);
  b.Body(-L / 2, -L / 2 + 2.6, -W / 2 + 0.3, W / 2 - 0.3, 0.6, b.U(2.2, 2.5), paint);
  const double blade_w = b.U(3.7, 4.3), blade_yaw = b.U(-0.8, 0.8);
  b.Add(BlockSolid(0.5, 0.0, 0.25, blade_w / 2, 0.0, b.U(0.6, 0.75), kPi / 2 + blade_yaw), paint);
  b.Pose(absl::StrFormat("moldboard=%.0f", blade_yaw / kDeg));
  return b.Finish();
}

// Rough-terrain cranes, 25-50 t (Tadano GR-250 / GR-500), boom folded over the front.
Model BuildRtCrane(Builder& b) {
  const double f = b.U(0.0, 1.0);
  const double L = 10.4 + 1.2 * f, W = 2.6 + 0.2 * f, H = b.U(3.35, 3.6);
  const Rgb paint = Jitter(b.rng(), b.B(0.6) ? Rgb{235, 235, 230} : Rgb{210, 60, 40}, 10);
  b.Body(-L / 2 + 0.8, L / 2 - 1.2, -W / 2, W / 2, 0.6, 1.6, paint);  // carrier
  for (double u : {-L / 2 + 2.3, L / 2 - 2.9})
    for (double side : {-1.0, 1.0})
      b.Add(LyingCylinderSolid(u, side * (W / 2 - 0.3), 0.3, 0.68, 0.68, kPi / 2), kDark);
  const double turn = -L / 2 + 2.6;
  b.Body(turn - 1.8, turn + 1.2, -W / 2 + 0.1, W / 2 - 0.1, 1.6, 2.5, paint);  // superstructure
  const double boom_w = 0.85 + 0.15 * f;
  const double z0 = 2.5, z1 = H - 0.5;
  const double blen = L / 2 + 0.3 - (turn - 0.5);
  Solid boom = BlockSolid(turn - 0.5 + blen / 2, -0.2, blen / 2, boom_w / 2, z0 - 0.3,
                          0.5 * (z0 + z1) + 0.45);
  boom.tilt_u = (z1 - z0) / blen;
  b.Add(boom, paint);
  b.Cab(turn + 0.2, turn + 1.9, W / 2 - 0.95, W / 2 - 0.05, 1.6, H - 0.35, kGlass);
  b.Body(L / 2 - 1.2, L / 2, -W / 2 + 0.2, W / 2 - 0.2, 0.5, 1.4, paint);  // front
  b.Pose("boom=folded");
  return b.Finish();
}

// Concrete mixer trucks, 4 t (2 m3) and 10 t (4.4 m3): inclined drum.
Model BuildMixer(Builder& b) {
  const bool big = b.B(0.6);
  const double L = big ? b.U(7.5, 8.0) : b.U(5.9, 6.3), W = big ? 2.49 : b.U(2.1, 2.25);
  const double H = big ? b.U(3.65, 3.8) : b.U(3.2, 3.35);
  const Rgb cab = Jitter(b.rng(), Rgb{235, 235, 230}, 10);
  b.Cab(L / 2 - 1.8, L / 2, -W / 2, W / 2, 0.0, big ? 2.95 : 2.5, cab);
  b.Body(-L / 2 + 0.2, L / 2 - 1.9, -0.5, 0.5, 0.3, 1.25, kDark);
  const double r = (H - 1.3) / 2.0 * 0.95;
  b.Add(CapsuleSolid({L / 2 - 2.3 - r * 0.4, 0.0, 1.3 + r - 0.35},
                     {-L / 2 + 0.9 + r * 0.5, 0.0, H - r}, r),
        Jitter(b.rng(), Rgb{200, 200, 195}, 15));
  b.Body(-L / 2, -L / 2 + 0.8, -0.4, 0.4, 1.2, H - 0.3, kSteel);  // hopper, chute
  b.Pose(big ? "drum=4.4m3" : "drum=2m3");
  return b.Finish();
}

// Cargo-crane trucks (4 t class with a knuckle / telescopic crane behind the cab).
Model BuildCraneTruck(Builder& b) {
  const double L = b.U(6.9, 8.5), W = b.U(2.2, 2.49), H = b.U(3.0, 3.3);
  const Rgb cab = Jitter(b.rng(), b.B(0.5) ? Rgb{240, 240, 235} : Rgb{60, 90, 160}, 10);
  b.Cab(L / 2 - 1.75, L / 2, -W / 2, W / 2, 0.0, b.U(2.5, 2.8), cab);
  const double col_u = L / 2 - 2.15;
  b.Add(UprightCylinderSolid(col_u, 0.0, 0.32, 0.0, H - 0.2), kSteel);
  b.Body(col_u + 0.3, col_u + 0.6, -0.35, 0.35, 0.8, H, kSteel);  // folded boom head
  Solid boom = BlockSolid(col_u - 2.0, -0.35, 2.0, 0.25, 1.8, H - 0.1);
  boom.tilt_u = 0.03;
  b.Add(boom, kSteel);
  const double bed_u0 = -L / 2, bed_u1 = col_u - 0.4;
  const double deck = b.U(1.0, 1.2);
  Solid bed = TipperSolid(0.5 * (bed_u0 + bed_u1), 0.0, 0.5 * (bed_u1 - bed_u0), W / 2, 0.0);
  bed.floor = deck;
  bed.wall = deck + 0.35;
  bed.head = 0.0;
  bed.thick = 0.08;
  bed.load = std::numeric_limits<double>::quiet_NaN();
  b.Add(bed, kSteel);
  const bool cargo = b.B(0.5);
  if (cargo)
    b.Body(bed_u0 + 0.5, bed_u0 + 0.5 + b.U(1.0, 2.5), -W / 2 + 0.3, W / 2 - 0.3, deck,
           deck + b.U(0.4, 1.2), Rgb{190, 150, 100});
  b.Pose(cargo ? "crane=stowed;cargo=yes" : "crane=stowed;cargo=no");
  return b.Finish();
}

// Skid steer loaders (Bobcat S650 class).
Model BuildSkidSteer(Builder& b) {
  const double L = b.U(2.7, 3.0), W = b.U(1.75, 2.0), H = b.U(1.95, 2.1);
  const Rgb paint = MachinePaint(b.rng(), b.family());
  b.Body(-L / 2, L / 2 - 0.2, -W / 2, W / 2, 0.1, 1.05, paint);
  b.Cab(-L / 2 + 0.7, L / 2 - 0.4, -0.5, 0.5, 1.0, H, kGlass);
  const double bz = b.B(0.6) ? 0.0 : b.U(0.4, 1.6);
  b.Body(L / 2 - 0.1, L / 2 + 0.65, -W / 2 - 0.05, W / 2 + 0.05, bz, bz + 0.55, kDark);
  for (double side : {-1.0, 1.0})
    b.Add(CapsuleSolid({-L / 2 + 0.3, side * (W / 2 - 0.12), H - 0.15},
                       {L / 2 - 0.05, side * (W / 2 - 0.12), bz + 0.4}, 0.1),
          paint);
  b.Pose(absl::StrFormat("bucket=%.1f", bz));
  return b.Finish();
}

// Asphalt pavers (Voegele Super 1800): hopper, tractor, roof (up or folded), screed.
Model BuildPaver(Builder& b) {
  const double L = b.U(5.9, 6.4), W = b.U(2.5, 3.0);
  const bool roof_up = b.B(0.7);
  const double H = roof_up ? b.U(3.6, 3.9) : b.U(2.9, 3.1);
  const Rgb paint = MachinePaint(b.rng(), b.family());
  for (double side : {-1.0, 1.0})
    b.Body(-L / 2 + 0.8, L / 2 - 0.3, side > 0 ? W / 2 - 0.35 : -W / 2,
           side > 0 ? W / 2 : -W / 2 + 0.35, 0.0, 0.5, kDark);
  Solid hopper = TipperSolid(L / 2 - 1.05, 0.0, 1.05, W / 2, 0.4);
  hopper.wall = b.U(0.9, 1.2);
  hopper.head = 0.3;
  hopper.floor = 0.2;
  hopper.thick = 0.12;
  hopper.tailgate = false;
  hopper.load = b.B(0.4) ? -b.U(0.2, 0.5) : std::numeric_limits<double>::quiet_NaN();
  b.Add(hopper, paint);
  b.Body(-L / 2 + 1.0, L / 2 - 2.1, -W / 2 + 0.1, W / 2 - 0.1, 0.3, b.U(2.0, 2.4), paint);
  b.Body(-L / 2 + 0.6, -L / 2 + 2.4, -W / 2, W / 2, H - 0.15, H, paint);  // roof
  const double screed = b.U(W, 2.0 * W);
  b.Body(-L / 2, -L / 2 + 0.8, -screed / 2, screed / 2, 0.0, b.U(0.7, 1.0), kDark);
  b.Pose(absl::StrFormat("roof=%s;screed=%.1f", roof_up ? "up" : "folded", screed));
  return b.Finish();
}

// Forklifts (3 t) and telehandlers (JCB 535-95 class).
Model BuildForklift(Builder& b) {
  const double L = b.U(3.4, 3.9), W = b.U(1.15, 1.3), H = b.U(2.05, 2.2);
  const Rgb paint = MachinePaint(b.rng(), b.family());
  b.Body(-L / 2, L / 2 - 1.2, -W / 2, W / 2, 0.15, 1.2, paint);
  Solid& cw = b.Body(-L / 2 - 0.05, -L / 2 + 0.5, -W / 2, W / 2, 0.15, 1.3, paint);
  cw.corner = std::max(cw.corner, 0.2);
  b.Body(-L / 2 + 0.4, L / 2 - 1.3, -W / 2 + 0.05, W / 2 - 0.05, H - 0.1, H, kDark);
  const double mast = b.B(0.7) ? b.U(2.0, 2.3) : b.U(2.8, 4.3);
  b.Body(L / 2 - 1.25, L / 2 - 1.0, -0.5, 0.5, 0.1, mast, kDark);
  const double fz = b.U(0.0, mast - 0.8);
  b.Body(L / 2 - 1.0, L / 2, -0.5, 0.5, fz, fz + 0.06, kSteel);
  if (b.B(0.4)) b.Body(L / 2 - 1.0, L / 2 - 0.1, -0.55, 0.55, fz, fz + b.U(0.5, 1.2), kSoilRgb);
  b.Pose(absl::StrFormat("mast=%.1f;forks=%.1f", mast, fz));
  return b.Finish();
}

Model BuildTelehandler(Builder& b) {
  const double L = b.U(5.6, 6.2), W = b.U(2.3, 2.45), H = b.U(2.4, 2.6);
  const Rgb paint = MachinePaint(b.rng(), b.family());
  b.Body(-L / 2, L / 2 - 1.0, -W / 2 + 0.4, W / 2 - 0.4, 0.5, 1.4, paint);
  for (double u : {-L / 2 + 1.1, L / 2 - 2.2})
    for (double side : {-1.0, 1.0})
      b.Add(LyingCylinderSolid(u, side * (W / 2 - 0.25), 0.25, 0.62, 0.62, kPi / 2), kDark);
  b.Cab(-0.8, 0.9, W / 2 - 1.0, W / 2 - 0.05, 0.6, H, kGlass);
  const double angle = b.B(0.7) ? b.U(-0.1, 0.05) : b.U(0.15, 0.6);
  const double pivot_u = -L / 2 + 0.5, pivot_z = 1.9, len = L - 0.6;
  const double tip_u = pivot_u + len * std::cos(angle), tip_z = pivot_z + len * std::sin(angle);
  b.Add(CapsuleSolid({pivot_u, -0.25, pivot_z}, {tip_u, -0.25, tip_z}, 0.3), paint);
  b.Body(tip_u, tip_u + 1.1, -0.6, 0.6, std::max(0.0, tip_z - 0.9), std::max(0.1, tip_z - 0.8),
         kSteel);
  b.Pose(absl::StrFormat("boom=%.0f", angle / kDeg));
  return b.Finish();
}

// ---------------------------------------------------------------------------------------------
// Personal vehicles (1.3-2.3 m high): Japanese kei class (3.395 x 1.475 m), hatchbacks,
// sedans, minivans, SUVs, pickups, vans.
struct CarSpec {
  const char* kind;
  double l0, l1, w0, w1, h0, h1;
  double hood, roof, belt;  // hood and roof length as shares of the length; belt height
  bool open_bed;            // pickup / kei truck
};
constexpr CarSpec kCars[] = {
    {"kei_car", 3.39, 3.395, 1.47, 1.475, 1.52, 1.80, 0.18, 0.55, 0.85, false},
    {"kei_van", 3.39, 3.395, 1.47, 1.475, 1.82, 1.95, 0.08, 0.78, 0.9, false},
    {"kei_truck", 3.39, 3.395, 1.47, 1.475, 1.75, 1.82, 0.0, 0.3, 0.9, true},
    {"hatchback", 3.9, 4.3, 1.69, 1.8, 1.45, 1.55, 0.22, 0.5, 0.88, false},
    {"sedan", 4.5, 4.9, 1.75, 1.85, 1.40, 1.48, 0.27, 0.38, 0.85, false},
    {"minivan", 4.7, 5.0, 1.7, 1.85, 1.8, 1.95, 0.15, 0.7, 0.95, false},
    {"suv", 4.4, 4.9, 1.8, 1.95, 1.65, 1.85, 0.25, 0.55, 1.0, false},
    {"pickup", 5.3, 5.9, 1.85, 2.05, 1.8, 1.95, 0.25, 0.33, 1.05, true},
    {"van", 4.7, 5.4, 1.7, 1.9, 1.98, 2.3, 0.1, 0.85, 1.0, false},
};

Model BuildCar(Builder& b, const CarSpec& c) {
  static constexpr Rgb kPaint[] = {{240, 240, 240}, {190, 192, 196}, {25, 25, 30},
                                   {40, 70, 150},   {170, 30, 35},   {120, 120, 110}};
  const int pi = b.rng().Int(0, 5);
  const Rgb paint = Jitter(b.rng(), kPaint[pi], 8);
  if (pi == 2 && b.B(0.7)) b.Dropout(static_cast<float>(b.U(0.2, 0.85)));  // dark paint
  const double L = b.U(c.l0, c.l1), W = b.U(c.w0, c.w1), H = b.U(c.h0, c.h1);
  const double belt = c.belt + b.U(-0.05, 0.05);
  const double front = L / 2;
  const double ws0 = front - c.hood * L;  // windscreen base
  // Lower body.
  b.Body(-L / 2, front, -W / 2, W / 2, 0.2, belt, paint);
  if (c.open_bed) {
    const double cab_end = ws0 - c.roof * L;
    b.Cab(cab_end, ws0, -W / 2 + 0.03, W / 2 - 0.03, belt - 0.1, H, paint);
    Solid bed = TipperSolid(0.5 * (-L / 2 + cab_end - 0.05), 0.0, 0.5 * (cab_end - 0.05 + L / 2),
                            W / 2, 0.0);
    bed.floor = belt - 0.4;
    bed.wall = belt;
    bed.head = 0.05;
    bed.thick = 0.06;
    const bool cargo = b.B(0.35);
    bed.load = cargo ? b.U(0.1, 0.5) : std::numeric_limits<double>::quiet_NaN();
    b.Add(bed, paint);
    b.Pose(cargo ? "bed=cargo" : "bed=empty");
  } else {
    const double roof_end = ws0 - c.roof * L;
    const double ws_len = std::min(0.9, 0.5 * (H - belt) + 0.2);
    if (b.family() == 2) {
      b.Add(BlobSolid(0.5 * (ws0 + roof_end) + 0.1, 0.0, 0.5 * (ws0 - roof_end) + 0.25,
                      W / 2 - 0.05, belt - 0.05, H - belt + 0.05, b.U(2.5, 4.0), b.U(2.0, 3.0)),
            Jitter(b.rng(), kGlass, 10));
    } else {
      Solid& g = b.Body(roof_end, ws0 - ws_len, -W / 2 + 0.08, W / 2 - 0.08, belt, H,
                        Jitter(b.rng(), kGlass, 10));
      if (b.family() == 3) g.chamfer = std::max(g.chamfer, 0.2);
      Solid ws = BlockSpan(ws0 - ws_len, ws0, -W / 2 + 0.08, W / 2 - 0.08, belt, 0.5 * (H + belt));
      ws.tilt_u = -(H - belt) / ws_len;
      b.Add(ws, kGlass);
    }
    b.Pose("parked");
  }
  for (double side : {-1.0, 1.0})  // mirrors
    b.Body(ws0 - 0.25, ws0 - 0.1, side * (W / 2 - 0.05), side * (W / 2 + 0.18), belt, belt + 0.15,
           paint);
  return b.Finish();
}

// ---------------------------------------------------------------------------------------------
// Construction material.

// Stacks and rows of boxes on a grid: pallets (JP 1.1 x 1.1, EU 1.2 x 0.8), formwork panels,
// precast blocks, scaffolding.
Model BuildBoxGrid(Builder& b, double bl, double bw, int nu, int nv, double gap, double h0,
                   double h1, double h_step, Rgb rgb, const char* pose) {
  const double pu = bl + gap, pv = bw + gap;
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      double h = b.U(h0, h1);
      if (h_step > 0.0) h = std::max(h_step, std::round(h / h_step) * h_step);
      const double u = (i - 0.5 * (nu - 1)) * pu + b.U(-0.04, 0.04);
      const double v = (j - 0.5 * (nv - 1)) * pv + b.U(-0.04, 0.04);
      Solid& s =
          b.Body(u - bl / 2, u + bl / 2, v - bw / 2, v + bw / 2, 0.0, h, Jitter(b.rng(), rgb, 10));
      if (b.B(0.2)) {
        s.tilt_u = b.U(-0.03, 0.03);
        s.tilt_v = b.U(-0.03, 0.03);
      }
    }
  }
  b.Pose(absl::StrFormat("%s;grid=%dx%d", pose, nu, nv));
  return b.Finish();
}

Model BuildMaterial(Builder& b, const std::string& kind) {
  const Rgb wood = Jitter(b.rng(), Rgb{190, 150, 100}, 15);
  const Rgb concrete = Jitter(b.rng(), Rgb{170, 170, 165}, 12);
  if (kind == "pallet_stack") {
    const bool eu = b.family() == 3 ? b.B(0.7) : b.B(0.1);
    return BuildBoxGrid(b, eu ? 1.2 : 1.1, eu ? 0.8 : 1.1, b.rng().Int(1, 4), b.rng().Int(1, 2),
                        b.U(0.05, 0.4), 0.55, 2.0, 0.0, wood, eu ? "pallet=eu" : "pallet=jp");
  }
  if (kind == "bulk_bags") {
    const int nu = b.rng().Int(2, 8), nv = b.rng().Int(1, 3);
    const double d = b.U(0.95, 1.15), gap = b.U(0.0, 0.3);
    const Rgb white = Jitter(b.rng(), Rgb{225, 225, 215}, 10);
    for (int i = 0; i < nu; ++i)
      for (int j = 0; j < nv; ++j)
        b.Add(BlobSolid((i - 0.5 * (nu - 1)) * (d + gap), (j - 0.5 * (nv - 1)) * (d + gap), d / 2,
                        d / 2, b.U(0.55, 0.75), b.U(0.2, 0.45), b.U(3.0, 5.0), b.U(2.0, 3.5)),
              white);
    b.Pose(absl::StrFormat("grid=%dx%d", nu, nv));
    return b.Finish();
  }
  if (kind == "sandbag_row") {
    const double len = b.U(3.0, 12.0), w = b.U(0.6, 1.2), h = b.U(0.55, 1.0);
    Solid s = BlobSolid(0.0, 0.0, len / 2, w / 2, h - 0.25, 0.25, 8.0, 2.0);
    b.Add(s, Jitter(b.rng(), Rgb{150, 135, 95}, 12));
    b.Body(-len / 2 + 0.05, len / 2 - 0.05, -w / 2 + 0.02, w / 2 - 0.02, 0.0, h - 0.25,
           Jitter(b.rng(), Rgb{150, 135, 95}, 12));
    b.Pose(absl::StrFormat("length=%.1f", len));
    return b.Finish();
  }
  if (kind == "plate_stack") {  // steel road plates 1.5 x 3 m or 1.5 x 6 m, 22 mm
    const double len = b.B(0.5) ? 3.0 : 6.0;
    const int n = b.rng().Int(23, 45);
    const int layers = std::max(1, n / 12);
    for (int k = 0; k < layers; ++k) {
      const double z0 = k * 0.022 * n / layers;
      b.Body(-len / 2 + b.U(-0.05, 0.05), len / 2 + b.U(-0.05, 0.05), -0.75 + b.U(-0.05, 0.05),
             0.75 + b.U(-0.05, 0.05), z0, z0 + 0.022 * n / layers,
             Jitter(b.rng(), Rgb{75, 75, 80}, 8));
    }
    b.Dropout(static_cast<float>(b.U(0.2, 0.6)));
    b.Pose(absl::StrFormat("plates=%d;length=%.0f", n, len));
    return b.Finish();
  }
  if (kind == "container_10ft" || kind == "container_20ft") {
    const double len = kind == "container_10ft" ? 2.99 : 6.06;
    static constexpr Rgb kCol[] = {{40, 80, 150}, {40, 120, 70}, {160, 50, 40}, {200, 200, 195}};
    const bool high = b.B(0.15);
    Solid& s = b.Body(-len / 2, len / 2, -1.22, 1.22, 0.0, high ? 2.9 : 2.59,
                      Jitter(b.rng(), kCol[b.rng().Int(0, 3)], 10));
    s.chamfer = 0.0, s.batter = 0.0;
    b.Pose(high ? "high_cube" : "standard");
    return b.Finish();
  }
  if (kind == "formwork_stack") {
    const bool big = b.B(0.5);
    return BuildBoxGrid(b, big ? 2.4 : 1.82, big ? 1.2 : 0.91, b.rng().Int(1, 3), b.rng().Int(1, 2),
                        b.U(0.1, 0.5), 0.6, 1.5, 0.0, wood,
                        big ? "panel=2.4x1.2" : "panel=1.8x0.9");
  }
  if (kind == "pipe_bundle") {
    const double r = b.U(0.1, 0.32), len = b.U(4.0, 6.0);
    const int n = b.rng().Int(3, 7);
    const Rgb col = Jitter(b.rng(), b.B(0.5) ? kSteel : Rgb{60, 110, 170}, 10);
    int layers = 0;
    for (int row = n; row > 0 && layers < 4; --row, ++layers) {
      const double z = r + layers * r * std::sqrt(3.0);
      for (int i = 0; i < row; ++i)
        b.Add(LyingCylinderSolid(0.0, (i - 0.5 * (row - 1)) * 2 * r, len / 2, r, z - r + r), col);
      if (2.0 * r * (layers + 1) * 0.9 + r > 1.4) break;
    }
    b.Pose(absl::StrFormat("radius=%.2f;layers=%d", r, layers + 1));
    return b.Finish();
  }
  if (kind == "culvert") {  // concrete pipes 0.6-1.5 m, 2-2.4 m long, lying in a row
    const double r = b.U(0.35, 0.8), len = b.U(2.0, 2.43);
    const int n = b.rng().Int(1, 5);
    const double gap = b.U(0.05, 0.5);
    for (int i = 0; i < n; ++i)
      b.Add(LyingCylinderSolid(0.0, (i - 0.5 * (n - 1)) * (2 * r + gap), len / 2, r, r), concrete);
    b.Pose(absl::StrFormat("diameter=%.2f;count=%d", 2 * r, n));
    return b.Finish();
  }
  if (kind == "rebar_bundle") {
    const double len = b.U(6.0, 12.0);
    const int bundles = b.rng().Int(2, 5), layers = b.rng().Int(2, 3);
    const double bw = b.U(0.3, 0.5), bh = b.U(0.2, 0.3);
    const double width = bundles * (bw + 0.05);
    for (double u : {-0.35 * len, 0.0, 0.35 * len})
      b.Body(u - 0.08, u + 0.08, -width / 2 - 0.1, width / 2 + 0.1, 0.0, 0.12, wood);
    const Rgb rust = Jitter(b.rng(), Rgb{140, 75, 45}, 12);
    for (int k = 0; k < layers; ++k)
      for (int i = 0; i < bundles; ++i) {
        const double v = (i - 0.5 * (bundles - 1)) * (bw + 0.05);
        const double z0 = 0.12 + k * (bh + 0.1);
        b.Add(BlobSolid(b.U(-0.1, 0.1), v, len / 2, bw / 2, z0 + bh * 0.6, bh * 0.4, 8.0, 2.0),
              rust);
        b.Body(-len / 2, len / 2, v - bw / 2, v + bw / 2, z0, z0 + bh * 0.6, rust);
        if (k + 1 < layers)
          for (double u : {-0.35 * len, 0.35 * len})
            b.Body(u - 0.08, u + 0.08, -width / 2, width / 2, z0 + bh, z0 + bh + 0.1, wood);
      }
    b.Pose(absl::StrFormat("length=%.1f;layers=%d", len, layers));
    return b.Finish();
  }
  if (kind == "h_beam_stack") {
    const double len = b.U(6.0, 12.0), fw = b.U(0.2, 0.4);
    const int per = b.rng().Int(3, 6), layers = b.rng().Int(2, 4);
    const double width = per * (fw + 0.02);
    const Rgb rust = Jitter(b.rng(), Rgb{110, 80, 60}, 12);
    double z = 0.0;
    for (int k = 0; k < layers; ++k) {
      for (double u : {-0.35 * len, 0.35 * len})
        b.Body(u - 0.08, u + 0.08, -width / 2 - 0.1, width / 2 + 0.1, z, z + 0.1, wood);
      z += 0.1;
      for (int i = 0; i < per; ++i) {
        const double v = (i - 0.5 * (per - 1)) * (fw + 0.02);
        b.Body(-len / 2, len / 2, v - fw / 2, v + fw / 2, z, z + fw, rust);
      }
      z += fw;
    }
    b.Pose(absl::StrFormat("length=%.1f;layers=%d", len, layers));
    return b.Finish();
  }
  if (kind == "precast_block") {
    const bool l_shape = b.B(0.4);
    if (l_shape) {  // L-shaped retaining wall units, standing
      const int n = b.rng().Int(2, 6);
      const double h = b.U(0.8, 1.5), w = b.U(1.0, 2.0), base = b.U(0.6, 1.1);
      for (int i = 0; i < n; ++i) {
        const double u = (i - 0.5 * (n - 1)) * (w + 0.1);
        b.Body(u - w / 2, u + w / 2, -base / 2, base / 2, 0.0, 0.2, concrete);
        b.Body(u - w / 2, u + w / 2, base / 2 - 0.18, base / 2, 0.0, h, concrete);
      }
      b.Pose(absl::StrFormat("l_wall=%d", n));
      return b.Finish();
    }
    return BuildBoxGrid(b, b.U(1.0, 2.0), b.U(0.5, 1.0), b.rng().Int(1, 4), b.rng().Int(1, 3),
                        b.U(0.1, 0.6), 0.6, 1.0, 0.0, concrete, "block");
  }
  if (kind == "u_ditch_stack") {
    const double len = 2.0, w = b.U(0.4, 1.0), h = b.U(0.4, 0.9), t = 0.12 + 0.08 * w;
    const int n = b.rng().Int(1, 4), stack = h < 0.5 ? 2 : b.rng().Int(1, 2);
    for (int i = 0; i < n; ++i) {
      const double v = (i - 0.5 * (n - 1)) * (w + 0.15);
      for (int k = 0; k < stack; ++k) {
        const double z0 = k * h;
        b.Body(-len / 2, len / 2, v - w / 2, v + w / 2, z0, z0 + t, concrete);
        b.Body(-len / 2, len / 2, v - w / 2, v - w / 2 + t, z0, z0 + h, concrete);
        b.Body(-len / 2, len / 2, v + w / 2 - t, v + w / 2, z0, z0 + h, concrete);
      }
    }
    b.Pose(absl::StrFormat("width=%.2f;stack=%d", w, stack));
    return b.Finish();
  }
  if (kind == "scaffold_stack") {
    if (b.B(0.5)) {  // tube bundles on dunnage
      const double len = b.U(4.0, 6.0), w = b.U(0.6, 1.0);
      b.Body(-len / 2 + 0.4, len / 2 - 0.4, -w / 2 - 0.1, w / 2 + 0.1, 0.0, 0.1, wood);
      b.Add(BlobSolid(0.0, 0.0, len / 2, w / 2, 0.1, b.U(0.45, 0.7), 10.0, 3.0), kSteel);
      b.Pose("tubes");
      return b.Finish();
    }
    return BuildBoxGrid(b, 1.8, 1.0, b.rng().Int(1, 3), 1, b.U(0.1, 0.4), 0.9, 1.6, 0.0, kSteel,
                        "frames");
  }
  // cable_drum: on its rim (axis horizontal) or lying flat.
  const double d = b.U(1.0, 2.5), w = b.U(0.6, 1.5);
  const Rgb col = Jitter(b.rng(), b.B(0.6) ? wood : Rgb{60, 110, 170}, 12);
  if (b.B(0.75)) {
    b.Add(LyingCylinderSolid(0.0, 0.0, w / 2, d / 2, d / 2, kPi / 2), col);
    b.Pose(absl::StrFormat("drum=%.1f;on_rim", d));
  } else {
    b.Add(UprightCylinderSolid(0.0, 0.0, d / 2, 0.0, std::max(0.6, w)), col);
    b.Pose(absl::StrFormat("drum=%.1f;flat", d));
  }
  return b.Finish();
}

// ---------------------------------------------------------------------------------------------
// Noise: people, traffic cones and cone bars, water-filled barriers, poles, fence panels,
// portable toilets, light towers, generators, bushes.
Model BuildNoise(Builder& b, const std::string& kind) {
  if (kind == "person") {
    const double h = b.U(1.5, 1.9);
    const Rgb vest = Jitter(b.rng(), b.B(0.6) ? Rgb{250, 120, 20} : Rgb{200, 230, 40}, 12);
    b.Add(BlobSolid(0.0, 0.0, b.U(0.11, 0.15), b.U(0.2, 0.26), 0.0, 0.82 * h, 2.0, 6.0), vest);
    b.Add(UprightCylinderSolid(0.0, 0.0, 0.11, 0.0, h - 0.11, 0.11),
          b.B(0.8) ? Rgb{240, 240, 240} : Rgb{230, 200, 40});
    b.Pose(absl::StrFormat("standing;height=%.2f", h));
    return b.Finish();
  }
  if (kind == "traffic_cone" || kind == "cone_bar") {
    const int n = kind == "cone_bar" ? b.rng().Int(2, 4) : 1;
    const double h = b.U(0.7, 1.0), pitch = b.U(1.5, 2.2);
    for (int i = 0; i < n; ++i) {
      const double u = (i - 0.5 * (n - 1)) * pitch;
      b.Add(PileSolid(u, 0.0, 0.0, h, h / 0.19), Rgb{240, 90, 30});
      b.Add(BlockSolid(u, 0.0, 0.19, 0.19, 0.0, 0.05), Rgb{30, 30, 30});
    }
    if (n > 1)
      b.Add(CapsuleSolid({-0.5 * (n - 1) * pitch, 0.0, 0.65}, {0.5 * (n - 1) * pitch, 0.0, 0.65},
                         0.04),
            Rgb{240, 200, 40});
    b.Pose(absl::StrFormat("cones=%d", n));
    return b.Finish();
  }
  if (kind == "water_barrier") {
    const int n = b.rng().Int(1, 6);
    const double len = b.U(1.2, 2.0), w = b.U(0.45, 0.55), h = b.U(0.8, 1.0);
    for (int i = 0; i < n; ++i) {
      const double u = (i - 0.5 * (n - 1)) * (len + 0.03);
      Solid& s = b.Body(u - len / 2, u + len / 2, -w / 2, w / 2, 0.0, h,
                        i % 2 ? Rgb{235, 235, 235} : Rgb{210, 40, 40});
      s.chamfer = std::max(s.chamfer, 0.08);
      s.batter = std::max(s.batter, 0.08);
    }
    b.Pose(absl::StrFormat("count=%d", n));
    return b.Finish();
  }
  if (kind == "pole") {
    const double h = b.U(3.0, 10.0);
    b.Add(UprightCylinderSolid(0.0, 0.0, b.U(0.08, 0.2), 0.0, h), Rgb{150, 150, 150});
    b.Pose(absl::StrFormat("height=%.1f", h));
    return b.Finish();
  }
  if (kind == "fence_panel") {
    const int n = b.rng().Int(1, 5);
    const double len = b.U(3.4, 3.6), h = b.U(1.8, 2.0);
    for (int i = 0; i < n; ++i) {
      const double u = (i - 0.5 * (n - 1)) * len;
      b.Body(u - len / 2, u + len / 2, -0.06, 0.06, 0.0, h, Rgb{200, 200, 200});
      b.Body(u - len / 2 - 0.3, u - len / 2 + 0.3, -0.12, 0.12, 0.0, 0.15, Rgb{120, 120, 120});
    }
    b.Pose(absl::StrFormat("panels=%d", n));
    return b.Finish();
  }
  if (kind == "toilet") {
    const double h = b.U(2.3, 2.6);
    b.Body(-0.55, 0.55, -0.6, 0.6, 0.0, h, Jitter(b.rng(), Rgb{60, 140, 90}, 10));
    b.Add(UprightCylinderSolid(-0.3, 0.3, 0.06, 0.0, h + 0.3), Rgb{60, 60, 60});
    b.Pose("standing");
    return b.Finish();
  }
  if (kind == "light_tower") {
    const double L = b.U(2.5, 3.5), W = b.U(1.3, 1.5), H = b.U(1.5, 2.4);
    const Rgb paint = MachinePaint(b.rng(), b.family());
    b.Body(-L / 2, L / 2, -W / 2, W / 2, 0.3, H, paint);
    b.Body(L / 2, L / 2 + 1.0, -0.1, 0.1, 0.3, 0.5, kDark);  // drawbar
    const bool up = b.B(0.6);
    if (up) {
      const double mast = b.U(7.0, 9.0);
      b.Add(UprightCylinderSolid(-L / 2 + 0.4, 0.0, 0.1, 0.0, mast - 0.4), kSteel);
      b.Add(BlockSolid(-L / 2 + 0.4, 0.0, 0.25, 0.6, mast - 0.6, mast), Rgb{230, 230, 220});
    } else {
      b.Add(CapsuleSolid({-L / 2 + 0.3, 0.0, H + 0.15}, {L / 2 - 0.2, 0.0, H + 0.15}, 0.12),
            kSteel);
      b.Add(BlockSolid(L / 2 - 0.3, 0.0, 0.25, 0.6, H, H + 0.45), Rgb{230, 230, 220});
    }
    b.Pose(up ? "mast=up" : "mast=folded");
    return b.Finish();
  }
  if (kind == "generator") {
    const double L = b.U(2.0, 4.0), W = b.U(0.9, 1.2), H = b.U(1.0, 1.6);
    Solid& s = b.Body(-L / 2, L / 2, -W / 2, W / 2, 0.0, H, MachinePaint(b.rng(), b.family()));
    s.chamfer = std::max(s.chamfer, 0.05);
    b.Pose("standing");
    return b.Finish();
  }
  // bush
  const int n = b.rng().Int(1, 4);
  const double h = b.U(0.6, 3.0), r = b.U(0.4, 0.5 + 0.5 * h);
  for (int i = 0; i < n; ++i) {
    const double a = b.U(-kPi, kPi), d = i == 0 ? 0.0 : b.U(0.3, 0.8) * r;
    b.Add(BlobSolid(d * std::cos(a), d * std::sin(a), r * b.U(0.6, 1.0), r * b.U(0.6, 1.0), 0.0,
                    h * (i == 0 ? 1.0 : b.U(0.5, 0.9)), 2.0, b.U(1.5, 2.5)),
          Jitter(b.rng(), Rgb{60, 110, 45}, 15));
  }
  b.Pose(absl::StrFormat("blobs=%d", n));
  return b.Finish();
}

// ---------------------------------------------------------------------------------------------
// Sediment piles: cones, ridges (windrows), truncated, irregular, scooped, dumped clusters.
struct PileRange {
  double h0, h1, slope0, slope1, rough0, rough1;
};
PileRange FamilyPiles(int family) {
  switch (family) {
    case 1:
      return {0.8, 3.5, 30.0, 40.0, 0.01, 0.04};
    case 2:
      return {1.5, 6.0, 25.0, 35.0, 0.03, 0.1};
    default:
      return {0.8, 4.5, 28.0, 38.0, 0.02, 0.07};
  }
}

// Harmonics of the outline that keep every flank within 25-40 deg.
void DrawHarmonics(Builder& b, Solid* s, double strength) {
  const double k = s->slope;
  const double limit =
      std::max(0.0, std::min(1.0 - k / std::tan(40.0 * kDeg), k / std::tan(25.0 * kDeg) - 1.0));
  const double total = std::min(limit, strength) * 0.97;
  double w[4], sum = 0.0;
  for (double& x : w) sum += (x = b.U(0.0, 1.0));
  for (int i = 0; i < 4; ++i) {
    s->harm_amp[i] = sum > 0.0 ? total * w[i] / sum : 0.0;
    s->harm_phase[i] = b.U(-kPi, kPi);
  }
}

Model BuildPile(Builder& b, const std::string& kind) {
  const PileRange pr = FamilyPiles(b.family());
  const Rgb soil = Jitter(b.rng(), kSoilRgb, 18);
  double h = b.U(pr.h0, pr.h1);
  const double slope = std::tan(b.U(pr.slope0, pr.slope1) * kDeg);
  if (b.hint().max_radius > 0.0) h = std::clamp(b.hint().max_radius * slope, pr.h0, h);
  auto pile = [&](double cx, double cy, double crest, double height, double yaw) -> Solid& {
    Solid s = PileSolid(cx, cy, crest, height, slope, yaw);
    s.skirt = 3.0;
    s.rough = b.U(pr.rough0, pr.rough1);
    s.rough_seed = b.rng().Next();
    DrawHarmonics(b, &s, 0.08);
    return b.Add(s, soil);
  };
  std::string pose;
  if (kind == "pile_cone") {
    pile(0, 0, 0, h, 0);
    pose = "cone";
  } else if (kind == "pile_ridge") {
    h = std::min(h, 3.5);
    pile(0, 0, b.U(1.0, 3.0) * h + 1.0, h, 0);
    pose = "ridge";
  } else if (kind == "pile_truncated") {
    const double f = b.U(0.55, 0.85);
    h = std::min(h, 0.85 * pr.h1);
    Solid& s = pile(0, 0, b.B(0.5) ? 0.0 : b.U(0.5, 2.0) * h, h / f, 0);
    s.trunc = h;
    pose = absl::StrFormat("truncated=%.2f", f);
  } else if (kind == "pile_irregular") {
    Solid& s = pile(0, 0, b.U(0.0, 1.5) * h, h, 0);
    DrawHarmonics(b, &s, 0.3);
    s.rough = std::min(0.12, 1.5 * s.rough);
    const double a = b.U(-kPi, kPi), d = b.U(0.4, 0.9) * h / slope;
    Solid& t = pile(d * std::cos(a), d * std::sin(a), 0.0, h * b.U(0.55, 0.9), b.U(-kPi, kPi));
    DrawHarmonics(b, &t, 0.3);
    pose = "irregular";
  } else if (kind == "pile_scooped") {
    Solid& s = pile(0, 0, b.B(0.6) ? 0.0 : b.U(0.5, 2.0) * h, h, 0);
    const double base = h / slope;
    s.scoop_r = b.U(0.3, 0.5) * base;
    s.scoop_dir = b.U(-kPi, kPi);
    s.scoop_dist = b.U(0.6, 0.95) * (base + s.hl);
    s.scoop_z = b.U(0.05, 0.3) * h;
    pose = absl::StrFormat("scooped=%.0f", s.scoop_dir / kDeg);
  } else {  // pile_cluster: truck loads dumped touching, one object
    const int n = b.rng().Int(2, 5);
    const double hh = std::clamp(h, std::max(pr.h0, 1.0), 2.2);
    const double r = hh / slope;
    const double dir = b.U(-kPi, kPi);
    double x = 0.0, y = 0.0;
    for (int i = 0; i < n; ++i) {
      pile(x, y, 0.0, hh * b.U(0.85, 1.0), 0.0);
      const double a = dir + b.U(-0.7, 0.7), step = b.U(0.6, 0.95) * 2.0 * r;
      x += step * std::cos(a);
      y += step * std::sin(a);
    }
    pose = absl::StrFormat("loads=%d", n);
  }
  b.model().is_pile = true;
  b.Pose(pose);
  return b.Finish();
}

// ---------------------------------------------------------------------------------------------
// The kinds.

using OC = ObjectClass;
const std::vector<KindSpec>& KindTable() {
  static const std::vector<KindSpec>* table = new std::vector<KindSpec>{
      {"pile_cone", OC::kSediment, 0.7f, 6.2f, 0.85f},
      {"pile_ridge", OC::kSediment, 0.7f, 3.7f, 0.85f},
      {"pile_truncated", OC::kSediment, 0.7f, 5.3f, 0.85f},
      {"pile_irregular", OC::kSediment, 0.7f, 6.3f, 0.85f},
      {"pile_scooped", OC::kSediment, 0.7f, 6.2f, 0.85f},
      {"pile_cluster", OC::kSediment, 0.75f, 2.4f, 0.85f},
      {"excavator_mini_1.5t", OC::kBackhoe, 2.0f, 3.2f, 0.55f},
      {"excavator_mini_3.5t", OC::kBackhoe, 2.2f, 4.0f, 0.55f},
      {"excavator_mini_5t", OC::kBackhoe, 2.3f, 4.5f, 0.55f},
      {"excavator_7t", OC::kBackhoe, 2.4f, 5.2f, 0.55f},
      {"excavator_13t", OC::kBackhoe, 2.5f, 6.3f, 0.55f},
      {"excavator_20t", OC::kBackhoe, 2.7f, 8.0f, 0.55f},
      {"excavator_30t", OC::kBackhoe, 2.8f, 9.0f, 0.55f},
      {"excavator_45t", OC::kBackhoe, 3.0f, 9.8f, 0.55f},
      {"excavator_wheeled_15t", OC::kBackhoe, 2.8f, 7.0f, 0.55f},
      {"tipper_2t", OC::kDumpTruck, 1.8f, 4.0f, 0.15f},
      {"tipper_4t", OC::kDumpTruck, 2.3f, 5.0f, 0.15f},
      {"tipper_10t", OC::kDumpTruck, 2.8f, 6.5f, 0.15f},
      {"tipper_3axle", OC::kDumpTruck, 2.9f, 7.2f, 0.15f},
      {"rigid_hauler", OC::kDumpTruck, 3.2f, 10.2f, 0.2f},
      {"articulated_hauler", OC::kDumpTruck, 3.2f, 9.0f, 0.2f},
      {"crawler_carrier", OC::kDumpTruck, 2.3f, 6.5f, 0.3f},
      {"dozer_small", OC::kConstructionVehicle, 2.5f, 3.2f, 0.5f},
      {"dozer_medium", OC::kConstructionVehicle, 2.8f, 3.6f, 0.5f},
      {"dozer_large", OC::kConstructionVehicle, 3.2f, 4.2f, 0.5f},
      {"loader_small", OC::kConstructionVehicle, 2.3f, 5.0f, 0.5f},
      {"loader_medium", OC::kConstructionVehicle, 3.1f, 6.6f, 0.5f},
      {"loader_large", OC::kConstructionVehicle, 3.3f, 7.8f, 0.5f},
      {"tandem_roller", OC::kConstructionVehicle, 2.3f, 3.2f, 0.5f},
      {"soil_compactor", OC::kConstructionVehicle, 2.7f, 3.2f, 0.5f},
      {"motor_grader", OC::kConstructionVehicle, 3.1f, 3.7f, 0.5f},
      {"rt_crane", OC::kConstructionVehicle, 3.1f, 3.8f, 0.5f},
      {"mixer_truck", OC::kConstructionVehicle, 3.0f, 4.0f, 0.3f},
      {"crane_truck", OC::kConstructionVehicle, 2.8f, 3.5f, 0.4f},
      {"skid_steer", OC::kConstructionVehicle, 1.8f, 2.3f, 0.5f},
      {"asphalt_paver", OC::kConstructionVehicle, 2.7f, 4.1f, 0.5f},
      {"forklift", OC::kConstructionVehicle, 1.9f, 4.6f, 0.5f},
      {"telehandler", OC::kConstructionVehicle, 2.2f, 6.0f, 0.5f},
      {"kei_car", OC::kPersonalVehicle, 1.45f, 1.95f, 0.45f},
      {"kei_van", OC::kPersonalVehicle, 1.7f, 2.1f, 0.45f},
      {"kei_truck", OC::kPersonalVehicle, 1.6f, 1.95f, 0.45f},
      {"hatchback", OC::kPersonalVehicle, 1.35f, 1.7f, 0.45f},
      {"sedan", OC::kPersonalVehicle, 1.3f, 1.65f, 0.45f},
      {"minivan", OC::kPersonalVehicle, 1.7f, 2.1f, 0.45f},
      {"suv", OC::kPersonalVehicle, 1.55f, 2.0f, 0.45f},
      {"pickup", OC::kPersonalVehicle, 1.7f, 2.1f, 0.45f},
      {"van", OC::kPersonalVehicle, 1.85f, 2.45f, 0.45f},
      {"pallet_stack", OC::kConstructionMaterial, 0.5f, 2.1f, 0.85f},
      {"bulk_bags", OC::kConstructionMaterial, 0.7f, 1.3f, 0.85f},
      {"sandbag_row", OC::kConstructionMaterial, 0.5f, 1.1f, 0.9f},
      {"plate_stack", OC::kConstructionMaterial, 0.5f, 1.1f, 0.9f},
      {"container_10ft", OC::kConstructionMaterial, 2.5f, 3.0f, 0.95f},
      {"container_20ft", OC::kConstructionMaterial, 2.5f, 3.0f, 0.95f},
      {"formwork_stack", OC::kConstructionMaterial, 0.55f, 1.6f, 0.85f},
      {"pipe_bundle", OC::kConstructionMaterial, 0.5f, 1.7f, 0.85f},
      {"culvert", OC::kConstructionMaterial, 0.65f, 1.7f, 0.9f},
      {"rebar_bundle", OC::kConstructionMaterial, 0.5f, 1.3f, 0.85f},
      {"h_beam_stack", OC::kConstructionMaterial, 0.55f, 2.0f, 0.9f},
      {"precast_block", OC::kConstructionMaterial, 0.55f, 1.6f, 0.9f},
      {"u_ditch_stack", OC::kConstructionMaterial, 0.5f, 1.9f, 0.9f},
      {"scaffold_stack", OC::kConstructionMaterial, 0.5f, 1.7f, 0.85f},
      {"cable_drum", OC::kConstructionMaterial, 0.6f, 2.6f, 0.9f},
      {"person", OC::kNoise, 1.45f, 1.95f, 0.0f},
      {"traffic_cone", OC::kNoise, 0.65f, 1.05f, 0.6f},
      {"cone_bar", OC::kNoise, 0.65f, 1.05f, 0.6f},
      {"water_barrier", OC::kNoise, 0.75f, 1.05f, 0.8f},
      {"pole", OC::kNoise, 2.9f, 10.1f, 0.95f},
      {"fence_panel", OC::kNoise, 1.75f, 2.05f, 0.9f},
      {"toilet", OC::kNoise, 2.55f, 2.95f, 0.95f},
      {"light_tower", OC::kNoise, 1.9f, 9.1f, 0.7f},
      {"generator", OC::kNoise, 0.95f, 1.65f, 0.7f},
      {"bush", OC::kNoise, 0.55f, 3.05f, 0.97f},
  };
  return *table;
}

struct FamilyEntry {
  const char* kind;
  double weight;
};
struct FamilyClassTable {
  int family;
  ObjectClass c;
  std::vector<FamilyEntry> entries;
};

const std::vector<FamilyClassTable>& FamilyTables() {
  static const std::vector<FamilyClassTable>* t = new std::vector<FamilyClassTable>{
      // Family 1: compact urban site, sharp-edged bodies.
      {1,
       OC::kSediment,
       {{"pile_cone", 0.35},
        {"pile_truncated", 0.25},
        {"pile_scooped", 0.2},
        {"pile_ridge", 0.1},
        {"pile_cluster", 0.1}}},
      {1,
       OC::kBackhoe,
       {{"excavator_mini_1.5t", 0.15},
        {"excavator_mini_3.5t", 0.2},
        {"excavator_mini_5t", 0.15},
        {"excavator_7t", 0.2},
        {"excavator_13t", 0.15},
        {"excavator_20t", 0.15}}},
      {1, OC::kDumpTruck, {{"tipper_2t", 0.3}, {"tipper_4t", 0.35}, {"tipper_10t", 0.35}}},
      {1,
       OC::kConstructionVehicle,
       {{"dozer_small", 0.2},
        {"loader_small", 0.2},
        {"tandem_roller", 0.2},
        {"skid_steer", 0.15},
        {"crane_truck", 0.15},
        {"forklift", 0.1}}},
      {1,
       OC::kPersonalVehicle,
       {{"kei_car", 0.25},
        {"kei_van", 0.2},
        {"kei_truck", 0.2},
        {"hatchback", 0.15},
        {"minivan", 0.1},
        {"van", 0.1}}},
      {1,
       OC::kConstructionMaterial,
       {{"pallet_stack", 0.2},
        {"plate_stack", 0.15},
        {"container_10ft", 0.1},
        {"formwork_stack", 0.15},
        {"rebar_bundle", 0.15},
        {"u_ditch_stack", 0.15},
        {"sandbag_row", 0.1}}},
      {1,
       OC::kNoise,
       {{"person", 0.3},
        {"traffic_cone", 0.15},
        {"cone_bar", 0.1},
        {"water_barrier", 0.1},
        {"toilet", 0.05},
        {"fence_panel", 0.1},
        {"pole", 0.05},
        {"generator", 0.05},
        {"bush", 0.1}}},
      // Family 2: heavy earthmoving, rounded bodies.
      {2,
       OC::kSediment,
       {{"pile_ridge", 0.3},
        {"pile_cone", 0.2},
        {"pile_irregular", 0.2},
        {"pile_truncated", 0.1},
        {"pile_cluster", 0.2}}},
      {2,
       OC::kBackhoe,
       {{"excavator_20t", 0.25},
        {"excavator_30t", 0.3},
        {"excavator_45t", 0.25},
        {"excavator_wheeled_15t", 0.2}}},
      {2,
       OC::kDumpTruck,
       {{"rigid_hauler", 0.35}, {"articulated_hauler", 0.35}, {"tipper_3axle", 0.3}}},
      {2,
       OC::kConstructionVehicle,
       {{"dozer_medium", 0.15},
        {"dozer_large", 0.15},
        {"loader_medium", 0.1},
        {"loader_large", 0.15},
        {"motor_grader", 0.15},
        {"soil_compactor", 0.15},
        {"rt_crane", 0.15}}},
      {2, OC::kPersonalVehicle, {{"suv", 0.3}, {"pickup", 0.3}, {"sedan", 0.2}, {"van", 0.2}}},
      {2,
       OC::kConstructionMaterial,
       {{"culvert", 0.2},
        {"pipe_bundle", 0.15},
        {"h_beam_stack", 0.15},
        {"container_20ft", 0.15},
        {"precast_block", 0.2},
        {"cable_drum", 0.15}}},
      {2,
       OC::kNoise,
       {{"person", 0.3},
        {"light_tower", 0.15},
        {"generator", 0.1},
        {"water_barrier", 0.1},
        {"bush", 0.2},
        {"pole", 0.15}}},
      // Family 3: mixed civil works, faceted, battered bodies.
      {3,
       OC::kSediment,
       {{"pile_irregular", 0.2},
        {"pile_scooped", 0.25},
        {"pile_truncated", 0.2},
        {"pile_ridge", 0.15},
        {"pile_cluster", 0.2}}},
      {3,
       OC::kBackhoe,
       {{"excavator_mini_5t", 0.2},
        {"excavator_13t", 0.3},
        {"excavator_wheeled_15t", 0.3},
        {"excavator_30t", 0.2}}},
      {3,
       OC::kDumpTruck,
       {{"crawler_carrier", 0.4}, {"tipper_10t", 0.3}, {"articulated_hauler", 0.3}}},
      {3,
       OC::kConstructionVehicle,
       {{"mixer_truck", 0.25},
        {"asphalt_paver", 0.2},
        {"telehandler", 0.2},
        {"loader_medium", 0.15},
        {"motor_grader", 0.2}}},
      {3,
       OC::kPersonalVehicle,
       {{"minivan", 0.3}, {"hatchback", 0.2}, {"sedan", 0.25}, {"pickup", 0.25}}},
      {3,
       OC::kConstructionMaterial,
       {{"bulk_bags", 0.25},
        {"sandbag_row", 0.15},
        {"scaffold_stack", 0.2},
        {"cable_drum", 0.2},
        {"precast_block", 0.2}}},
      {3,
       OC::kNoise,
       {{"person", 0.3},
        {"traffic_cone", 0.1},
        {"fence_panel", 0.15},
        {"toilet", 0.1},
        {"light_tower", 0.1},
        {"bush", 0.15},
        {"pole", 0.1}}},
  };
  return *t;
}

}  // namespace

const std::vector<KindSpec>& AllKinds() { return KindTable(); }

const KindSpec* FindKind(const std::string& name) {
  for (const KindSpec& k : KindTable())
    if (name == k.name) return &k;
  return nullptr;
}

std::vector<std::pair<const KindSpec*, double>> FamilyKinds(int family, ObjectClass c) {
  std::vector<std::pair<const KindSpec*, double>> out;
  for (const FamilyClassTable& t : FamilyTables()) {
    if (t.family != family || t.c != c) continue;
    for (const FamilyEntry& e : t.entries) out.push_back({FindKind(e.kind), e.weight});
  }
  return out;
}

Model BuildModel(int family, const KindSpec& kind, std::uint64_t seed, const PoseHint& hint) {
  Builder b(std::clamp(family, 1, 3), kind, seed, hint);
  const std::string name = kind.name;
  for (const ExcSpec& e : kExcavators)
    if (name == e.kind) return BuildExcavator(b, e);
  for (const TipperSpec& t : kTippers)
    if (name == t.kind) return BuildRoadTipper(b, t);
  for (const CarSpec& c : kCars)
    if (name == c.kind) return BuildCar(b, c);
  if (name == "rigid_hauler") return BuildRigidHauler(b);
  if (name == "articulated_hauler") return BuildArticulated(b);
  if (name == "crawler_carrier") return BuildCrawlerCarrier(b);
  if (name == "dozer_small") return BuildDozer(b, 0);
  if (name == "dozer_medium") return BuildDozer(b, 1);
  if (name == "dozer_large") return BuildDozer(b, 2);
  if (name == "loader_small") return BuildWheelLoader(b, 0);
  if (name == "loader_medium") return BuildWheelLoader(b, 1);
  if (name == "loader_large") return BuildWheelLoader(b, 2);
  if (name == "tandem_roller") return BuildTandemRoller(b);
  if (name == "soil_compactor") return BuildSoilCompactor(b);
  if (name == "motor_grader") return BuildGrader(b);
  if (name == "rt_crane") return BuildRtCrane(b);
  if (name == "mixer_truck") return BuildMixer(b);
  if (name == "crane_truck") return BuildCraneTruck(b);
  if (name == "skid_steer") return BuildSkidSteer(b);
  if (name == "asphalt_paver") return BuildPaver(b);
  if (name == "forklift") return BuildForklift(b);
  if (name == "telehandler") return BuildTelehandler(b);
  switch (kind.object_class) {
    case OC::kSediment:
      return BuildPile(b, name);
    case OC::kConstructionMaterial:
      return BuildMaterial(b, name);
    default:
      return BuildNoise(b, name);
  }
}

Model BuildClassicModel(ObjectClass c, std::uint64_t seed, double max_pile_height) {
  Rng rng(seed, {0x434C4153ull});
  if (c == ObjectClass::kSediment) {
    return ModelFromClassic(rng.Bernoulli(0.6) ? MakeSedimentCone(rng, max_pile_height)
                                               : MakeSedimentRidge(rng, max_pile_height));
  }
  if (c == ObjectClass::kNoise) {
    const int which = rng.Weighted(std::array<double, 4>{0.4, 0.25, 0.2, 0.15});
    return ModelFromClassic(which == 0   ? MakePerson(rng)
                            : which == 1 ? MakeBush(rng)
                            : which == 2 ? MakeToilet(rng)
                                         : MakePole(rng));
  }
  return ModelFromClassic(MakeOfClass(c, rng));
}

std::pair<float, float> FamilyHeightRange(int family, ObjectClass c) {
  if (family <= 0) {
    const HeightRange r = ClassHeightRange(c);
    return {r.min, r.max};
  }
  float lo = 1e9f, hi = 0.0f;
  for (const auto& [k, w] : FamilyKinds(family, c)) {
    lo = std::min(lo, k->min_height);
    hi = std::max(hi, k->max_height);
  }
  return {lo, hi};
}

}  // namespace digmap::sim
