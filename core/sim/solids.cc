// Solids of the family objects: their height fields, bounds and the classic conversion.
#include "core/sim/solids.h"

#include <algorithm>
#include <cmath>

#include "core/sim/rng.h"

namespace digmap::sim {
namespace {

constexpr double kTan65 = 2.1445069205095586;  // steepness of a scooped face

// Max z where the vertical line P = p crosses the rectangle [s0, s1] x [q0, q1] of a body
// rotated by (ca, sa) about the origin (P = s ca - q sa, z = s sa + q ca); -inf if it misses.
double RotatedRectTop(double p, double s0, double s1, double q0, double q1, double ca, double sa) {
  const double vs[4][2] = {{s0, q0}, {s1, q0}, {s1, q1}, {s0, q1}};
  double px[4], pz[4];
  for (int i = 0; i < 4; ++i) {
    px[i] = vs[i][0] * ca - vs[i][1] * sa;
    pz[i] = vs[i][0] * sa + vs[i][1] * ca;
  }
  double best = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < 4; ++i) {
    const int j = (i + 1) % 4;
    const double a = px[i], b = px[j];
    if (p < std::min(a, b) || p > std::max(a, b)) continue;
    if (std::abs(b - a) < 1e-12) {
      best = std::max(best, std::max(pz[i], pz[j]));
    } else {
      const double t = (p - a) / (b - a);
      best = std::max(best, pz[i] + (pz[j] - pz[i]) * t);
    }
  }
  return best;
}

// Value noise in [-1, 1] on a 0.7 m lattice.
double Noise(std::uint64_t seed, double x, double y) {
  constexpr double kLattice = 0.7;
  const double fx = x / kLattice, fy = y / kLattice;
  const double ix = std::floor(fx), iy = std::floor(fy);
  const double tx = fx - ix, ty = fy - iy;
  auto node = [&](double i, double j) {
    const std::uint64_t h =
        HashOf(seed, {static_cast<std::uint64_t>(static_cast<std::int64_t>(i)),
                      static_cast<std::uint64_t>(static_cast<std::int64_t>(j))});
    return 2.0 * UnitFromBits(h, 0) - 1.0;
  };
  const double a = node(ix, iy) + (node(ix + 1, iy) - node(ix, iy)) * tx;
  const double b = node(ix, iy + 1) + (node(ix + 1, iy + 1) - node(ix, iy + 1)) * tx;
  return a + (b - a) * ty;
}

double PileHarmonics(const Solid& s, double pu, double pv) {
  double scale = 1.0;
  const double r0 = s.zt / s.slope;
  const double phi = std::atan2(pv, pu * r0 / (r0 + s.hl));
  for (int k = 0; k < 4; ++k) {
    if (s.harm_amp[k] != 0.0) scale += s.harm_amp[k] * std::cos((k + 2) * phi + s.harm_phase[k]);
  }
  return scale;
}

double HarmonicsBound(const Solid& s) {
  double a = 0.0;
  for (double x : s.harm_amp) a += std::abs(x);
  return 1.0 + a;
}

}  // namespace

float Solid::TopLocal(double pu, double pv) const {
  switch (type) {
    case Type::kBlock: {
      const double ax = std::abs(pu), ay = std::abs(pv);
      double d;
      if (corner > 0.0) {
        const double rc = std::min(corner, std::min(hl, hw));
        const double qx = ax - (hl - rc), qy = ay - (hw - rc);
        const double ox = std::max(qx, 0.0), oy = std::max(qy, 0.0);
        d = rc - std::sqrt(ox * ox + oy * oy) - std::min(std::max(qx, qy), 0.0);
      } else {
        d = std::min(hl - ax, hw - ay);
      }
      if (d < 0.0) return kNoTop;
      const double plane = zt + tilt_u * pu + tilt_v * pv;
      double h = plane;
      if (batter > 0.0) h = std::min(h, zb + d / batter);
      if (chamfer > 0.0) h = std::min(h, plane - chamfer + (d - batter * (zt - zb)));
      return static_cast<float>(std::max(zb, h));
    }
    case Type::kBlob: {
      const double x = std::abs(pu) / hl, y = std::abs(pv) / hw;
      const double rho =
          e == 2.0 ? std::sqrt(x * x + y * y) : std::pow(std::pow(x, e) + std::pow(y, e), 1.0 / e);
      if (rho >= 1.0) return kNoTop;
      const double f =
          n == 2.0 ? std::sqrt(1.0 - rho * rho) : std::pow(1.0 - std::pow(rho, n), 1.0 / n);
      return static_cast<float>(zb + (zt - zb) * f);
    }
    case Type::kLyingCylinder: {
      if (std::abs(pu) > hl || std::abs(pv) >= r) return kNoTop;
      return static_cast<float>(zb + std::sqrt(r * r - pv * pv));
    }
    case Type::kUprightCylinder: {
      const double q = (pu * pu + pv * pv) / (r * r);
      if (q > 1.0) return kNoTop;
      return static_cast<float>(zt + cap * std::sqrt(1.0 - q));
    }
    case Type::kCapsule: {
      double best = -std::numeric_limits<double>::infinity();
      for (const auto* p : {&p0, &p1}) {
        const double ax = pu - (*p)[0], ay = pv - (*p)[1];
        const double q = r * r - ax * ax - ay * ay;
        if (q >= 0.0) best = std::max(best, (*p)[2] + std::sqrt(q));
      }
      const double dx = p1[0] - p0[0], dy = p1[1] - p0[1], dz = p1[2] - p0[2];
      const double len = std::sqrt(dx * dx + dy * dy + dz * dz);
      if (len > 1e-9) {
        const double ux = dx / len, uy = dy / len, uz = dz / len;
        const double wx = pu - p0[0], wy = pv - p0[1];
        const double a = 1.0 - uz * uz;
        if (a > 1e-9) {
          const double k = wx * ux + wy * uy;
          const double b = -2.0 * k * uz, c = wx * wx + wy * wy - k * k - r * r;
          const double disc = b * b - 4.0 * a * c;
          if (disc >= 0.0) {
            const double zp = (-b + std::sqrt(disc)) / (2.0 * a);
            const double t = k + zp * uz;
            if (t >= 0.0 && t <= len) best = std::max(best, p0[2] + zp);
          }
        }
      }
      return std::isinf(best) ? kNoTop : static_cast<float>(best);
    }
    case Type::kTipper: {
      if (std::abs(pv) > hw) return kNoTop;
      const double len = 2.0 * hl;
      const double p = pu + hl;  // horizontal distance from the hinge
      const double ca = std::cos(raise), sa = std::sin(raise);
      double best = -std::numeric_limits<double>::infinity();
      const bool in_wall = std::abs(pv) >= hw - thick;
      auto part = [&](double s0, double s1, double q0, double q1) {
        if (raise == 0.0) {
          if (p >= s0 && p <= s1) best = std::max(best, q1);
        } else {
          best = std::max(best, RotatedRectTop(p, s0, s1, q0, q1, ca, sa));
        }
      };
      part(0.0, len, 0.0, floor);
      if (in_wall) part(0.0, len, 0.0, wall);
      part(len - thick, len, 0.0, wall + head);
      if (tailgate) part(0.0, thick, 0.0, wall);
      if (canopy > 0.0) part(len, len + canopy, wall + head - 0.25, wall + head);
      if (!std::isnan(load) && !in_wall) {
        const double inner = hw - thick;
        auto q_load = [&](double s) {
          const double fs = (s - 0.5 * len) / (0.5 * len - thick);
          const double fv = pv / inner;
          const double bump =
              std::sqrt(std::max(0.0, 1.0 - fs * fs)) * std::sqrt(std::max(0.0, 1.0 - fv * fv));
          return load >= 0.0 ? wall + load * bump : wall + load + 0.1 * bump;
        };
        double s = p / ca;
        for (int it = 0; it < 3; ++it) s = (p + q_load(s) * sa) / ca;
        if (s >= thick && s <= len - thick) best = std::max(best, s * sa + q_load(s) * ca);
      }
      if (std::isinf(best)) return kNoTop;
      return static_cast<float>(zb + best);
    }
    case Type::kPile: {
      const double ax = std::max(std::abs(pu) - hl, 0.0);
      double d = std::sqrt(ax * ax + pv * pv);
      d /= PileHarmonics(*this, pu, pv);
      double h = zt - slope * d;
      if (h < -skirt) return kNoTop;
      h = std::min(h, trunc);
      if (scoop_r > 0.0) {
        const double bx = std::cos(scoop_dir) * scoop_dist, by = std::sin(scoop_dir) * scoop_dist;
        const double db = std::hypot(pu - bx, pv - by);
        h = std::min(h, scoop_z + kTan65 * std::max(0.0, db - scoop_r));
      }
      if (rough > 0.0) h += rough * Noise(rough_seed, pu, pv);
      return static_cast<float>(h);
    }
    case Type::kProfile: {
      if (std::abs(pv) > hw || num_knots < 2) return kNoTop;
      if (pu < ku[0] || pu > ku[num_knots - 1]) return kNoTop;
      for (int i = 1; i < num_knots; ++i) {
        if (pu <= ku[i]) {
          const double span = ku[i] - ku[i - 1];
          const double t = span > 0.0 ? (pu - ku[i - 1]) / span : 0.0;
          return static_cast<float>(kz[i - 1] + (kz[i] - kz[i - 1]) * t);
        }
      }
      return kNoTop;
    }
  }
  return kNoTop;
}

void Solid::Bounds(double* u0, double* u1, double* v0, double* v1) const {
  if (type == Type::kCapsule) {
    *u0 = std::min(p0[0], p1[0]) - r;
    *u1 = std::max(p0[0], p1[0]) + r;
    *v0 = std::min(p0[1], p1[1]) - r;
    *v1 = std::max(p0[1], p1[1]) + r;
    return;
  }
  double a0 = -hl, a1 = hl, b = hw;
  switch (type) {
    case Type::kLyingCylinder:
      b = r;
      break;
    case Type::kUprightCylinder:
      a0 = -r, a1 = r, b = r;
      break;
    case Type::kTipper: {
      const double len = 2.0 * hl;
      const double qmax = wall + head + std::max(0.0, std::isnan(load) ? 0.0 : load);
      const double ca = std::cos(raise), sa = std::sin(raise);
      double pmin = 0.0, pmax = 0.0;
      for (double s : {0.0, len + canopy}) {
        for (double q : {0.0, qmax}) {
          pmin = std::min(pmin, s * ca - q * sa);
          pmax = std::max(pmax, s * ca - q * sa);
        }
      }
      a0 = pmin - hl, a1 = pmax - hl;
      break;
    }
    case Type::kPile: {
      const double run = (zt + skirt) / slope * HarmonicsBound(*this);
      a0 = -hl - run, a1 = hl + run, b = run;
      break;
    }
    case Type::kProfile:
      a0 = ku[0], a1 = ku[std::max(num_knots - 1, 0)];
      break;
    default:
      break;
  }
  double x0 = 1e30, x1 = -1e30, y0 = 1e30, y1 = -1e30;
  for (double pu : {a0, a1}) {
    for (double pv : {-b, b}) {
      const double u = cx + pu * cs - pv * sn, v = cy + pu * sn + pv * cs;
      x0 = std::min(x0, u), x1 = std::max(x1, u), y0 = std::min(y0, v), y1 = std::max(y1, v);
    }
  }
  *u0 = x0, *u1 = x1, *v0 = y0, *v1 = y1;
}

float Solid::MaxTop() const {
  switch (type) {
    case Type::kBlock:
      return static_cast<float>(zt + std::abs(tilt_u) * hl + std::abs(tilt_v) * hw);
    case Type::kBlob:
      return static_cast<float>(zt);
    case Type::kLyingCylinder:
      return static_cast<float>(zb + r);
    case Type::kUprightCylinder:
      return static_cast<float>(zt + cap);
    case Type::kCapsule:
      return static_cast<float>(std::max(p0[2], p1[2]) + r);
    case Type::kTipper: {
      const double len = 2.0 * hl;
      const double qmax = wall + head + std::max(0.0, std::isnan(load) ? 0.0 : load);
      const double ca = std::cos(raise), sa = std::sin(raise);
      double zmax = 0.0;
      for (double s : {0.0, len + canopy})
        for (double q : {0.0, qmax}) zmax = std::max(zmax, s * sa + q * ca);
      return static_cast<float>(zb + zmax);
    }
    case Type::kPile:
      return static_cast<float>(std::min(zt, trunc) + rough);
    case Type::kProfile: {
      float m = 0.0f;
      for (int i = 0; i < num_knots; ++i) m = std::max(m, kz[i]);
      return m;
    }
  }
  return 0.0f;
}

Solid BlockSolid(double cx, double cy, double hl, double hw, double zb, double zt, double yaw) {
  Solid s;
  s.type = Solid::Type::kBlock;
  s.cx = cx, s.cy = cy, s.cs = std::cos(yaw), s.sn = std::sin(yaw);
  s.hl = hl, s.hw = hw, s.zb = zb, s.zt = zt;
  return s;
}

Solid BlockSpan(double u0, double u1, double v0, double v1, double zb, double zt) {
  return BlockSolid(0.5 * (u0 + u1), 0.5 * (v0 + v1), 0.5 * std::abs(u1 - u0),
                    0.5 * std::abs(v1 - v0), zb, zt);
}

Solid BlobSolid(double cx, double cy, double hl, double hw, double zc, double zr, double e,
                double n, double yaw) {
  Solid s = BlockSolid(cx, cy, hl, hw, zc, zc + zr, yaw);
  s.type = Solid::Type::kBlob;
  s.e = e, s.n = n;
  return s;
}

Solid LyingCylinderSolid(double cx, double cy, double hl, double r, double zc, double yaw) {
  Solid s = BlockSolid(cx, cy, hl, r, zc, zc + r, yaw);
  s.type = Solid::Type::kLyingCylinder;
  s.r = r;
  return s;
}

Solid UprightCylinderSolid(double cx, double cy, double r, double zb, double zt, double cap) {
  Solid s = BlockSolid(cx, cy, r, r, zb, zt);
  s.type = Solid::Type::kUprightCylinder;
  s.r = r, s.cap = cap;
  return s;
}

Solid CapsuleSolid(std::array<double, 3> p0, std::array<double, 3> p1, double r) {
  Solid s;
  s.type = Solid::Type::kCapsule;
  s.p0 = p0, s.p1 = p1, s.r = r;
  s.zb = std::min(p0[2], p1[2]) - r, s.zt = std::max(p0[2], p1[2]) + r;
  return s;
}

Solid PileSolid(double cx, double cy, double crest_half_length, double height, double slope,
                double yaw) {
  Solid s = BlockSolid(cx, cy, crest_half_length, 0.0, 0.0, height, yaw);
  s.type = Solid::Type::kPile;
  s.slope = slope;
  return s;
}

Solid TipperSolid(double cx, double cy, double half_length, double half_width, double bottom) {
  Solid s = BlockSolid(cx, cy, half_length, half_width, bottom, bottom + 1.0);
  s.type = Solid::Type::kTipper;
  return s;
}

float Model::Top(double u, double v, int* solid) const {
  float best = kNoTop;
  int which = -1;
  for (std::size_t i = 0; i < solids.size(); ++i) {
    const float h = solids[i].Top(u, v);
    if (h > best) {
      best = h;
      which = static_cast<int>(i);
    }
  }
  if (solid != nullptr) *solid = which;
  return best;
}

float Model::MaxTop() const {
  float m = kNoTop;
  for (const Solid& s : solids) m = std::max(m, s.MaxTop());
  return m;
}

void Model::FitFootprint() {
  double a = 1e30, b = -1e30, c = 1e30, d = -1e30;
  for (Solid s : solids) {
    s.skirt = 0.0;
    double u0, u1, v0, v1;
    s.Bounds(&u0, &u1, &v0, &v1);
    a = std::min(a, u0), b = std::max(b, u1), c = std::min(c, v0), d = std::max(d, v1);
  }
  fu0 = a, fu1 = b, fv0 = c, fv1 = d;
}

Model ModelFromClassic(const Shape& shape) {
  Model m;
  m.object_class = shape.object_class;
  m.kind = shape.kind;
  for (const Prim& p : shape.prims) {
    Solid s;
    s.cx = p.cx, s.cy = p.cy, s.cs = p.cs, s.sn = p.sn, s.hl = p.hl, s.hw = p.hw;
    switch (p.type) {
      case Prim::Type::kBox:
        s.type = Solid::Type::kBlock;
        s.zb = 0.0;
        s.zt = 0.5 * (p.z0 + p.z1);
        s.tilt_u = p.hl > 0.0 ? (p.z1 - p.z0) / (2.0 * p.hl) : 0.0;
        break;
      case Prim::Type::kProfile:
        s.type = Solid::Type::kProfile;
        s.num_knots = p.num_knots;
        s.ku = p.ku;
        s.kz = p.kz;
        break;
      case Prim::Type::kCylinder:
        s.type = Solid::Type::kLyingCylinder;
        s.r = p.z0;
        s.zb = p.z1 + p.z0;
        break;
      case Prim::Type::kCone:
      case Prim::Type::kRidge:
        s.type = Solid::Type::kPile;
        s.hl = p.type == Prim::Type::kCone ? 0.0 : p.hl;
        s.zt = p.z0;
        s.slope = p.z1;
        s.skirt = 2.0;
        m.is_pile = true;
        break;
      case Prim::Type::kDome:
        s.type = Solid::Type::kBlob;
        s.zb = p.z1;
        s.zt = p.z0;
        break;
    }
    s.rgb = p.rgb;
    m.solids.push_back(s);
  }
  m.FitFootprint();
  return m;
}

}  // namespace digmap::sim
