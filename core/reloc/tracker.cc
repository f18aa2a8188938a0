// Relocalization tracker: pair search, circle intersections, scored candidates.
#include "core/reloc/tracker.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"

namespace digmap::reloc {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr std::int64_t kEmptyKey = std::numeric_limits<std::int64_t>::min();

inline double Hypot(double x, double y) { return std::sqrt(x * x + y * y); }

double Wrap(double a) {
  if (a >= -kPi && a < kPi) return a;
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a < 0) a += 2.0 * kPi;
  return a - kPi;
}

std::int64_t CellKey(double x, double y, double inv_cell) {
  const auto cx = static_cast<std::int64_t>(std::floor(x * inv_cell));
  const auto cy = static_cast<std::int64_t>(std::floor(y * inv_cell));
  return (cx << 32) ^ (cy & 0xffffffffLL);
}

std::size_t HashSlot(std::int64_t key, std::size_t mask) {
  return static_cast<std::size_t>((static_cast<std::uint64_t>(key) * 0x9E3779B97F4A7C15ULL) >> 17) &
         mask;
}

// The point near `p` within `band` of both circles, by alternating projections onto the two
// annuli (a few rounds: p is already close when it is a repeat).
WorldPoint NearestInBands(WorldPoint p, WorldPoint c1, double r1, WorldPoint c2, double r2,
                          double band) {
  auto project = [band](WorldPoint x, WorldPoint c, double r) {
    const double dx = x.x - c.x, dy = x.y - c.y;
    const double d = Hypot(dx, dy);
    if (d < 1e-12) return x;
    const double target = std::clamp(d, std::max(0.0, r - band), r + band);
    return WorldPoint{c.x + dx * target / d, c.y + dy * target / d};
  };
  for (int i = 0; i < 8; ++i) p = project(project(p, c1, r1), c2, r2);
  return p;
}

// Unit vector from node c to p and the distance; false when p sits on the node.
bool RangeRow(double px, double py, WorldPoint c, double& ux, double& uy, double& h) {
  const double dx = px - c.x, dy = py - c.y;
  h = Hypot(dx, dy);
  if (h < 1e-6) return false;
  ux = dx / h;
  uy = dy / h;
  return true;
}

// A symmetric 3 x 3 matrix over (x, y, heading): xx, xy, xt, yy, yt, tt.
using Sym3 = std::array<double, 6>;

bool Inverse(const Sym3& m, Sym3& out) {
  const double a = m[0], b = m[1], c = m[2], d = m[3], e = m[4], f = m[5];
  const double c00 = d * f - e * e, c01 = c * e - b * f, c02 = b * e - c * d;
  const double det = a * c00 + b * c01 + c * c02;
  if (!(std::abs(det) > 1e-300)) return false;
  const double inv = 1.0 / det;
  out = {c00 * inv,
         c01 * inv,
         c02 * inv,
         (a * f - c * c) * inv,
         (b * c - a * e) * inv,
         (a * d - b * b) * inv};
  return true;
}

// F P F^T + Q for the composition of a pose with a motion that ends at (rx, ry) from it in
// world axes: F = [1 0 -ry; 0 1 rx; 0 0 1], Q = diag(qpos, qpos, qyaw).
Sym3 Propagate(const Sym3& p, double rx, double ry, double qpos, double qyaw) {
  return {p[0] - 2.0 * ry * p[2] + ry * ry * p[5] + qpos,
          p[1] + rx * p[2] - ry * p[4] - rx * ry * p[5],
          p[2] - ry * p[5],
          p[3] + 2.0 * rx * p[4] + rx * rx * p[5] + qpos,
          p[4] + rx * p[5],
          p[5] + qyaw};
}

// Squared Mahalanobis distance of range innovations nu (n = 1 or 2 rows u, unit vectors
// from the nodes to the prediction) under the position covariance (pxx, pxy, pyy) and the
// range variance sr2.
double Mahalanobis(double pxx, double pxy, double pyy, int n, const double (*u)[2],
                   const double* nu, double sr2) {
  auto quad = [&](const double* a, const double* b) {
    return a[0] * (pxx * b[0] + pxy * b[1]) + a[1] * (pxy * b[0] + pyy * b[1]);
  };
  const double s00 = quad(u[0], u[0]) + sr2;
  if (n == 1) return nu[0] * nu[0] / s00;
  const double s11 = quad(u[1], u[1]) + sr2, s01 = quad(u[0], u[1]);
  const double det = s00 * s11 - s01 * s01;
  if (!(det > 1e-18)) return std::numeric_limits<double>::infinity();
  return (s11 * nu[0] * nu[0] - 2.0 * s01 * nu[0] * nu[1] + s00 * nu[1] * nu[1]) / det;
}

Sym3 PredictedCovariance(double ath, double mx, double my, double qpos, double qyaw,
                         const Sym3& p) {
  const double c = std::cos(ath), s = std::sin(ath);
  return Propagate(p, c * mx - s * my, s * mx + c * my, qpos, qyaw);
}

// Iterated update of the pose at the last repeat with the ranges z to `n` nodes observed
// after the odometry (mx, my, myaw) since: Gauss-Newton on the prior (pose, P) plus the
// ranges (variance sm2 each: range noise plus the odometry's position noise), so a heading
// that the prior got far wrong is relinearized instead of trusted. The result is composed
// with the odometry: the new pose at the last repeat. False when singular.
bool IteratedUpdate(double& ax, double& ay, double& ath, Sym3& p, double mx, double my, double myaw,
                    double qpos, double qyaw, int n, const WorldPoint* nodes, const double* z,
                    double sm2) {
  Sym3 pi;
  if (!Inverse(p, pi)) return false;
  double s[3] = {ax, ay, ath};
  Sym3 a{};
  double rx = 0.0, ry = 0.0;
  for (int it = 0; it < 8; ++it) {
    const double c = std::cos(s[2]), sn = std::sin(s[2]);
    rx = c * mx - sn * my;
    ry = sn * mx + c * my;
    const double px = s[0] + rx, py = s[1] + ry;
    const double d[3] = {ax - s[0], ay - s[1], Wrap(ath - s[2])};
    a = pi;
    double b[3] = {pi[0] * d[0] + pi[1] * d[1] + pi[2] * d[2],
                   pi[1] * d[0] + pi[3] * d[1] + pi[4] * d[2],
                   pi[2] * d[0] + pi[4] * d[1] + pi[5] * d[2]};
    for (int k = 0; k < n; ++k) {
      const double dx = px - nodes[k].x, dy = py - nodes[k].y;
      const double h = Hypot(dx, dy);
      if (h < 1e-6) return false;
      const double j[3] = {dx / h, dy / h, (-dx * ry + dy * rx) / h};
      const double res = (z[k] - h) / sm2;
      a[0] += j[0] * j[0] / sm2;
      a[1] += j[0] * j[1] / sm2;
      a[2] += j[0] * j[2] / sm2;
      a[3] += j[1] * j[1] / sm2;
      a[4] += j[1] * j[2] / sm2;
      a[5] += j[2] * j[2] / sm2;
      for (int r = 0; r < 3; ++r) b[r] += j[r] * res;
    }
    Sym3 ai;
    if (!Inverse(a, ai)) return false;
    const double step[3] = {ai[0] * b[0] + ai[1] * b[1] + ai[2] * b[2],
                            ai[1] * b[0] + ai[3] * b[1] + ai[4] * b[2],
                            ai[2] * b[0] + ai[4] * b[1] + ai[5] * b[2]};
    for (int r = 0; r < 3; ++r) s[r] += step[r];
    if (std::abs(step[0]) + std::abs(step[1]) < 1e-6 && std::abs(step[2]) < 1e-9) break;
  }
  Sym3 post;
  if (!Inverse(a, post)) return false;
  const double c = std::cos(s[2]), sn = std::sin(s[2]);
  rx = c * mx - sn * my;
  ry = sn * mx + c * my;
  ax = s[0] + rx;
  ay = s[1] + ry;
  ath = Wrap(s[2] + myaw);
  p = Propagate(post, rx, ry, qpos, qyaw);
  return true;
}

// Whether the positions of tracks a and b lie strictly on opposite sides of the line u-v.
template <typename T>
bool OppositeSides(WorldPoint u, WorldPoint v, const T& a, const T& b) {
  const double lx = v.x - u.x, ly = v.y - u.y;
  const double sa = lx * (a.y - u.y) - ly * (a.x - u.x);
  const double sb = lx * (b.y - u.y) - ly * (b.x - u.x);
  return sa * sb < 0.0;
}

// Squared Mahalanobis distance between the positions of tracks a and b under the sum of
// their position covariances.
template <typename T>
double PositionMahalanobis2(const T& a, const T& b) {
  const double sxx = a.pxx + b.pxx, sxy = a.pxy + b.pxy, syy = a.pyy + b.pyy;
  const double det = sxx * syy - sxy * sxy;
  if (!(det > 1e-18)) return std::numeric_limits<double>::infinity();
  const double dx = a.x - b.x, dy = a.y - b.y;
  return (syy * dx * dx - 2.0 * sxy * dx * dy + sxx * dy * dy) / det;
}

}  // namespace

CircleIntersection IntersectCircles(WorldPoint c1, double r1, WorldPoint c2, double r2,
                                    double slack_m) {
  CircleIntersection out;
  const double dx = c2.x - c1.x, dy = c2.y - c1.y;
  const double d = Hypot(dx, dy);
  if (!(d > 1e-12)) return out;
  const double ux = dx / d, uy = dy / d;
  auto along = [&](double s) { return WorldPoint{c1.x + ux * s, c1.y + uy * s}; };
  if (d > r1 + r2) {
    const double miss = d - (r1 + r2);
    if (miss > slack_m) return out;
    out.count = 1;
    out.points[0] = out.points[1] = along(r1 + 0.5 * miss);
    return out;
  }
  if (d < std::abs(r1 - r2)) {
    const double miss = std::abs(r1 - r2) - d;
    if (miss > slack_m) return out;
    out.count = 1;
    out.points[0] = out.points[1] =
        r1 > r2 ? along(0.5 * (r1 + d + r2)) : along(0.5 * (d - r2 - r1));
    return out;
  }
  const double a = (r1 * r1 - r2 * r2 + d * d) / (2.0 * d);
  const double h = std::sqrt(std::max(0.0, r1 * r1 - a * a));
  const WorldPoint base = along(a);
  out.points[0] = {base.x - uy * h, base.y + ux * h};
  out.points[1] = {base.x + uy * h, base.y - ux * h};
  out.count = h > 1e-9 ? 2 : 1;
  return out;
}

HeadingArc LeftRightHeadingArc(WorldPoint p, WorldPoint left, WorldPoint right) {
  const double a = std::atan2(left.y - p.y, left.x - p.x);
  const double b = std::atan2(right.y - p.y, right.x - p.x);
  const double c1 = a - 0.5 * kPi;  // headings with `left` on the left: c1 +- pi/2
  const double c2 = b + 0.5 * kPi;  // headings with `right` on the right: c2 +- pi/2
  const double delta = Wrap(c2 - c1);
  return {Wrap(c1 + 0.5 * delta), 0.5 * (kPi - std::abs(delta))};
}

absl::Status TrackerParams::Validate() const {
  if (initial_score < 0 || repeat_bonus < 0 || decay < 0) {
    return absl::InvalidArgumentError("scores must be >= 0");
  }
  auto pos = [](double v) { return std::isfinite(v) && v > 0.0; };
  auto nonneg = [](double v) { return std::isfinite(v) && v >= 0.0; };
  if (!pos(merge_distance_m)) return absl::InvalidArgumentError("merge_distance_m must be > 0");
  if (!nonneg(range_slack_m)) return absl::InvalidArgumentError("range_slack_m must be >= 0");
  if (!nonneg(range_gate_m)) return absl::InvalidArgumentError("range_gate_m must be >= 0");
  if (!nonneg(repeat_band_m)) return absl::InvalidArgumentError("repeat_band_m must be >= 0");
  if (!nonneg(max_match_distance_m)) {
    return absl::InvalidArgumentError("max_match_distance_m must be >= 0");
  }
  if (!pos(min_heading_sigma_rad)) {
    return absl::InvalidArgumentError("min_heading_sigma_rad must be > 0");
  }
  if (!pos(heading_gate_sigmas))
    return absl::InvalidArgumentError("heading_gate_sigmas must be > 0");
  if (!pos(position_sigma_m)) return absl::InvalidArgumentError("position_sigma_m must be > 0");
  if (!nonneg(heading_prior_weight)) {
    return absl::InvalidArgumentError("heading_prior_weight must be >= 0");
  }
  if (!(heading_memory >= 0.0 && heading_memory < 1.0)) {
    return absl::InvalidArgumentError("heading_memory must be in [0, 1)");
  }
  if (!nonneg(heading_margin_rad))
    return absl::InvalidArgumentError("heading_margin_rad must be >= 0");
  if (!nonneg(mirror_fork_sigmas)) {
    return absl::InvalidArgumentError("mirror_fork_sigmas must be >= 0");
  }
  if (max_candidates < 1) return absl::InvalidArgumentError("max_candidates must be >= 1");
  return absl::OkStatus();
}

absl::StatusOr<RelocTracker> RelocTracker::Create(std::shared_ptr<const RelocMap> map,
                                                  const TrackerParams& params) {
  if (map == nullptr) return absl::InvalidArgumentError("null map");
  if (absl::Status st = params.Validate(); !st.ok()) return st;
  return RelocTracker(std::move(map), params);
}

void RelocTracker::Reset() {
  tracks_.clear();
  step_ = 0;
}

absl::Status RelocTracker::Move(const Odometry& o) {
  if (!std::isfinite(o.forward_m) || !std::isfinite(o.left_m) || !std::isfinite(o.dyaw_rad)) {
    return absl::InvalidArgumentError("odometry is not finite");
  }
  if (params_.update == RepeatUpdate::kFilter) {
    const TrackerParams& p = params_;
    const double st = p.odometry_sigma_m + p.odometry_sigma_fraction * Hypot(o.forward_m, o.left_m);
    const double sy = p.odometry_yaw_sigma_rad + p.odometry_sigma_fraction * std::abs(o.dyaw_rad);
    for (Track& t : tracks_) {
      const double c = std::cos(t.myaw), s = std::sin(t.myaw);
      t.mx += c * o.forward_m - s * o.left_m;
      t.my += s * o.forward_m + c * o.left_m;
      t.myaw += o.dyaw_rad;
      t.qpos += st * st;
      t.qyaw += sy * sy;
      const double ca = std::cos(t.ath), sa = std::sin(t.ath);
      t.x = t.ax + ca * t.mx - sa * t.my;
      t.y = t.ay + sa * t.mx + ca * t.my;
      t.heading = Wrap(t.ath + t.myaw);
      t.sigma = std::sqrt(t.ptt + t.qyaw);
    }
    return absl::OkStatus();
  }
  for (Track& t : tracks_) {
    const double c = std::cos(t.heading), s = std::sin(t.heading);
    t.x += c * o.forward_m - s * o.left_m;
    t.y += s * o.forward_m + c * o.left_m;
    const double co = std::cos(t.oyaw), so = std::sin(t.oyaw);
    t.ox += co * o.forward_m - so * o.left_m;
    t.oy += so * o.forward_m + co * o.left_m;
    t.oyaw += o.dyaw_rad;
    t.heading = Wrap(t.theta0 + t.oyaw);
  }
  return absl::OkStatus();
}

Candidate RelocTracker::ToCandidate(const Track& t) const {
  Candidate c{{t.x, t.y}, t.heading, t.sigma, 0.0, {}, t.score, t.confirmations, t.age};
  if (params_.update == RepeatUpdate::kFilter) {
    const Sym3 pc = PredictedCovariance(t.ath, t.mx, t.my, t.qpos, t.qyaw,
                                        {t.pxx, t.pxy, t.pxt, t.pyy, t.pyt, t.ptt});
    c.position_sigma = std::sqrt(pc[0] + pc[3]);
    c.position_cov = {pc[0], pc[1], pc[3]};
  }
  return c;
}

std::vector<Candidate> RelocTracker::candidates() const {
  std::vector<Candidate> out;
  out.reserve(tracks_.size());
  for (const Track& t : tracks_) out.push_back(ToCandidate(t));
  return out;
}

void RelocTracker::BuildHash(double cell) {
  hash_cell_ = cell;
  hash_inv_cell_ = 1.0 / cell;
  std::size_t cap = 64;
  while (cap < 2 * (tracks_.size() + 16)) cap <<= 1;
  hash_keys_.assign(cap, kEmptyKey);
  hash_heads_.assign(cap, -1);
  hash_mask_ = cap - 1;
  hash_used_ = 0;
  for (int k = 0; k < static_cast<int>(tracks_.size()); ++k) HashInsert(k);
}

void RelocTracker::HashInsert(int k) {
  if (2 * (hash_used_ + 1) > hash_keys_.size()) {
    // Grow: rebuild with all tracks (k included, as it is already in tracks_).
    std::size_t cap = hash_keys_.size() * 2;
    hash_keys_.assign(cap, kEmptyKey);
    hash_heads_.assign(cap, -1);
    hash_mask_ = cap - 1;
    hash_used_ = 0;
    for (int i = 0; i < static_cast<int>(tracks_.size()); ++i) HashInsertNoGrow(i);
    return;
  }
  HashInsertNoGrow(k);
}

void RelocTracker::HashInsertNoGrow(int k) {
  Track& t = tracks_[k];
  const std::int64_t key = CellKey(t.x, t.y, hash_inv_cell_);
  std::size_t slot = HashSlot(key, hash_mask_);
  while (hash_keys_[slot] != kEmptyKey && hash_keys_[slot] != key) slot = (slot + 1) & hash_mask_;
  if (hash_keys_[slot] == kEmptyKey) {
    hash_keys_[slot] = key;
    ++hash_used_;
  }
  t.next = hash_heads_[slot];
  hash_heads_[slot] = k;
}

template <typename F>
void RelocTracker::ForEachHashedNear(WorldPoint q, double radius, F&& f) const {
  const auto cx0 = static_cast<std::int64_t>(std::floor((q.x - radius) * hash_inv_cell_));
  const auto cx1 = static_cast<std::int64_t>(std::floor((q.x + radius) * hash_inv_cell_));
  const auto cy0 = static_cast<std::int64_t>(std::floor((q.y - radius) * hash_inv_cell_));
  const auto cy1 = static_cast<std::int64_t>(std::floor((q.y + radius) * hash_inv_cell_));
  for (std::int64_t cy = cy0; cy <= cy1; ++cy) {
    for (std::int64_t cx = cx0; cx <= cx1; ++cx) {
      const std::int64_t key = (cx << 32) ^ (cy & 0xffffffffLL);
      std::size_t slot = HashSlot(key, hash_mask_);
      while (hash_keys_[slot] != kEmptyKey && hash_keys_[slot] != key) {
        slot = (slot + 1) & hash_mask_;
      }
      if (hash_keys_[slot] == kEmptyKey) continue;
      for (int k = hash_heads_[slot]; k >= 0; k = tracks_[k].next) f(k);
    }
  }
}

RelocTracker::Match RelocTracker::FindMatch(WorldPoint q, WorldPoint pl, double rl, WorldPoint pr,
                                            double rr) const {
  const TrackerParams& p = params_;
  int best = -1;
  const double merge2 = p.merge_distance_m * p.merge_distance_m;
  double best_d2 = std::max(merge2, p.max_match_distance_m * p.max_match_distance_m);
  double best_delta = 0.0;
  // Cells are twice the search radius: the disc around q touches at most 2 x 2 of them.
  ForEachHashedNear(q, 0.5 * hash_cell_, [&](int k) {
    const Track& t = tracks_[k];
    if (t.pair_stamp == pair_stamp_) return;  // one repeat per pair and candidate
    double px = t.x, py = t.y, delta = 0.0;
    const double dox = t.ox - t.lox, doy = t.oy - t.loy;
    const double travel2 = dox * dox + doy * doy;
    {
      // Any turn keeps the prediction on the circle of radius |travel| around the last
      // repeat: reject cheaply when q is too far from that circle.
      const double ql2 = (q.x - t.lx) * (q.x - t.lx) + (q.y - t.ly) * (q.y - t.ly);
      const double gap = std::sqrt(ql2) - std::sqrt(travel2);
      if (gap * gap > best_d2) return;
    }
    if (travel2 > 1e-12) {
      // The travel since the last repeat may turn by up to the heading gate.
      // The turn that would put the prediction on q, shrunk by how much a travel this
      // short can say against the heading's uncertainty, and gated.
      const double lim = std::min(kPi, p.heading_gate_sigmas * t.sigma);
      const double raw = Wrap(std::atan2(q.y - t.ly, q.x - t.lx) - std::atan2(doy, dox) - t.theta0);
      const double so = std::atan2(p.position_sigma_m, std::sqrt(travel2));
      delta = std::clamp(raw * t.sigma * t.sigma / (t.sigma * t.sigma + so * so), -lim, lim);
      const double c = std::cos(t.theta0 + delta), s = std::sin(t.theta0 + delta);
      px = t.lx + c * dox - s * doy;
      py = t.ly + s * dox + c * doy;
    }
    const double d2 = (px - q.x) * (px - q.x) + (py - q.y) * (py - q.y);
    if (d2 > best_d2 || (d2 == best_d2 && best >= 0 && k > best)) return;
    if (d2 > merge2) {
      // Beyond the paper's distance: still a repeat when the prediction explains both
      // observed distances (glancing circles put their points far along the circles).
      const double el = std::abs(Hypot(px - pl.x, py - pl.y) - rl);
      const double er = std::abs(Hypot(px - pr.x, py - pr.y) - rr);
      if (el > p.range_gate_m || er > p.range_gate_m) return;
    }
    // Left/right consistency at the candidate's own predicted position, as far as its
    // heading is known.
    const HeadingArc arc = LeftRightHeadingArc({px, py}, pl, pr);
    if (std::abs(Wrap(t.heading + delta - arc.center)) >
        arc.half_width + p.heading_margin_rad + p.heading_gate_sigmas * t.sigma) {
      return;
    }
    best = k;
    best_d2 = d2;
    best_delta = delta;
  });
  return {best, best_d2, best_delta};
}

void RelocTracker::Apply(WorldPoint q, WorldPoint pl, double rl, WorldPoint pr, double rr,
                         const Match& m, StepResult& result) {
  const TrackerParams& p = params_;
  if (m.track >= 0) {
    Track& t = tracks_[m.track];
    const double dox = t.ox - t.lox, doy = t.oy - t.loy;
    // Prediction with the gated heading correction, and the observed point nearest to it.
    double c = std::cos(t.theta0 + m.delta), s = std::sin(t.theta0 + m.delta);
    WorldPoint pred{t.lx + c * dox - s * doy, t.ly + s * dox + c * doy};
    WorldPoint qe = q;
    if (p.repeat_band_m > 0.0) qe = NearestInBands(pred, pl, rl, pr, rr, p.repeat_band_m);
    if (p.heading_memory > 0.0) {
      // Heading: rotation fit of the odometry track onto the observed points (EWMA sums).
      // The pair's own point, weighted by how sharply its circles cross (sin^2 of the angle
      // between the two ranges at it): glancing circles say little about the position.
      const double bx = q.x - t.bx0, by = q.y - t.by0;
      const double l1 = Hypot(q.x - pl.x, q.y - pl.y), l2 = Hypot(q.x - pr.x, q.y - pr.y);
      double w = 1.0;
      if (l1 > 1e-9 && l2 > 1e-9) {
        const double sg = ((q.x - pl.x) * (q.y - pr.y) - (q.y - pl.y) * (q.x - pr.x)) / (l1 * l2);
        w = std::max(0.1, sg * sg);
      }
      const double lam = p.heading_memory;
      t.sw = lam * t.sw + w;
      t.sax = lam * t.sax + w * t.ox;
      t.say = lam * t.say + w * t.oy;
      t.sbx = lam * t.sbx + w * bx;
      t.sby = lam * t.sby + w * by;
      t.sdot = lam * t.sdot + w * (t.ox * bx + t.oy * by);
      t.scross = lam * t.scross + w * (t.ox * by - t.oy * bx);
      t.saa = lam * t.saa + w * (t.ox * t.ox + t.oy * t.oy);
      const double dot_c = t.sdot - (t.sax * t.sbx + t.say * t.sby) / t.sw;
      const double cross_c = t.scross - (t.sax * t.sby - t.say * t.sbx) / t.sw;
      const double spread = std::max(0.0, t.saa - (t.sax * t.sax + t.say * t.say) / t.sw);
      t.theta0 = std::atan2(cross_c + t.prior_k * std::sin(t.prior_theta),
                            dot_c + t.prior_k * std::cos(t.prior_theta));
      t.sigma =
          std::max(p.min_heading_sigma_rad, p.position_sigma_m / std::sqrt(t.prior_k + spread));
      c = std::cos(t.theta0);
      s = std::sin(t.theta0);
      pred = {t.lx + c * dox - s * doy, t.ly + s * dox + c * doy};
    } else {
      t.theta0 += m.delta;
    }
    t.x = 0.5 * (pred.x + qe.x);
    t.y = 0.5 * (pred.y + qe.y);
    t.heading = Wrap(t.theta0 + t.oyaw);
    t.lx = t.x;
    t.ly = t.y;
    t.lox = t.ox;
    t.loy = t.oy;
    t.score += p.repeat_bonus;
    ++t.confirmations;
    t.pair_stamp = pair_stamp_;
    ++result.repeats;
    return;
  }
  if (!spawn_allowed_) return;
  // A new candidate needs a heading with the left node on its left and the right on its right.
  const HeadingArc arc = LeftRightHeadingArc(q, pl, pr);
  if (arc.half_width <= 1e-9) return;
  if (static_cast<int>(tracks_.size()) >= p.max_candidates) {
    result.truncated = true;
    return;
  }
  Track t{};
  t.x = t.lx = t.bx0 = q.x;
  t.y = t.ly = t.by0 = q.y;
  t.heading = t.theta0 = t.prior_theta = arc.center;
  const double prior_sigma = std::max(p.min_heading_sigma_rad, arc.half_width / std::sqrt(3.0));
  t.sigma = prior_sigma;
  t.prior_k = p.heading_prior_weight * (p.position_sigma_m / prior_sigma) *
              (p.position_sigma_m / prior_sigma);
  t.sw = 1.0;  // the first observed point: odometry (0, 0) at world offset (0, 0)
  t.score = p.initial_score;
  t.next = -1;
  t.pair_stamp = pair_stamp_;
  tracks_.push_back(t);
  HashInsert(static_cast<int>(tracks_.size()) - 1);
  ++result.new_candidates;
}

void RelocTracker::CollectPairs(CategoryId cl, double rl, CategoryId cr, double rr,
                                StepResult& result, double extra_slack) {
  const TrackerParams& p = params_;
  const auto& nodes = map_->nodes();
  pairs_.clear();
  const double lo = std::max(0.0, std::abs(rl - rr) - p.range_slack_m - extra_slack);
  const double hi = rl + rr + p.range_slack_m + extra_slack;
  const std::vector<int>& left_nodes = map_->NodesOf(cl);
  if (p.pair_search == PairSearch::kIndexed && !spawn_allowed_) {
    // Tracking: positions that repeat no candidate are dropped, so only pairs with both
    // nodes at about the observed distances from some candidate matter (any matching
    // position is within the match distance of the prediction, which is within the
    // heading gate's turn of the candidate). Cost: per candidate, not per node.
    const double reach = std::max(p.merge_distance_m, p.max_match_distance_m);
    const double lo2 = lo * lo, hi2 = hi * hi;
    for (const Track& t : tracks_) {
      const double lim = std::min(kPi, p.heading_gate_sigmas * t.sigma);
      const double slack = reach + Hypot(t.ox - t.lox, t.oy - t.loy) * lim;
      near_left_.clear();
      near_right_.clear();
      result.pairs_checked +=
          map_->ForEachInAnnulus(cl, t.x, t.y, rl - slack, rl + slack,
                                 [&](int i, double, double, double) { near_left_.push_back(i); });
      result.pairs_checked +=
          map_->ForEachInAnnulus(cr, t.x, t.y, rr - slack, rr + slack,
                                 [&](int j, double, double, double) { near_right_.push_back(j); });
      for (int i : near_left_) {
        for (int j : near_right_) {
          if (i == j) continue;
          const double dx = nodes[j].position.x - nodes[i].position.x;
          const double dy = nodes[j].position.y - nodes[i].position.y;
          const double d2 = dx * dx + dy * dy;
          if (d2 <= hi2 && d2 >= lo2) pairs_.emplace_back(i, j);
        }
      }
    }
    std::sort(pairs_.begin(), pairs_.end());
    pairs_.erase(std::unique(pairs_.begin(), pairs_.end()), pairs_.end());
  } else if (p.pair_search == PairSearch::kIndexed) {
    for (int i : left_nodes) {
      const WorldPoint pi = nodes[i].position;
      result.pairs_checked +=
          map_->ForEachInAnnulus(cr, pi.x, pi.y, lo, hi, [&](int j, double, double, double) {
            if (j != i) pairs_.emplace_back(i, j);
          });
    }
    std::sort(pairs_.begin(), pairs_.end());
  } else {
    const std::vector<int>& right_nodes = map_->NodesOf(cr);
    const double lo2 = lo * lo, hi2 = hi * hi;
    for (int i : left_nodes) {
      const WorldPoint pi = nodes[i].position;
      for (int j : right_nodes) {
        ++result.pairs_checked;
        if (j == i) continue;
        const double dx = nodes[j].position.x - pi.x, dy = nodes[j].position.y - pi.y;
        const double d2 = dx * dx + dy * dy;
        if (d2 > hi2 || d2 < lo2) continue;
        pairs_.emplace_back(i, j);
      }
    }
  }
}

void RelocTracker::ObserveBoth(CategoryId cl, double rl, CategoryId cr, double rr,
                               StepResult& result) {
  const TrackerParams& p = params_;
  const auto& nodes = map_->nodes();
  // Hash the moved candidates with cells as large as the widest search: the merge distance
  // plus the largest heading correction a candidate can get (its travel times its gate).
  double max_corr = 0.0;
  for (const Track& t : tracks_) {
    const double lim = std::min(kPi, p.heading_gate_sigmas * t.sigma);
    max_corr = std::max(max_corr, Hypot(t.ox - t.lox, t.oy - t.loy) * lim);
  }
  BuildHash(2.0 * (std::max(1.5 * p.merge_distance_m, p.max_match_distance_m) + max_corr));

  CollectPairs(cl, rl, cr, rr, result);
  result.pairs_kept = static_cast<std::int64_t>(pairs_.size());
  for (const auto& [i, j] : pairs_) {
    const WorldPoint pl = nodes[i].position, pr = nodes[j].position;
    const CircleIntersection ci = IntersectCircles(pl, rl, pr, rr, p.range_slack_m);
    ++pair_stamp_;
    Match matches[2];
    for (int k = 0; k < ci.count; ++k) matches[k] = FindMatch(ci.points[k], pl, rl, pr, rr);
    // The point nearer to its match goes first; the other may not repeat the same candidate.
    int order[2] = {0, 1};
    if (ci.count == 2 && matches[1].track >= 0 &&
        (matches[0].track < 0 || matches[1].d2 < matches[0].d2)) {
      order[0] = 1;
      order[1] = 0;
    }
    for (int n = 0; n < ci.count; ++n) {
      const int k = order[n];
      // The first point's candidate is now stamped: look again only if both wanted it.
      if (n == 1 && matches[k].track >= 0 && matches[k].track == matches[order[0]].track) {
        matches[k] = FindMatch(ci.points[k], pl, rl, pr, rr);
      }
      Apply(ci.points[k], pl, rl, pr, rr, matches[k], result);
    }
  }
}

bool RelocTracker::FilterRepeat(Track& t, std::optional<CategoryId> cl, double rl,
                                std::optional<CategoryId> cr, double rr, StepResult& result) {
  const TrackerParams& p = params_;
  const auto& nodes = map_->nodes();
  const double sr2 = p.range_sigma_m * p.range_sigma_m;
  const Sym3 pc = PredictedCovariance(t.ath, t.mx, t.my, t.qpos, t.qyaw,
                                      {t.pxx, t.pxy, t.pxt, t.pyy, t.pyt, t.ptt});
  const double reach = std::min(p.max_reach_m, std::sqrt(p.gate_chi2 * (pc[0] + pc[3] + sr2)));
  const double hc = std::cos(t.heading), hs = std::sin(t.heading);
  // 3 sigma of the position across the heading (n = (-hs, hc)), and of the heading.
  const double lateral_3sigma =
      3.0 * std::sqrt(std::max(0.0, hs * hs * pc[0] - 2.0 * hs * hc * pc[1] + hc * hc * pc[3]));
  const double heading_sin = std::sin(std::min(0.5 * kPi, p.heading_gate_sigmas * t.sigma));
  // Nodes of the category at about the observed distance, on the observed side: some pose
  // within 3 sigma (position moved sideways, heading turned) has the node on that side.
  auto gather = [&](CategoryId c, double r, bool left_side, std::vector<int>& out) {
    out.clear();
    const double side = left_side ? 1.0 : -1.0;
    auto consider = [&](int n, double dx, double dy) {
      const double along = hc * dx + hs * dy, lateral = hc * dy - hs * dx;  // left > 0
      if (side * lateral >= -(lateral_3sigma + std::abs(along) * heading_sin)) out.push_back(n);
    };
    if (p.pair_search == PairSearch::kIndexed) {
      result.pairs_checked +=
          map_->ForEachInAnnulus(c, t.x, t.y, r - reach, r + reach,
                                 [&](int n, double dx, double dy, double) { consider(n, dx, dy); });
    } else {
      const double lo = std::max(0.0, r - reach), hi = r + reach;
      for (int n : map_->NodesOf(c)) {
        ++result.pairs_checked;
        const double dx = nodes[n].position.x - t.x, dy = nodes[n].position.y - t.y;
        const double d2 = dx * dx + dy * dy;
        if (d2 >= lo * lo && d2 <= hi * hi) consider(n, dx, dy);
      }
      std::sort(out.begin(), out.end());
    }
  };
  if (cl)
    gather(*cl, rl, true, near_left_);
  else
    near_left_.clear();
  if (cr)
    gather(*cr, rr, false, near_right_);
  else
    near_right_.clear();

  int best_n = 0, best_nodes[2] = {-1, -1};
  double best = std::numeric_limits<double>::infinity();
  double u[2][2], nu[2], h;
  if (cl && cr) {
    for (int i : near_left_) {
      if (!RangeRow(t.x, t.y, nodes[i].position, u[0][0], u[0][1], h)) continue;
      nu[0] = rl - h;
      for (int j : near_right_) {
        if (j == i || !RangeRow(t.x, t.y, nodes[j].position, u[1][0], u[1][1], h)) continue;
        ++result.pairs_kept;
        nu[1] = rr - h;
        const double m = Mahalanobis(pc[0], pc[1], pc[3], 2, u, nu, sr2);
        if (m < best) {
          best = m;
          best_n = 2;
          best_nodes[0] = i;
          best_nodes[1] = j;
        }
      }
    }
  }
  bool left_alone = false;
  if (!(cl && cr)) {
    // One side observed: the best single node that fits.
    best = std::numeric_limits<double>::infinity();
    for (int s = 0; s < 2; ++s) {
      const std::vector<int>& near = s == 0 ? near_left_ : near_right_;
      for (int n : near) {
        if (!RangeRow(t.x, t.y, nodes[n].position, u[0][0], u[0][1], h)) continue;
        nu[0] = (s == 0 ? rl : rr) - h;
        const double m = Mahalanobis(pc[0], pc[1], pc[3], 1, u, nu, sr2);
        if (m < best) {
          best = m;
          best_n = 1;
          best_nodes[0] = n;
          left_alone = s == 0;
        }
      }
    }
  }
  if (!(best <= p.gate_chi2)) return false;
  t.last_left = best_n == 2 ? best_nodes[0] : -1;
  t.last_right = best_n == 2 ? best_nodes[1] : -1;
  t.fit += best;
  WorldPoint at[2];
  double z[2];
  for (int k = 0; k < best_n; ++k) at[k] = nodes[best_nodes[k]].position;
  if (best_n == 2) {
    z[0] = rl;
    z[1] = rr;
  } else {
    z[0] = left_alone ? rl : rr;
  }
  Sym3 cov{t.pxx, t.pxy, t.pxt, t.pyy, t.pyt, t.ptt};
  if (!IteratedUpdate(t.ax, t.ay, t.ath, cov, t.mx, t.my, t.myaw, t.qpos, t.qyaw, best_n, at, z,
                      sr2 + t.qpos)) {
    return false;
  }
  t.pxx = cov[0];
  t.pxy = cov[1];
  t.pxt = cov[2];
  t.pyy = cov[3];
  t.pyt = cov[4];
  t.ptt = std::max(cov[5], p.min_heading_sigma_rad * p.min_heading_sigma_rad);
  t.mx = t.my = t.myaw = t.qpos = t.qyaw = 0.0;
  t.x = t.ax;
  t.y = t.ay;
  t.heading = t.ath;
  t.sigma = std::sqrt(t.ptt);
  if (best_n == 2) MaybeForkMirror(t, at[0], at[1]);
  return true;
}

void RelocTracker::MaybeForkMirror(Track& t, WorldPoint a, WorldPoint b) {
  const TrackerParams& p = params_;
  if (!(p.mirror_fork_sigmas > 0.0) ||
      (t.fork_left == t.last_left && t.fork_right == t.last_right)) {
    return;
  }
  const double lx = b.x - a.x, ly = b.y - a.y, len = Hypot(lx, ly);
  if (len < 1e-6) return;
  const double nx = -ly / len, ny = lx / len;  // unit normal of the line a-b
  const double dist = (t.x - a.x) * nx + (t.y - a.y) * ny;
  const double var = nx * nx * t.pxx + 2.0 * nx * ny * t.pxy + ny * ny * t.pyy;
  if (dist * dist > p.mirror_fork_sigmas * p.mirror_fork_sigmas * var) return;
  // The mirror point fits both ranges as well as t does; it keeps t's heading (the one
  // the sides and the odometry so far allow) and t's covariance reflected.
  Track m = t;
  m.x = m.ax = t.x - 2.0 * dist * nx;
  m.y = m.ay = t.y - 2.0 * dist * ny;
  const double r00 = 1.0 - 2.0 * nx * nx, r01 = -2.0 * nx * ny, r11 = 1.0 - 2.0 * ny * ny;
  m.pxx = r00 * r00 * t.pxx + 2.0 * r00 * r01 * t.pxy + r01 * r01 * t.pyy;
  m.pxy = r00 * r01 * t.pxx + (r00 * r11 + r01 * r01) * t.pxy + r01 * r11 * t.pyy;
  m.pyy = r01 * r01 * t.pxx + 2.0 * r01 * r11 * t.pxy + r11 * r11 * t.pyy;
  m.pxt = r00 * t.pxt + r01 * t.pyt;
  m.pyt = r01 * t.pxt + r11 * t.pyt;
  if (t.fork_id == 0) t.fork_id = ++fork_stamp_;
  m.fork_id = t.fork_id;
  t.fork_left = m.fork_left = t.last_left;
  t.fork_right = m.fork_right = t.last_right;
  forks_.push_back(m);
}

void RelocTracker::FilterSpawn(CategoryId cl, double rl, CategoryId cr, double rr,
                               StepResult& result) {
  const TrackerParams& p = params_;
  const auto& nodes = map_->nodes();
  // Glancing seeds move each range by +-2 sigma: pairs whose circles miss by that much more
  // than the slack may still hold the truth.
  const double e = 2.0 * p.range_sigma_m;
  CollectPairs(cl, rl, cr, rr, result, p.glancing_sin > 0.0 ? 2.0 * e : 0.0);
  result.pairs_kept += static_cast<std::int64_t>(pairs_.size());
  BuildHash(2.0 * p.merge_distance_m);
  const double sr2 = p.range_sigma_m * p.range_sigma_m;
  const double prior = 1.0 / (p.initial_position_sigma_m * p.initial_position_sigma_m);
  for (const auto& [i, j] : pairs_) {
    const WorldPoint pl = nodes[i].position, pr = nodes[j].position;
    ++pair_stamp_;
    // The pair's points; where its circles cross at a glancing angle, also those of the
    // ranges moved by +-2 sigma: the true position may lie metres along the circles, and a
    // filter started at the far end of that stretch can settle on the mirror solution.
    struct Seed {
      WorldPoint q;
      double spacing;  // no new candidate within this of one made in this step [m]
    };
    Seed seeds[10];
    int num_seeds = 0;
    const CircleIntersection ci = IntersectCircles(pl, rl, pr, rr, p.range_slack_m);
    for (int k = 0; k < ci.count; ++k) {
      if (k == 1 && ci.points[1] == ci.points[0]) break;  // tangent or slack: one point
      seeds[num_seeds++] = {ci.points[k], 0.0};
    }
    if (p.glancing_sin > 0.0) {
      // Glancing where the circles cross at a shallow angle, or miss each other altogether.
      double u1x, u1y, u2x, u2y, h;
      bool glancing = num_seeds == 0;
      if (num_seeds > 0) {
        const WorldPoint q = seeds[0].q;
        glancing = RangeRow(q.x, q.y, pl, u1x, u1y, h) && RangeRow(q.x, q.y, pr, u2x, u2y, h) &&
                   std::abs(u1x * u2y - u1y * u2x) < p.glancing_sin;
      }
      if (glancing) {
        for (const auto& [a, b] : {std::pair{e, -e}, {-e, e}, {e, e}, {-e, -e}}) {
          const CircleIntersection cp = IntersectCircles(pl, rl + a, pr, rr + b, p.range_slack_m);
          for (int k = 0; k < cp.count; ++k) {
            if (k == 1 && cp.points[1] == cp.points[0]) break;
            seeds[num_seeds++] = {cp.points[k], p.glancing_spacing_m};
          }
        }
      }
    }
    for (int sd = 0; sd < num_seeds; ++sd) {
      const WorldPoint q = seeds[sd].q;
      const HeadingArc arc = LeftRightHeadingArc(q, pl, pr);
      if (arc.half_width <= 1e-9) continue;
      // A candidate repeated (or created) in this step near q with a fitting heading
      // already stands for it.
      // A candidate repeated by this pair in this step near q with a fitting heading
      // already stands for it (other pairs are other hypotheses; equal ones merge below).
      bool explained = false;
      ForEachHashedNear(q, p.merge_distance_m, [&](int n) {
        const Track& t = tracks_[n];
        if (explained || t.step_stamp != step_ || t.pair_stamp == pair_stamp_) return;
        if (t.last_left != i || t.last_right != j) return;
        if (Hypot(t.x - q.x, t.y - q.y) > p.merge_distance_m) return;
        explained = std::abs(Wrap(t.heading - arc.center)) <=
                    arc.half_width + p.heading_margin_rad + p.heading_gate_sigmas * t.sigma;
      });
      // Seeds of this pair closer than their spacing to an earlier one add nothing.
      for (int e = 0; e < sd && !explained; ++e) {
        explained = Hypot(seeds[e].q.x - q.x, seeds[e].q.y - q.y) < seeds[sd].spacing;
      }
      if (explained) continue;
      // Position: the prior plus the information of the two ranges at q.
      double jxx = prior, jxy = 0.0, jyy = prior, ux, uy, h;
      for (const WorldPoint c : {pl, pr}) {
        if (!RangeRow(q.x, q.y, c, ux, uy, h)) continue;
        jxx += ux * ux / sr2;
        jxy += ux * uy / sr2;
        jyy += uy * uy / sr2;
      }
      const double det = jxx * jyy - jxy * jxy;
      // Heading: one candidate per slice of the arc (a filter started far from the true
      // heading on a glancing fix may settle on a wrong one).
      const int slices =
          p.max_heading_slice_rad > 0.0
              ? std::max(1, static_cast<int>(
                                std::ceil(2.0 * arc.half_width / p.max_heading_slice_rad - 1e-9)))
              : 1;
      const double slice_half = arc.half_width / slices;
      for (int sl = 0; sl < slices; ++sl) {
        if (static_cast<int>(tracks_.size()) >= p.max_candidates) {
          result.truncated = true;
          return;
        }
        const double heading = Wrap(arc.center - arc.half_width + (2 * sl + 1) * slice_half);
        Track t{};
        t.fork_left = t.fork_right = -1;
        t.x = t.lx = t.bx0 = t.ax = q.x;
        t.y = t.ly = t.by0 = t.ay = q.y;
        t.heading = t.theta0 = t.prior_theta = t.ath = heading;
        t.sigma = std::max(p.min_heading_sigma_rad, slice_half / std::sqrt(3.0));
        t.pxx = jyy / det;
        t.pyy = jxx / det;
        t.pxy = -jxy / det;
        t.ptt = t.sigma * t.sigma;
        t.sw = 1.0;
        t.score = p.initial_score;
        t.next = -1;
        t.step_stamp = step_;
        t.pair_stamp = pair_stamp_;
        t.last_left = i;
        t.last_right = j;
        tracks_.push_back(t);
        HashInsert(static_cast<int>(tracks_.size()) - 1);
        ++result.new_candidates;
      }
    }
  }
}

void RelocTracker::FilterMergeDuplicates() {
  const TrackerParams& p = params_;
  const auto& nodes = map_->nodes();
  if (tracks_.size() < 2) return;
  BuildHash(2.0 * p.merge_distance_m);
  drop_.assign(tracks_.size(), 0);
  bool any = false;
  for (int k = 0; k < static_cast<int>(tracks_.size()); ++k) {
    if (drop_[k] || tracks_[k].step_stamp != step_ || tracks_[k].confirmations == 0) continue;
    ForEachHashedNear({tracks_[k].x, tracks_[k].y}, p.merge_distance_m, [&](int n) {
      Track& a = tracks_[k];
      const Track& b = tracks_[n];
      // Only estimates repeated in this step (no odometry pending; new ones are seeds).
      if (n <= k || drop_[n] || b.step_stamp != step_ || b.confirmations == 0) return;
      if (Hypot(a.x - b.x, a.y - b.y) > p.merge_distance_m) return;
      // Repeated by one pair from the two sides of its line: mirror hypotheses.
      if (a.last_left >= 0 && a.last_left == b.last_left && a.last_right == b.last_right &&
          OppositeSides(nodes[a.last_left].position, nodes[a.last_right].position, a, b)) {
        return;
      }
      // Twins of one fork are two hypotheses until their positions agree within two sigma;
      // then they merge weighted by how well each fitted its ranges since the fork (their
      // fits before it are equal), so a right twin is not dragged to a wrong one's side.
      double wb = 0.5;
      if (a.fork_id != 0 && a.fork_id == b.fork_id) {
        if (PositionMahalanobis2(a, b) > 4.0) return;
        wb = 1.0 / (1.0 + std::exp(std::clamp(0.5 * (b.fit - a.fit), -50.0, 50.0)));
      } else {
        // Headings the two filters can tell apart are two hypotheses (the mirror branches
        // where the vehicle crosses the line through its nodes), not one.
        const double dh = std::abs(Wrap(a.heading - b.heading));
        if (dh > p.heading_margin_rad || dh > std::max(0.05, 2.0 * std::sqrt(a.ptt + b.ptt))) {
          return;
        }
      }
      // One hypothesis: the two Gaussians' moments (equal weights but for twins), so the
      // merged filter still covers both headings until the next ranges choose.
      const double wa = 1.0 - wb;
      const double d[3] = {b.x - a.x, b.y - a.y, Wrap(b.heading - a.heading)};
      const Sym3 pa{a.pxx, a.pxy, a.pxt, a.pyy, a.pyt, a.ptt};
      const Sym3 pb{b.pxx, b.pxy, b.pxt, b.pyy, b.pyt, b.ptt};
      const int idx[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
      Sym3 pm;
      for (int e = 0; e < 6; ++e) {
        pm[e] = wa * pa[e] + wb * pb[e] + wa * wb * d[idx[e][0]] * d[idx[e][1]];
      }
      a.x = a.ax = a.x + wb * d[0];
      a.y = a.ay = a.y + wb * d[1];
      a.heading = a.ath = Wrap(a.heading + wb * d[2]);
      a.pxx = pm[0];
      a.pxy = pm[1];
      a.pxt = pm[2];
      a.pyy = pm[3];
      a.pyt = pm[4];
      a.ptt = pm[5];
      a.sigma = std::sqrt(a.ptt);
      a.score = std::max(a.score, b.score);
      a.confirmations = std::max(a.confirmations, b.confirmations);
      a.age = std::max(a.age, b.age);
      a.fit = std::min(a.fit, b.fit);
      drop_[n] = 1;
      any = true;
    });
  }
  if (!any) return;
  int w = 0;
  for (int k = 0; k < static_cast<int>(tracks_.size()); ++k) {
    if (!drop_[k]) tracks_[w++] = tracks_[k];
  }
  tracks_.resize(w);
}

void RelocTracker::FilterObserve(std::optional<CategoryId> cl, double rl,
                                 std::optional<CategoryId> cr, double rr, StepResult& result) {
  const TrackerParams& p = params_;
  forks_.clear();
  for (Track& t : tracks_) {
    if (!FilterRepeat(t, cl, rl, cr, rr, result)) continue;
    t.score += p.repeat_bonus;
    ++t.confirmations;
    t.step_stamp = step_;
    ++result.repeats;
  }
  // Twins of candidates that stand on the line through their node pair (FilterRepeat
  // queued them; both carry the pair as forked, so it forks them only once).
  for (Track& f : forks_) {
    if (static_cast<int>(tracks_.size()) >= p.max_candidates) {
      result.truncated = true;
      break;
    }
    f.score += p.repeat_bonus;
    ++f.confirmations;
    f.step_stamp = step_;
    tracks_.push_back(f);
    ++result.new_candidates;
  }

  if (spawn_allowed_ && cl && cr) {
    FilterSpawn(*cl, rl, *cr, rr, result);
  } else if (p.pair_search == PairSearch::kAllPairs && cl && cr) {
    // The reference: the paper enumerates every (left, right) pair at every step.
    CollectPairs(*cl, rl, *cr, rr, result);
    result.pairs_kept += static_cast<std::int64_t>(pairs_.size());
  }
  FilterMergeDuplicates();
}

void RelocTracker::ObserveOne(CategoryId c, double r, bool left_side, StepResult& result) {
  const TrackerParams& p = params_;
  const double side = left_side ? -0.5 * kPi : 0.5 * kPi;
  for (Track& t : tracks_) {
    // Where the candidate may be: its travel since the last repeat turned by up to the
    // heading gate (sampled), as a two-sided repeat would allow.
    const double dox = t.ox - t.lox, doy = t.oy - t.loy;
    const double travel = Hypot(dox, doy);
    const double lim = travel > 1e-9 ? std::min(kPi, p.heading_gate_sigmas * t.sigma) : 0.0;
    const int samples = lim * travel > 0.25 ? 9 : 1;
    bool found = false;
    for (int k = 0; k < samples && !found; ++k) {
      const double delta = samples == 1 ? 0.0 : -lim + 2.0 * lim * k / (samples - 1);
      double px = t.x, py = t.y;
      if (samples > 1) {
        const double cc = std::cos(t.theta0 + delta), ss = std::sin(t.theta0 + delta);
        px = t.lx + cc * dox - ss * doy;
        py = t.ly + ss * dox + cc * doy;
      }
      const double heading = t.heading + delta;
      result.pairs_checked += map_->ForEachInAnnulus(
          c, px, py, r - p.range_gate_m, r + p.range_gate_m,
          [&](int, double dx, double dy, double) {
            if (found) return;
            const double center = std::atan2(dy, dx) + side;
            found = std::abs(Wrap(heading - center)) <= 0.5 * kPi + p.heading_margin_rad;
          });
    }
    if (found) {
      t.score += p.repeat_bonus;
      ++t.confirmations;
      ++result.repeats;
    }
  }
}

absl::StatusOr<StepResult> RelocTracker::Step(const std::optional<Odometry>& odometry,
                                              const Observation& observation) {
  for (const auto* side : {&observation.left, &observation.right}) {
    if (side->has_value() && !((*side)->distance_m >= 0.0 && std::isfinite((*side)->distance_m))) {
      return absl::InvalidArgumentError(absl::StrCat(side == &observation.left ? "left" : "right",
                                                     " distance must be finite and >= 0"));
    }
  }
  if (odometry) {
    if (absl::Status st = Move(*odometry); !st.ok()) return st;
  }
  ++step_;
  StepResult result;
  result.step = step_;
  const NodeMap& m = map_->map();
  const bool has_l = observation.left.has_value(), has_r = observation.right.has_value();
  result.observation_used = has_l || has_r;
  if (result.observation_used) {
    std::optional<CategoryId> cl, cr;
    if (has_l) cl = m.FindCategory(observation.left->category);
    if (has_r) cr = m.FindCategory(observation.right->category);
    spawn_allowed_ = params_.spawn_every_step || tracks_.empty();
    if (params_.update == RepeatUpdate::kFilter) {
      if ((has_l && cl) || (has_r && cr)) {
        FilterObserve(has_l ? cl : std::nullopt, has_l ? observation.left->distance_m : 0.0,
                      has_r ? cr : std::nullopt, has_r ? observation.right->distance_m : 0.0,
                      result);
      }
    } else if (has_l && has_r) {
      if (cl && cr)
        ObserveBoth(*cl, observation.left->distance_m, *cr, observation.right->distance_m, result);
    } else if (has_l) {
      if (cl) ObserveOne(*cl, observation.left->distance_m, true, result);
    } else if (cr) {
      ObserveOne(*cr, observation.right->distance_m, false, result);
    }
    for (Track& t : tracks_) t.score -= params_.decay;
    tracks_.erase(
        std::remove_if(tracks_.begin(), tracks_.end(), [](const Track& t) { return t.score < 0; }),
        tracks_.end());
  }
  for (Track& t : tracks_) ++t.age;

  result.num_candidates = static_cast<int>(tracks_.size());
  result.converged = tracks_.size() == 1;
  auto better = [](const Track& a, const Track& b) {
    if (a.score != b.score) return a.score > b.score;
    return a.confirmations > b.confirmations;  // ties: the earlier (older) one wins
  };
  int best = -1, second = -1;
  for (int k = 0; k < static_cast<int>(tracks_.size()); ++k) {
    if (best < 0 || better(tracks_[k], tracks_[best])) {
      second = best;
      best = k;
    } else if (second < 0 || better(tracks_[k], tracks_[second])) {
      second = k;
    }
  }
  if (best >= 0) {
    result.best = ToCandidate(tracks_[best]);
    result.margin = tracks_[best].score - (second >= 0 ? tracks_[second].score : 0);
  }
  return result;
}

}  // namespace digmap::reloc
