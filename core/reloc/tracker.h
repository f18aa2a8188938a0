// Relocalization in a sparse semantic map by circle intersections (sparse-map paper, 4.2).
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

// How a candidate takes a position that repeats it.
enum class RepeatUpdate {
  // The paper: the mean of the moved candidate and the pair's intersection point, with the
  // gates and the heading fit below (merge_distance_m ... heading_margin_rad).
  kMeanMerge,
  // An extended Kalman filter per candidate over (x, y, heading): odometry predicts with
  // its noise, the observed ranges update with range_sigma_m. A node pair (or one node)
  // repeats a candidate when its ranges fit the prediction within the Mahalanobis gate;
  // glancing circle intersections then weigh as little as they say.
  kFilter,
};

enum class PairSearch {
  kIndexed,   // per-category grid: only pairs whose distance can meet the radii
  kAllPairs,  // the paper's enumeration of every (left, right) combination (reference)
};

struct TrackerParams {
  // Scoring (paper): a new candidate scores initial_score, a repeat adds repeat_bonus, every
  // step subtracts decay, a candidate below 0 is dropped.
  int initial_score = 4;
  int repeat_bonus = 3;
  int decay = 3;
  // The paper's "acceptable range": a new position within this distance of a candidate's
  // predicted position repeats it [m].
  double merge_distance_m = 3.0;
  // A new position farther than merge_distance_m but within this [m] still repeats a
  // candidate whose predicted position explains both observed distances to within
  // range_gate_m: where the two circles meet at a glancing angle, range noise moves their
  // points far along the circles while the true position still fits both ranges.
  // <= merge_distance_m turns this off (the paper's rule alone).
  double max_match_distance_m = 6.0;
  // Observed distances are trusted to this [m] (about 3 sigma of the range noise plus the
  // odometry drift of a step): the gate above, and the one-sided confirmation (a node of the
  // category within this of the observed distance, on the observed side).
  double range_gate_m = 2.0;
  // Circles that miss each other by at most this [m] give the point that splits the miss,
  // so range noise does not lose a vehicle lying near the line through its two nodes.
  // 0 = the paper's strict triangle relation |r1 - r2| <= d <= r1 + r2.
  double range_slack_m = 1.5;
  // A repeat averages the candidate's prediction with the point nearest to it that lies
  // within this band [m] of both observed circles (the pair's intersection when the geometry
  // is sharp; the prediction itself when it already fits, where glancing circles put their
  // intersections metres away). 0 = with the pair's intersection point itself (the paper).
  double repeat_band_m = 0.5;
  // Heading. A candidate carries the rotation from its odometry frame (the integrated
  // odometry since it was created) to the world. A new candidate takes the middle of its
  // left/right heading arc (uncertainty half_width / sqrt(3), at least
  // min_heading_sigma_rad) as a prior; every repeat refits the rotation that maps its
  // odometry track onto its observed positions (least squares, older points weighted down
  // by heading_memory per repeat; position_sigma_m per point against the prior). A match
  // may turn the travel since the last repeat by up to heading_gate_sigmas sigma.
  // heading_memory = 0: no fit; the gated correction is kept as is.
  double min_heading_sigma_rad = 0.02;
  double heading_gate_sigmas = 3.0;
  double position_sigma_m = 1.0;
  double heading_memory = 0.9;
  // Weight of the arc prior against the fit (1 = as its sigma says; the arc's middle is a
  // poor guess where both nodes lie ahead or behind).
  double heading_prior_weight = 0.25;
  // Slack on the left/right consistency of a repeat: the candidate's heading (turned as
  // above) must lie in the left/right arc at its predicted position, widened by this [rad]
  // plus heading_gate_sigmas times its heading sigma (an unknown heading cannot contradict).
  double heading_margin_rad = 0.35;
  // true (the paper): positions that repeat no candidate become new candidates at every
  // step. false: only while there is no candidate (the first step, or after all died); the
  // candidates then only have to be confirmed, which converges on repetitive sites where
  // the same pair pattern recurs (alternating poles along a road) and would keep spawning.
  bool spawn_every_step = true;
  // The library default and digmapd's: kFilter (docs/relocalization.md has both measured).
  // Of the parameters above, kFilter uses merge_distance_m (repeated candidates closer than
  // it with headings within heading_margin_rad and telling-apart distance merge, by moments;
  // a new position within it of a candidate this pair repeated adds none),
  // min_heading_sigma_rad (a floor on the heading sigma), heading_gate_sigmas (heading
  // slack of the left/right checks), range_slack_m; the others are kMeanMerge's.
  RepeatUpdate update = RepeatUpdate::kFilter;
  // kFilter: range noise sigma [m]; the squared Mahalanobis gate of a repeat (both ranges
  // jointly, or one); odometry noise per step: sigma = odometry_sigma_m + fraction * travel
  // on each axis, and odometry_yaw_sigma_rad + fraction * |turn| on the heading; the
  // position prior of a new candidate before its two ranges [m] (its heading prior is the
  // left/right arc, as above); the widest search around a prediction [m].
  double range_sigma_m = 0.3;
  double gate_chi2 = 25.0;
  double odometry_sigma_m = 0.05;
  double odometry_yaw_sigma_rad = 0.005;
  double odometry_sigma_fraction = 0.02;
  double initial_position_sigma_m = 5.0;
  double max_reach_m = 25.0;
  // kFilter: a new position gets one candidate per slice of its left/right heading arc no
  // wider than this [rad] (0: one candidate at the arc's middle, as the paper).
  double max_heading_slice_rad = 0.8;
  // kFilter: where the pair's circles cross at an angle whose sine is below glancing_sin,
  // the intersections of the ranges moved by +-2 range sigma seed candidates as well, at
  // least glancing_spacing_m from those of this step (0: off).
  double glancing_sin = 0.5;
  double glancing_spacing_m = 1.5;
  // kFilter: a candidate repeated by a (left, right) pair whose estimate lies within this
  // many sigma of the line through the two nodes gets a twin mirrored across that line,
  // once per pair. There the two ranges cannot tell the sides of the line apart (the
  // circles are tangent), and a single filter that happens to sit on the wrong side follows
  // the mirror branch once the vehicle moves off the line (0: off).
  double mirror_fork_sigmas = 3.0;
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

// One vehicle's relocalization. Not thread-safe (SessionManager serializes per session).
//
// Step with kFilter:
//  1. odometry moves every candidate and grows its covariance;
//  2. every candidate takes, among the nodes of the observed categories at about the observed
//     distances on the observed sides (widened by its position and heading uncertainty), the
//     (left, right) pair -- or with one side observed, the node -- whose ranges fit its
//     prediction best; within gate_chi2 that is a repeat: an iterated (Gauss-Newton) update
//     of its pose at the last repeat through the odometry since, +repeat_bonus; a repeat
//     within mirror_fork_sigmas of the line through its pair adds a twin mirrored across
//     that line (once per candidate and pair);
//  3. new candidates (spawn_every_step, or none left): the pairs' circle intersections (and
//     glancing seeds) that no candidate repeated by the same pair explains, one per heading
//     slice, initial_score; repeated candidates that became one merge (by moments; twins
//     once within 2 sigma of each other, weighted by their fits since the fork; never two
//     that one pair repeated from the two sides of its line);
//  4. every score -= decay; candidates below 0 are dropped. No side observed: step 1 only.
//
// Step with kMeanMerge (paper, 4.2, plus the brief's rules):
//  1. odometry moves every candidate (forward/left in its own heading, heading += dyaw);
//  2. both sides observed: every (left node, right node) pair of the observed categories
//     whose distance d meets |r_l - r_r| - slack <= d <= r_l + r_r + slack yields its circle
//     intersections (each ordered pair once, processed in (left, right) map order; with
//     equal categories both assignments of an unordered pair occur: up to four positions).
//     Pairs come from the per-category grid: around every node of the left category, the
//     right-category nodes in the annulus [|r_l - r_r|, r_l + r_r] (+- slack); when no new
//     candidate can be added (spawn_every_step false and candidates exist), only around the
//     candidates, so the step costs O(candidates) instead of O(nodes).
//     Left/right and heading: at a position p the headings with the left node on the left
//     and the right node on the right form an arc (LeftRightHeadingArc). The two mirror
//     intersections of a pair both have one (mirrored), so left/right cannot pick one of
//     them without a heading: it fixes the heading each implies, which odometry then turns
//     into different motion, and the following steps drop the wrong one.
//     Each position repeats the nearest candidate (present, or added earlier in this step)
//     whose prediction lies within merge_distance_m of it, or within max_match_distance_m
//     while explaining both ranges to range_gate_m, and whose heading agrees with the arc
//     at its prediction; a candidate is repeated at most once per pair, and of a pair's two
//     points the nearer to its match goes first. A repeat: position = mean of prediction and
//     new point (see repeat_band_m), heading refit, +repeat_bonus. Otherwise the position
//     becomes a new candidate with initial_score (spawn_every_step, or no candidates yet);
//     one side observed: no positions (a circle has no points); a candidate with a node of
//     that category at the observed distance (range_gate_m) on that side, for some heading
//     within its gate, gets +repeat_bonus;
//     no side observed: stop here, scores unchanged (else the true candidate decays away);
//  3. every score -= decay; candidates below 0 are dropped.
// A category the map lacks matches no node. Deterministic for equal inputs.
class RelocTracker {
 public:
  // INVALID_ARGUMENT for bad params or a null map.
  [[nodiscard]] static absl::StatusOr<RelocTracker> Create(std::shared_ptr<const RelocMap> map,
                                                           const TrackerParams& params = {});

  // `odometry`: motion since the previous step (ignored on the first step when absent).
  // INVALID_ARGUMENT for non-finite odometry or a negative / non-finite distance.
  [[nodiscard]] absl::StatusOr<StepResult> Step(const std::optional<Odometry>& odometry,
                                                const Observation& observation);

  // Moves every candidate by `odometry` (step 1 alone). INVALID_ARGUMENT when not finite.
  [[nodiscard]] absl::Status Move(const Odometry& odometry);

  [[nodiscard]] std::vector<Candidate> candidates() const;
  [[nodiscard]] int num_candidates() const { return static_cast<int>(tracks_.size()); }
  [[nodiscard]] int steps() const { return step_; }
  [[nodiscard]] const RelocMap& map() const { return *map_; }
  [[nodiscard]] const TrackerParams& params() const { return params_; }
  void Reset();

 private:
  struct Track {
    double x, y;                  // predicted position
    double heading, sigma;        // [rad]; heading = theta0 + oyaw
    double lx, ly;                // position after the last repeat
    double ox, oy, oyaw;          // odometry pose since creation (odometry frame)
    double lox, loy;              // odometry position at the last repeat
    double theta0;                // rotation odometry frame -> world
    double prior_theta, prior_k;  // heading prior (arc at creation) and its weight [m^2]
    double bx0, by0;              // world position at creation
    // EWMA sums of the rotation fit: weights, odometry points a, world points b - b0.
    double sw, sax, say, sbx, sby, sdot, scross, saa;
    int score, confirmations, age;
    int next;                 // hash chain
    std::int64_t pair_stamp;  // last node pair that repeated or created it
    // kFilter: the estimate at the last repeat (a pose and the covariance of its x, y,
    // heading), the odometry since in that pose's frame and the variance it added on each
    // position axis and the heading; the last step that repeated or created the candidate.
    // x, y, heading above are the prediction: the pose composed with the odometry.
    double ax, ay, ath;
    double pxx, pxy, pxt, pyy, pyt, ptt;
    double mx, my, myaw, qpos, qyaw;
    int step_stamp;
    int last_left, last_right;  // the node pair of the last repeat or creation (-1: one side)
    int fork_left, fork_right;  // the node pair whose mirror twin was made (-1: none)
    std::int64_t fork_id;       // shared by a candidate and its mirror twins (0: none)
    double fit;                 // sum of the squared Mahalanobis distances of its repeats
  };

  RelocTracker(std::shared_ptr<const RelocMap> map, const TrackerParams& params)
      : map_(std::move(map)), params_(params) {}

  void ObserveBoth(CategoryId cl, double rl, CategoryId cr, double rr, StepResult& result);
  void ObserveOne(CategoryId c, double r, bool left_side, StepResult& result);
  // kFilter: the pairs this step may spawn from (pairs_), then per candidate the best gated
  // pair (or one side) and its filter update, then new candidates, then duplicates merged.
  void FilterObserve(std::optional<CategoryId> cl, double rl, std::optional<CategoryId> cr,
                     double rr, StepResult& result);
  // kFilter: the best gated association of `t` with the observation, updated in place.
  bool FilterRepeat(Track& t, std::optional<CategoryId> cl, double rl, std::optional<CategoryId> cr,
                    double rr, StepResult& result);
  void FilterSpawn(CategoryId cl, double rl, CategoryId cr, double rr, StepResult& result);
  void FilterMergeDuplicates();
  // kFilter: queues in forks_ the mirror twin of `t` across the line through its repeated
  // pair (a, b) when t lies within mirror_fork_sigmas of it and has no twin for that pair
  // (marking t as forked for it).
  void MaybeForkMirror(Track& t, WorldPoint a, WorldPoint b);
  // Node pairs of the observed categories meeting the triangle relation, slackened by
  // range_slack_m + extra_slack.
  void CollectPairs(CategoryId cl, double rl, CategoryId cr, double rr, StepResult& result,
                    double extra_slack = 0.0);
  // Calls f(track_index) for the hashed tracks in the cells within `radius` of q
  // (radius <= half the hash cell).
  template <typename F>
  void ForEachHashedNear(WorldPoint q, double radius, F&& f) const;
  struct Match {
    int track = -1;      // -1: none
    double d2 = 0.0;     // squared distance of the prediction to the new position
    double delta = 0.0;  // heading correction used for the prediction
  };
  [[nodiscard]] Match FindMatch(WorldPoint q, WorldPoint pl, double rl, WorldPoint pr,
                                double rr) const;
  // Repeats m.track with q, or adds q as a new candidate.
  void Apply(WorldPoint q, WorldPoint pl, double rl, WorldPoint pr, double rr, const Match& m,
             StepResult& result);
  void BuildHash(double cell);
  void HashInsert(int k);
  void HashInsertNoGrow(int k);
  [[nodiscard]] Candidate ToCandidate(const Track& t) const;

  std::shared_ptr<const RelocMap> map_;
  TrackerParams params_;
  std::vector<Track> tracks_;
  int step_ = 0;
  std::int64_t pair_stamp_ = 0;
  std::int64_t fork_stamp_ = 0;
  bool spawn_allowed_ = true;
  // Scratch, reused across steps.
  std::vector<std::pair<int, int>> pairs_;
  std::vector<int> near_left_, near_right_;
  std::vector<char> drop_;
  std::vector<Track> forks_;
  std::vector<std::int64_t> hash_keys_;
  std::vector<int> hash_heads_;
  std::size_t hash_mask_ = 0;
  std::size_t hash_used_ = 0;
  double hash_cell_ = 1.0, hash_inv_cell_ = 1.0;
};

}  // namespace digmap::reloc
