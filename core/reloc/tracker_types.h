// The types both relocalization trackers share: observations, odometry, circle
// intersections, candidates, step results and the candidate rules (tracker.h has the
// trackers).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/grid/site_grid.h"
#include "core/reloc/node_index.h"

namespace digmap::reloc {

// The nearest environment node seen on one side of the vehicle.
struct SideObservation {
  std::string category;     // category name (as in the map)
  double distance_m = 0.0;  // distance from the vehicle to that node [m], >= 0
};

// One observation: the nearest node on the vehicle's left and on its right. Either side may
// be missing (nothing seen, or the detector missed it).
struct Observation {
  std::optional<SideObservation> left;
  std::optional<SideObservation> right;
};

// Motion since the previous step, in the previous pose's frame.
struct Odometry {
  double forward_m = 0.0;  // [m] along the previous heading
  double left_m = 0.0;     // [m] to the left of it
  double dyaw_rad = 0.0;   // [rad] heading change, counter-clockwise
};

// Circle intersections. points[0] lies left of the directed line c1 -> c2 (cross > 0),
// points[1] right of it. count: 0 (the circles do not meet, even with `slack_m`; concentric
// circles), 1 (tangent; or, with slack_m > 0, circles that miss or overlap by at most slack_m:
// the point on the line c1-c2 or its extension that splits the miss or overlap evenly; both
// entries hold it), 2.
struct CircleIntersection {
  int count = 0;
  std::array<WorldPoint, 2> points{};
};
[[nodiscard]] CircleIntersection IntersectCircles(WorldPoint c1, double r1, WorldPoint c2,
                                                  double r2, double slack_m = 0.0);

// Headings [rad] at which a vehicle at `p` has `left` strictly on its left and `right` on
// its right: the open arc center +- half_width. half_width <= 0: no such heading (both nodes
// in the same direction). The two mirror intersections of a pair always both have such an
// arc, mirrored: left/right alone does not choose between them; it fixes the heading each
// one implies (and with it how odometry moves it), and the next steps choose.
struct HeadingArc {
  double center = 0.0;
  double half_width = 0.0;
};
[[nodiscard]] HeadingArc LeftRightHeadingArc(WorldPoint p, WorldPoint left, WorldPoint right);

// How a candidate takes a position that repeats it: which tracker runs.
enum class RepeatUpdate {
  // The paper (MeanMergeTracker): the mean of the moved candidate and the pair's
  // intersection point, with gates and a heading fit.
  kMeanMerge,
  // An extended Kalman filter per candidate over (x, y, heading) (FilterTracker):
  // odometry predicts with its noise, the observed ranges update.
  kFilter,
};

enum class PairSearch {
  kIndexed,   // per-category grid: only pairs whose distance can meet the radii
  kAllPairs,  // the paper's enumeration of every (left, right) combination (reference)
};

// The rules both trackers share: how candidates are scored, spawned and merged.
struct CandidateParams {
  // Scoring (paper): a new candidate scores initial_score, a repeat adds repeat_bonus, every
  // step subtracts decay, a candidate below 0 is dropped.
  int initial_score = 4;
  int repeat_bonus = 3;
  int decay = 3;
  // The paper's "acceptable range": a new position within this distance of a candidate's
  // predicted position repeats it [m] (the filter: candidates closer than it may merge, and
  // a new position within it of a candidate its pair repeated adds none).
  double merge_distance_m = 3.0;
  // Circles that miss each other by at most this [m] give the point that splits the miss,
  // so range noise does not lose a vehicle lying near the line through its two nodes.
  // 0 = the paper's strict triangle relation |r1 - r2| <= d <= r1 + r2.
  double range_slack_m = 1.5;
  // Heading: the least heading sigma [rad]; a match may turn a candidate by up to
  // heading_gate_sigmas of its heading sigma; left/right consistency of a repeat allows
  // heading_margin_rad more (plus the gate).
  double min_heading_sigma_rad = 0.02;
  double heading_gate_sigmas = 3.0;
  double heading_margin_rad = 0.35;
  // true (the paper): positions that repeat no candidate become new candidates at every
  // step. false: only while there is no candidate (the first step, or after all died); the
  // candidates then only have to be confirmed, which converges on repetitive sites where
  // the same pair pattern recurs (alternating poles along a road) and would keep spawning.
  bool spawn_every_step = true;
  // Cap on candidates; further new positions of a step are not added (StepResult::truncated).
  int max_candidates = 200000;
  PairSearch pair_search = PairSearch::kIndexed;

  [[nodiscard]] absl::Status Validate() const;
};

// A position hypothesis.
struct Candidate {
  WorldPoint position;
  double heading = 0.0;         // [rad] counter-clockwise from east
  double heading_sigma = 0.0;   // [rad]
  double position_sigma = 0.0;  // [m] sqrt of the position variance's trace (kFilter; else 0)
  // Position covariance [m^2]: xx, xy, yy (kFilter; else zeros).
  std::array<double, 3> position_cov{};
  int score = 0;
  int confirmations = 0;  // repeats so far
  int age = 0;            // steps since it was created
};

struct StepResult {
  int step = 0;                   // 1-based count of Step calls
  bool observation_used = false;  // false: no side observed; candidates only moved
  int num_candidates = 0;
  bool converged = false;  // exactly one candidate remains
  // Best candidate: highest score, then most confirmations, then oldest. Empty when none.
  std::optional<Candidate> best;
  // best.score minus the second's score (best.score when it is alone; 0 when none).
  int margin = 0;
  // Work done: kAllPairs, node pairs whose distance was tested; kIndexed, nodes read from
  // the grid cells the queries touched.
  std::int64_t pairs_checked = 0;
  std::int64_t pairs_kept = 0;  // pairs that met the (slackened) triangle relation
  int new_candidates = 0;
  int repeats = 0;
  bool truncated = false;  // max_candidates reached
};

}  // namespace digmap::reloc
