// MeanMergeTracker: the paper's repeats by averaging.
#include "core/reloc/mean_merge_tracker.h"

#include <algorithm>
#include <cmath>

namespace digmap::reloc {
namespace {

using tracker_internal::Hypot;
using tracker_internal::kPi;
using tracker_internal::Wrap;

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

}  // namespace

absl::Status MeanMergeParams::Validate() const {
  if (absl::Status st = candidates.Validate(); !st.ok()) return st;
  auto pos = [](double v) { return std::isfinite(v) && v > 0.0; };
  auto nonneg = [](double v) { return std::isfinite(v) && v >= 0.0; };
  if (!nonneg(range_gate_m)) return absl::InvalidArgumentError("range_gate_m must be >= 0");
  if (!nonneg(repeat_band_m)) return absl::InvalidArgumentError("repeat_band_m must be >= 0");
  if (!nonneg(max_match_distance_m)) {
    return absl::InvalidArgumentError("max_match_distance_m must be >= 0");
  }
  if (!pos(position_sigma_m)) return absl::InvalidArgumentError("position_sigma_m must be > 0");
  if (!nonneg(heading_prior_weight)) {
    return absl::InvalidArgumentError("heading_prior_weight must be >= 0");
  }
  if (!(heading_memory >= 0.0 && heading_memory < 1.0)) {
    return absl::InvalidArgumentError("heading_memory must be in [0, 1)");
  }
  return absl::OkStatus();
}

absl::StatusOr<MeanMergeTracker> MeanMergeTracker::Create(std::shared_ptr<const RelocMap> map,
                                                          const MeanMergeParams& params) {
  if (absl::Status st = tracker_internal::CheckCreate(map.get(), params.Validate()); !st.ok()) {
    return st;
  }
  return MeanMergeTracker(std::move(map), params);
}

void MeanMergeTracker::MoveAll(const Odometry& o) {
  for (Hypothesis& t : hyps_) {
    const double c = std::cos(t.heading), s = std::sin(t.heading);
    t.x += c * o.forward_m - s * o.left_m;
    t.y += s * o.forward_m + c * o.left_m;
    const double co = std::cos(t.odo_yaw), so = std::sin(t.odo_yaw);
    t.odo_x += co * o.forward_m - so * o.left_m;
    t.odo_y += so * o.forward_m + co * o.left_m;
    t.odo_yaw += o.dyaw_rad;
    t.heading = Wrap(t.rotation + t.odo_yaw);
  }
}

Candidate MeanMergeTracker::ToCandidate(const Hypothesis& t) const {
  return Candidate{{t.x, t.y}, t.heading, t.heading_sigma, 0.0, {}, t.score, t.confirmations,
                   t.age};
}

MeanMergeTracker::Match MeanMergeTracker::FindMatch(WorldPoint q, WorldPoint pl, double rl,
                                                    WorldPoint pr, double rr) const {
  const MeanMergeParams& p = params_;
  const CandidateParams& rules = p.candidates;
  int best = -1;
  const double merge2 = rules.merge_distance_m * rules.merge_distance_m;
  double best_d2 = std::max(merge2, p.max_match_distance_m * p.max_match_distance_m);
  double best_delta = 0.0;
  // Cells are twice the search radius: the disc around q touches at most 2 x 2 of them.
  hash_.ForEachNear(q, 0.5 * hash_.cell(), [&](int k) {
    const Hypothesis& t = hyps_[k];
    if (t.pair_stamp == pair_stamp_) return;  // one repeat per pair and candidate
    double px = t.x, py = t.y, delta = 0.0;
    const double dox = t.odo_x - t.repeat_odo_x, doy = t.odo_y - t.repeat_odo_y;
    const double travel2 = dox * dox + doy * doy;
    {
      // Any turn keeps the prediction on the circle of radius |travel| around the last
      // repeat: reject cheaply when q is too far from that circle.
      const double ql2 =
          (q.x - t.repeat_x) * (q.x - t.repeat_x) + (q.y - t.repeat_y) * (q.y - t.repeat_y);
      const double gap = std::sqrt(ql2) - std::sqrt(travel2);
      if (gap * gap > best_d2) return;
    }
    if (travel2 > 1e-12) {
      // The travel since the last repeat may turn by up to the heading gate.
      // The turn that would put the prediction on q, shrunk by how much a travel this
      // short can say against the heading's uncertainty, and gated.
      const double lim = std::min(kPi, rules.heading_gate_sigmas * t.heading_sigma);
      const double raw = Wrap(std::atan2(q.y - t.repeat_y, q.x - t.repeat_x) -
                              std::atan2(doy, dox) - t.rotation);
      const double so = std::atan2(p.position_sigma_m, std::sqrt(travel2));
      delta = std::clamp(raw * t.heading_sigma * t.heading_sigma /
                             (t.heading_sigma * t.heading_sigma + so * so),
                         -lim, lim);
      const double c = std::cos(t.rotation + delta), s = std::sin(t.rotation + delta);
      px = t.repeat_x + c * dox - s * doy;
      py = t.repeat_y + s * dox + c * doy;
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
        arc.half_width + rules.heading_margin_rad + rules.heading_gate_sigmas * t.heading_sigma) {
      return;
    }
    best = k;
    best_d2 = d2;
    best_delta = delta;
  });
  return {best, best_d2, best_delta};
}

void MeanMergeTracker::Apply(WorldPoint q, WorldPoint pl, double rl, WorldPoint pr, double rr,
                             const Match& m, StepResult& result) {
  const MeanMergeParams& p = params_;
  const CandidateParams& rules = p.candidates;
  if (m.index >= 0) {
    Hypothesis& t = hyps_[m.index];
    const double dox = t.odo_x - t.repeat_odo_x, doy = t.odo_y - t.repeat_odo_y;
    // Prediction with the gated heading correction, and the observed point nearest to it.
    double c = std::cos(t.rotation + m.delta), s = std::sin(t.rotation + m.delta);
    WorldPoint pred{t.repeat_x + c * dox - s * doy, t.repeat_y + s * dox + c * doy};
    WorldPoint qe = q;
    if (p.repeat_band_m > 0.0) qe = NearestInBands(pred, pl, rl, pr, rr, p.repeat_band_m);
    if (p.heading_memory > 0.0) {
      // Heading: rotation fit of the odometry track onto the observed points (EWMA sums).
      // The pair's own point, weighted by how sharply its circles cross (sin^2 of the angle
      // between the two ranges at it): glancing circles say little about the position.
      const double bx = q.x - t.origin_x, by = q.y - t.origin_y;
      const double l1 = Hypot(q.x - pl.x, q.y - pl.y), l2 = Hypot(q.x - pr.x, q.y - pr.y);
      double w = 1.0;
      if (l1 > 1e-9 && l2 > 1e-9) {
        const double sg = ((q.x - pl.x) * (q.y - pr.y) - (q.y - pl.y) * (q.x - pr.x)) / (l1 * l2);
        w = std::max(0.1, sg * sg);
      }
      const double lam = p.heading_memory;
      RotationFit& f = t.fit;
      f.w = lam * f.w + w;
      f.ax = lam * f.ax + w * t.odo_x;
      f.ay = lam * f.ay + w * t.odo_y;
      f.bx = lam * f.bx + w * bx;
      f.by = lam * f.by + w * by;
      f.dot = lam * f.dot + w * (t.odo_x * bx + t.odo_y * by);
      f.cross = lam * f.cross + w * (t.odo_x * by - t.odo_y * bx);
      f.aa = lam * f.aa + w * (t.odo_x * t.odo_x + t.odo_y * t.odo_y);
      const double dot_c = f.dot - (f.ax * f.bx + f.ay * f.by) / f.w;
      const double cross_c = f.cross - (f.ax * f.by - f.ay * f.bx) / f.w;
      const double spread = std::max(0.0, f.aa - (f.ax * f.ax + f.ay * f.ay) / f.w);
      t.rotation = std::atan2(cross_c + t.prior_weight * std::sin(t.prior_rotation),
                              dot_c + t.prior_weight * std::cos(t.prior_rotation));
      t.heading_sigma = std::max(rules.min_heading_sigma_rad,
                                 p.position_sigma_m / std::sqrt(t.prior_weight + spread));
      c = std::cos(t.rotation);
      s = std::sin(t.rotation);
      pred = {t.repeat_x + c * dox - s * doy, t.repeat_y + s * dox + c * doy};
    } else {
      t.rotation += m.delta;
    }
    t.x = 0.5 * (pred.x + qe.x);
    t.y = 0.5 * (pred.y + qe.y);
    t.heading = Wrap(t.rotation + t.odo_yaw);
    t.repeat_x = t.x;
    t.repeat_y = t.y;
    t.repeat_odo_x = t.odo_x;
    t.repeat_odo_y = t.odo_y;
    t.score += rules.repeat_bonus;
    ++t.confirmations;
    t.pair_stamp = pair_stamp_;
    ++result.repeats;
    return;
  }
  if (!spawn_allowed_) return;
  // A new candidate needs a heading with the left node on its left and the right on its right.
  const HeadingArc arc = LeftRightHeadingArc(q, pl, pr);
  if (arc.half_width <= 1e-9) return;
  if (static_cast<int>(hyps_.size()) >= rules.max_candidates) {
    result.truncated = true;
    return;
  }
  Hypothesis t;
  t.x = t.repeat_x = t.origin_x = q.x;
  t.y = t.repeat_y = t.origin_y = q.y;
  t.heading = t.rotation = t.prior_rotation = arc.center;
  const double prior_sigma = std::max(rules.min_heading_sigma_rad, arc.half_width / std::sqrt(3.0));
  t.heading_sigma = prior_sigma;
  t.prior_weight = p.heading_prior_weight * (p.position_sigma_m / prior_sigma) *
                   (p.position_sigma_m / prior_sigma);
  t.fit.w = 1.0;  // the first observed point: odometry (0, 0) at world offset (0, 0)
  t.score = rules.initial_score;
  t.pair_stamp = pair_stamp_;
  hyps_.push_back(t);
  HashInsert(static_cast<int>(hyps_.size()) - 1);
  ++result.new_candidates;
}

void MeanMergeTracker::ObserveBoth(CategoryId cl, double rl, CategoryId cr, double rr,
                                   StepResult& result) {
  const MeanMergeParams& p = params_;
  const CandidateParams& rules = p.candidates;
  const auto& nodes = map_->nodes();
  // Hash the moved candidates with cells as large as the widest search: the merge distance
  // plus the largest heading correction a candidate can get (its travel times its gate).
  double max_corr = 0.0;
  for (const Hypothesis& t : hyps_) {
    const double lim = std::min(kPi, rules.heading_gate_sigmas * t.heading_sigma);
    max_corr = std::max(max_corr,
                        Hypot(t.odo_x - t.repeat_odo_x, t.odo_y - t.repeat_odo_y) * lim);
  }
  BuildHash(2.0 * (std::max(1.5 * rules.merge_distance_m, p.max_match_distance_m) + max_corr));

  // Tracking (no candidate can be added): only the pairs near a candidate, each disc as far
  // as a match may reach (the match distance plus the heading gate's turn of the travel).
  const std::vector<tracker_internal::SearchDisc>* around = nullptr;
  if (!spawn_allowed_) {
    const double reach = std::max(rules.merge_distance_m, p.max_match_distance_m);
    discs_.clear();
    for (const Hypothesis& t : hyps_) {
      const double lim = std::min(kPi, rules.heading_gate_sigmas * t.heading_sigma);
      discs_.push_back(
          {t.x, t.y, reach + Hypot(t.odo_x - t.repeat_odo_x, t.odo_y - t.repeat_odo_y) * lim});
    }
    around = &discs_;
  }
  tracker_internal::CollectPairs(*map_, cl, rl, cr, rr, rules.range_slack_m, 0.0,
                                 rules.pair_search, around, result, pairs_, near_left_,
                                 near_right_);
  result.pairs_kept = static_cast<std::int64_t>(pairs_.size());
  for (const auto& [i, j] : pairs_) {
    const WorldPoint pl = nodes[i].position, pr = nodes[j].position;
    const CircleIntersection ci = IntersectCircles(pl, rl, pr, rr, rules.range_slack_m);
    ++pair_stamp_;
    Match matches[2];
    for (int k = 0; k < ci.count; ++k) matches[k] = FindMatch(ci.points[k], pl, rl, pr, rr);
    // The point nearer to its match goes first; the other may not repeat the same candidate.
    int order[2] = {0, 1};
    if (ci.count == 2 && matches[1].index >= 0 &&
        (matches[0].index < 0 || matches[1].d2 < matches[0].d2)) {
      order[0] = 1;
      order[1] = 0;
    }
    for (int n = 0; n < ci.count; ++n) {
      const int k = order[n];
      // The first point's candidate is now stamped: look again only if both wanted it.
      if (n == 1 && matches[k].index >= 0 && matches[k].index == matches[order[0]].index) {
        matches[k] = FindMatch(ci.points[k], pl, rl, pr, rr);
      }
      Apply(ci.points[k], pl, rl, pr, rr, matches[k], result);
    }
  }
}

void MeanMergeTracker::ObserveOne(CategoryId c, double r, bool left_side, StepResult& result) {
  const MeanMergeParams& p = params_;
  const CandidateParams& rules = p.candidates;
  const double side = left_side ? -0.5 * kPi : 0.5 * kPi;
  for (Hypothesis& t : hyps_) {
    // Where the candidate may be: its travel since the last repeat turned by up to the
    // heading gate (sampled), as a two-sided repeat would allow.
    const double dox = t.odo_x - t.repeat_odo_x, doy = t.odo_y - t.repeat_odo_y;
    const double travel = Hypot(dox, doy);
    const double lim =
        travel > 1e-9 ? std::min(kPi, rules.heading_gate_sigmas * t.heading_sigma) : 0.0;
    const int samples = lim * travel > 0.25 ? 9 : 1;
    bool found = false;
    for (int k = 0; k < samples && !found; ++k) {
      const double delta = samples == 1 ? 0.0 : -lim + 2.0 * lim * k / (samples - 1);
      double px = t.x, py = t.y;
      if (samples > 1) {
        const double cc = std::cos(t.rotation + delta), ss = std::sin(t.rotation + delta);
        px = t.repeat_x + cc * dox - ss * doy;
        py = t.repeat_y + ss * dox + cc * doy;
      }
      const double heading = t.heading + delta;
      result.pairs_checked += map_->ForEachInAnnulus(
          c, px, py, r - p.range_gate_m, r + p.range_gate_m,
          [&](int, double dx, double dy, double) {
            if (found) return;
            const double center = std::atan2(dy, dx) + side;
            found = std::abs(Wrap(heading - center)) <= 0.5 * kPi + rules.heading_margin_rad;
          });
    }
    if (found) {
      t.score += rules.repeat_bonus;
      ++t.confirmations;
      ++result.repeats;
    }
  }
}

void MeanMergeTracker::Observe(std::optional<CategoryId> cl, double rl,
                               std::optional<CategoryId> cr, double rr, bool has_left,
                               bool has_right, StepResult& result) {
  if (has_left && has_right) {
    if (cl && cr) ObserveBoth(*cl, rl, *cr, rr, result);
  } else if (has_left) {
    if (cl) ObserveOne(*cl, rl, true, result);
  } else if (cr) {
    ObserveOne(*cr, rr, false, result);
  }
}

}  // namespace digmap::reloc
