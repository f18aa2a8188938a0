// FilterTracker: a Kalman filter per candidate.
#include "core/reloc/filter_tracker.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"

namespace digmap::reloc {
namespace {

using tracker_internal::Hypot;
using tracker_internal::kPi;
using tracker_internal::RangeRow;
using tracker_internal::Wrap;
using tracker_internal::Sym3;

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

// The covariance of a prediction: the estimate's (at heading `heading`) moved by the
// odometry (odo_x, odo_y) in its frame, plus the odometry's variances.
Sym3 PredictedCovariance(double heading, double odo_x, double odo_y, double var_pos,
                         double var_yaw, const Sym3& p) {
  const double c = std::cos(heading), s = std::sin(heading);
  return Propagate(p, c * odo_x - s * odo_y, s * odo_x + c * odo_y, var_pos, var_yaw);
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

// Whether the positions of a and b lie strictly on opposite sides of the line u-v.
template <typename T>
bool OppositeSides(WorldPoint u, WorldPoint v, const T& a, const T& b) {
  const double lx = v.x - u.x, ly = v.y - u.y;
  const double sa = lx * (a.y - u.y) - ly * (a.x - u.x);
  const double sb = lx * (b.y - u.y) - ly * (b.x - u.x);
  return sa * sb < 0.0;
}

// Squared Mahalanobis distance between the positions of a and b under the sum of their
// position covariances.
template <typename T>
double PositionMahalanobis2(const T& a, const T& b) {
  const double sxx = a.cov[0] + b.cov[0], sxy = a.cov[1] + b.cov[1], syy = a.cov[3] + b.cov[3];
  const double det = sxx * syy - sxy * sxy;
  if (!(det > 1e-18)) return std::numeric_limits<double>::infinity();
  const double dx = a.x - b.x, dy = a.y - b.y;
  return (syy * dx * dx - 2.0 * sxy * dx * dy + sxx * dy * dy) / det;
}

}  // namespace

absl::Status FilterParams::Validate() const {
  if (absl::Status st = candidates.Validate(); !st.ok()) return st;
  auto pos = [](double v) { return std::isfinite(v) && v > 0.0; };
  auto nonneg = [](double v) { return std::isfinite(v) && v >= 0.0; };
  if (!pos(range_sigma_m)) return absl::InvalidArgumentError("range_sigma_m must be > 0");
  if (!pos(gate_chi2)) return absl::InvalidArgumentError("gate_chi2 must be > 0");
  if (!nonneg(odometry_sigma_m) || !nonneg(odometry_yaw_sigma_rad) ||
      !nonneg(odometry_sigma_fraction)) {
    return absl::InvalidArgumentError("odometry sigmas must be >= 0");
  }
  if (!pos(initial_position_sigma_m)) {
    return absl::InvalidArgumentError("initial_position_sigma_m must be > 0");
  }
  if (!pos(max_reach_m)) return absl::InvalidArgumentError("max_reach_m must be > 0");
  if (!nonneg(max_heading_slice_rad)) {
    return absl::InvalidArgumentError("max_heading_slice_rad must be >= 0");
  }
  if (!nonneg(glancing_sin) || !nonneg(glancing_spacing_m)) {
    return absl::InvalidArgumentError("glancing_sin and glancing_spacing_m must be >= 0");
  }
  if (!nonneg(mirror_fork_sigmas)) {
    return absl::InvalidArgumentError("mirror_fork_sigmas must be >= 0");
  }
  return absl::OkStatus();
}

absl::StatusOr<FilterTracker> FilterTracker::Create(std::shared_ptr<const RelocMap> map,
                                                    const FilterParams& params) {
  if (absl::Status st = tracker_internal::CheckCreate(map.get(), params.Validate()); !st.ok()) {
    return st;
  }
  return FilterTracker(std::move(map), params);
}

void FilterTracker::MoveAll(const Odometry& o) {
  const FilterParams& p = params_;
  const double st = p.odometry_sigma_m + p.odometry_sigma_fraction * Hypot(o.forward_m, o.left_m);
  const double sy = p.odometry_yaw_sigma_rad + p.odometry_sigma_fraction * std::abs(o.dyaw_rad);
  for (Hypothesis& h : hyps_) {
    const double c = std::cos(h.odo_yaw), s = std::sin(h.odo_yaw);
    h.odo_x += c * o.forward_m - s * o.left_m;
    h.odo_y += s * o.forward_m + c * o.left_m;
    h.odo_yaw += o.dyaw_rad;
    h.odo_var_pos += st * st;
    h.odo_var_yaw += sy * sy;
    const double ca = std::cos(h.est_heading), sa = std::sin(h.est_heading);
    h.x = h.est_x + ca * h.odo_x - sa * h.odo_y;
    h.y = h.est_y + sa * h.odo_x + ca * h.odo_y;
    h.heading = Wrap(h.est_heading + h.odo_yaw);
    h.heading_sigma = std::sqrt(h.cov[5] + h.odo_var_yaw);
  }
}

Candidate FilterTracker::ToCandidate(const Hypothesis& h) const {
  Candidate c{{h.x, h.y}, h.heading, h.heading_sigma, 0.0, {}, h.score, h.confirmations, h.age};
  const Sym3 pc = PredictedCovariance(h.est_heading, h.odo_x, h.odo_y, h.odo_var_pos,
                                      h.odo_var_yaw, h.cov);
  c.position_sigma = std::sqrt(pc[0] + pc[3]);
  c.position_cov = {pc[0], pc[1], pc[3]};
  return c;
}

bool FilterTracker::Repeat(Hypothesis& t, std::optional<CategoryId> cl, double rl,
                           std::optional<CategoryId> cr, double rr, StepResult& result) {
  const FilterParams& p = params_;
  const auto& nodes = map_->nodes();
  const double sr2 = p.range_sigma_m * p.range_sigma_m;
  const Sym3 pc = PredictedCovariance(t.est_heading, t.odo_x, t.odo_y, t.odo_var_pos,
                                      t.odo_var_yaw, t.cov);
  const double reach = std::min(p.max_reach_m, std::sqrt(p.gate_chi2 * (pc[0] + pc[3] + sr2)));
  const double hc = std::cos(t.heading), hs = std::sin(t.heading);
  // 3 sigma of the position across the heading (n = (-hs, hc)), and of the heading.
  const double lateral_3sigma =
      3.0 * std::sqrt(std::max(0.0, hs * hs * pc[0] - 2.0 * hs * hc * pc[1] + hc * hc * pc[3]));
  const double heading_sin =
      std::sin(std::min(0.5 * kPi, p.candidates.heading_gate_sigmas * t.heading_sigma));
  // Nodes of the category at about the observed distance, on the observed side: some pose
  // within 3 sigma (position moved sideways, heading turned) has the node on that side.
  auto gather = [&](CategoryId c, double r, bool left_side, std::vector<int>& out) {
    out.clear();
    const double side = left_side ? 1.0 : -1.0;
    auto consider = [&](int n, double dx, double dy) {
      const double along = hc * dx + hs * dy, lateral = hc * dy - hs * dx;  // left > 0
      if (side * lateral >= -(lateral_3sigma + std::abs(along) * heading_sin)) out.push_back(n);
    };
    if (p.candidates.pair_search == PairSearch::kIndexed) {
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
  Sym3 cov = t.cov;
  if (!IteratedUpdate(t.est_x, t.est_y, t.est_heading, cov, t.odo_x, t.odo_y, t.odo_yaw,
                      t.odo_var_pos, t.odo_var_yaw, best_n, at, z, sr2 + t.odo_var_pos)) {
    return false;
  }
  t.cov = cov;
  t.cov[5] = std::max(cov[5], p.candidates.min_heading_sigma_rad * p.candidates.min_heading_sigma_rad);
  t.odo_x = t.odo_y = t.odo_yaw = t.odo_var_pos = t.odo_var_yaw = 0.0;
  t.x = t.est_x;
  t.y = t.est_y;
  t.heading = t.est_heading;
  t.heading_sigma = std::sqrt(t.cov[5]);
  if (best_n == 2) MaybeForkMirror(t, at[0], at[1]);
  return true;
}

void FilterTracker::MaybeForkMirror(Hypothesis& t, WorldPoint a, WorldPoint b) {
  const FilterParams& p = params_;
  if (!(p.mirror_fork_sigmas > 0.0) ||
      (t.fork_left == t.last_left && t.fork_right == t.last_right)) {
    return;
  }
  const double lx = b.x - a.x, ly = b.y - a.y, len = Hypot(lx, ly);
  if (len < 1e-6) return;
  const double nx = -ly / len, ny = lx / len;  // unit normal of the line a-b
  const double dist = (t.x - a.x) * nx + (t.y - a.y) * ny;
  const double var = nx * nx * t.cov[0] + 2.0 * nx * ny * t.cov[1] + ny * ny * t.cov[3];
  if (dist * dist > p.mirror_fork_sigmas * p.mirror_fork_sigmas * var) return;
  // The mirror point fits both ranges as well as t does; it keeps t's heading (the one
  // the sides and the odometry so far allow) and t's covariance reflected.
  Hypothesis m = t;
  m.x = m.est_x = t.x - 2.0 * dist * nx;
  m.y = m.est_y = t.y - 2.0 * dist * ny;
  const double r00 = 1.0 - 2.0 * nx * nx, r01 = -2.0 * nx * ny, r11 = 1.0 - 2.0 * ny * ny;
  m.cov[0] = r00 * r00 * t.cov[0] + 2.0 * r00 * r01 * t.cov[1] + r01 * r01 * t.cov[3];
  m.cov[1] = r00 * r01 * t.cov[0] + (r00 * r11 + r01 * r01) * t.cov[1] + r01 * r11 * t.cov[3];
  m.cov[3] = r01 * r01 * t.cov[0] + 2.0 * r01 * r11 * t.cov[1] + r11 * r11 * t.cov[3];
  m.cov[2] = r00 * t.cov[2] + r01 * t.cov[4];
  m.cov[4] = r01 * t.cov[2] + r11 * t.cov[4];
  if (t.fork_id == 0) t.fork_id = ++fork_stamp_;
  m.fork_id = t.fork_id;
  t.fork_left = m.fork_left = t.last_left;
  t.fork_right = m.fork_right = t.last_right;
  forks_.push_back(m);
}

void FilterTracker::Spawn(CategoryId cl, double rl, CategoryId cr, double rr,
                          StepResult& result) {
  const FilterParams& p = params_;
  const CandidateParams& rules = p.candidates;
  const auto& nodes = map_->nodes();
  // Glancing seeds move each range by +-2 sigma: pairs whose circles miss by that much more
  // than the slack may still hold the truth.
  const double e = 2.0 * p.range_sigma_m;
  tracker_internal::CollectPairs(*map_, cl, rl, cr, rr, rules.range_slack_m,
                                 p.glancing_sin > 0.0 ? 2.0 * e : 0.0, rules.pair_search, nullptr,
                                 result, pairs_, near_left_, near_right_);
  result.pairs_kept += static_cast<std::int64_t>(pairs_.size());
  BuildHash(2.0 * rules.merge_distance_m);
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
    const CircleIntersection ci = IntersectCircles(pl, rl, pr, rr, rules.range_slack_m);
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
          const CircleIntersection cp =
              IntersectCircles(pl, rl + a, pr, rr + b, rules.range_slack_m);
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
      // A candidate repeated by this pair in this step near q with a fitting heading
      // already stands for it (other pairs are other hypotheses; equal ones merge below).
      bool explained = false;
      hash_.ForEachNear(q, rules.merge_distance_m, [&](int n) {
        const Hypothesis& t = hyps_[n];
        if (explained || t.step_stamp != step_ || t.pair_stamp == pair_stamp_) return;
        if (t.last_left != i || t.last_right != j) return;
        if (Hypot(t.x - q.x, t.y - q.y) > rules.merge_distance_m) return;
        explained = std::abs(Wrap(t.heading - arc.center)) <=
                    arc.half_width + rules.heading_margin_rad +
                        rules.heading_gate_sigmas * t.heading_sigma;
      });
      // Seeds of this pair closer than their spacing to an earlier one add nothing.
      for (int k = 0; k < sd && !explained; ++k) {
        explained = Hypot(seeds[k].q.x - q.x, seeds[k].q.y - q.y) < seeds[sd].spacing;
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
        if (static_cast<int>(hyps_.size()) >= rules.max_candidates) {
          result.truncated = true;
          return;
        }
        const double heading = Wrap(arc.center - arc.half_width + (2 * sl + 1) * slice_half);
        Hypothesis t;
        t.x = t.est_x = q.x;
        t.y = t.est_y = q.y;
        t.heading = t.est_heading = heading;
        t.heading_sigma = std::max(rules.min_heading_sigma_rad, slice_half / std::sqrt(3.0));
        t.cov[0] = jyy / det;
        t.cov[3] = jxx / det;
        t.cov[1] = -jxy / det;
        t.cov[5] = t.heading_sigma * t.heading_sigma;
        t.score = rules.initial_score;
        t.step_stamp = step_;
        t.pair_stamp = pair_stamp_;
        t.last_left = i;
        t.last_right = j;
        hyps_.push_back(t);
        HashInsert(static_cast<int>(hyps_.size()) - 1);
        ++result.new_candidates;
      }
    }
  }
}

void FilterTracker::MergeDuplicates() {
  const CandidateParams& rules = params_.candidates;
  const auto& nodes = map_->nodes();
  if (hyps_.size() < 2) return;
  BuildHash(2.0 * rules.merge_distance_m);
  drop_.assign(hyps_.size(), 0);
  bool any = false;
  for (int k = 0; k < static_cast<int>(hyps_.size()); ++k) {
    if (drop_[k] || hyps_[k].step_stamp != step_ || hyps_[k].confirmations == 0) continue;
    hash_.ForEachNear({hyps_[k].x, hyps_[k].y}, rules.merge_distance_m, [&](int n) {
      Hypothesis& a = hyps_[k];
      const Hypothesis& b = hyps_[n];
      // Only estimates repeated in this step (no odometry pending; new ones are seeds).
      if (n <= k || drop_[n] || b.step_stamp != step_ || b.confirmations == 0) return;
      if (Hypot(a.x - b.x, a.y - b.y) > rules.merge_distance_m) return;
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
        if (dh > rules.heading_margin_rad ||
            dh > std::max(0.05, 2.0 * std::sqrt(a.cov[5] + b.cov[5]))) {
          return;
        }
      }
      // One hypothesis: the two Gaussians' moments (equal weights but for twins), so the
      // merged filter still covers both headings until the next ranges choose.
      const double wa = 1.0 - wb;
      const double d[3] = {b.x - a.x, b.y - a.y, Wrap(b.heading - a.heading)};
      const Sym3& pa = a.cov;
      const Sym3& pb = b.cov;
      const int idx[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
      Sym3 pm;
      for (int e = 0; e < 6; ++e) {
        pm[e] = wa * pa[e] + wb * pb[e] + wa * wb * d[idx[e][0]] * d[idx[e][1]];
      }
      a.x = a.est_x = a.x + wb * d[0];
      a.y = a.est_y = a.y + wb * d[1];
      a.heading = a.est_heading = Wrap(a.heading + wb * d[2]);
      a.cov = pm;
      a.heading_sigma = std::sqrt(a.cov[5]);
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
  for (int k = 0; k < static_cast<int>(hyps_.size()); ++k) {
    if (!drop_[k]) hyps_[w++] = hyps_[k];
  }
  hyps_.resize(w);
}

void FilterTracker::Observe(std::optional<CategoryId> cl, double rl, std::optional<CategoryId> cr,
                            double rr, bool /*has_left*/, bool /*has_right*/,
                            StepResult& result) {
  // A side whose category the map lacks matches no node; with neither, nothing happens.
  if (!cl && !cr) return;
  const CandidateParams& rules = params_.candidates;
  forks_.clear();
  for (Hypothesis& t : hyps_) {
    if (!Repeat(t, cl, rl, cr, rr, result)) continue;
    t.score += rules.repeat_bonus;
    ++t.confirmations;
    t.step_stamp = step_;
    ++result.repeats;
  }
  // Twins of candidates that stand on the line through their node pair (Repeat queued
  // them; both carry the pair as forked, so it forks them only once).
  for (Hypothesis& f : forks_) {
    if (static_cast<int>(hyps_.size()) >= rules.max_candidates) {
      result.truncated = true;
      break;
    }
    f.score += rules.repeat_bonus;
    ++f.confirmations;
    f.step_stamp = step_;
    hyps_.push_back(f);
    ++result.new_candidates;
  }

  if (spawn_allowed_ && cl && cr) {
    Spawn(*cl, rl, *cr, rr, result);
  } else if (rules.pair_search == PairSearch::kAllPairs && cl && cr) {
    // The reference: the paper enumerates every (left, right) pair at every step.
    tracker_internal::CollectPairs(*map_, *cl, rl, *cr, rr, rules.range_slack_m, 0.0,
                                   rules.pair_search, nullptr, result, pairs_, near_left_,
                                   near_right_);
    result.pairs_kept += static_cast<std::int64_t>(pairs_.size());
  }
  MergeDuplicates();
}

}  // namespace digmap::reloc
