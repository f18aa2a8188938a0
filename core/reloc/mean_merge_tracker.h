// Relocalization as the sparse-map paper (4.2) describes it: circle intersections of the
// observed left/right nodes become scored candidates; a position near a candidate's
// prediction repeats it and the two are averaged (with the gates and the heading fit
// below). The reference of docs/relocalization.md; digmapd runs FilterTracker.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/reloc/node_index.h"
#include "core/reloc/tracker_support.h"
#include "core/reloc/tracker_types.h"

namespace digmap::reloc {

struct MeanMergeParams {
  CandidateParams candidates;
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
  double position_sigma_m = 1.0;
  double heading_memory = 0.9;
  // Weight of the arc prior against the fit (1 = as its sigma says; the arc's middle is a
  // poor guess where both nodes lie ahead or behind).
  double heading_prior_weight = 0.25;

  // INVALID_ARGUMENT naming the bad field.
  [[nodiscard]] absl::Status Validate() const;
};

namespace tracker_internal {

// Running sums of the rotation fit of a candidate's odometry track onto its observed
// positions, each point weighted, older ones down by heading_memory per repeat: weights,
// odometry points a, world points b (relative to the candidate's origin).
struct RotationFit {
  double w = 0.0, ax = 0.0, ay = 0.0, bx = 0.0, by = 0.0, dot = 0.0, cross = 0.0, aa = 0.0;
};

// One candidate of MeanMergeTracker.
struct MeanMergeHypothesis {
  double x = 0.0, y = 0.0;                // predicted position
  double heading = 0.0;                   // [rad] = rotation + odo_yaw
  double heading_sigma = 0.0;             // [rad]
  double repeat_x = 0.0, repeat_y = 0.0;  // position after the last repeat (or creation)
  // The odometry pose since creation (in the odometry frame), and its position at the last
  // repeat.
  double odo_x = 0.0, odo_y = 0.0, odo_yaw = 0.0;
  double repeat_odo_x = 0.0, repeat_odo_y = 0.0;
  double rotation = 0.0;                  // odometry frame -> world [rad]
  double prior_rotation = 0.0;            // the heading arc's middle at creation [rad]
  double prior_weight = 0.0;              // of the prior against the fit [m^2]
  double origin_x = 0.0, origin_y = 0.0;  // world position at creation
  RotationFit fit;
  int score = 0;
  int confirmations = 0;
  int age = 0;
  std::int64_t pair_stamp = 0;  // last node pair that repeated or created it
};

}  // namespace tracker_internal

// One vehicle's relocalization. Not thread-safe.
//
// Step (paper, 4.2, plus the brief's rules):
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
class MeanMergeTracker final
    : public tracker_internal::TrackerBase<MeanMergeTracker, tracker_internal::MeanMergeHypothesis,
                                           MeanMergeParams> {
 public:
  // INVALID_ARGUMENT for bad params or a null map.
  [[nodiscard]] static absl::StatusOr<MeanMergeTracker> Create(
      std::shared_ptr<const RelocMap> map, const MeanMergeParams& params = {});

 private:
  friend class tracker_internal::TrackerBase<MeanMergeTracker,
                                             tracker_internal::MeanMergeHypothesis,
                                             MeanMergeParams>;
  using Hypothesis = tracker_internal::MeanMergeHypothesis;
  using RotationFit = tracker_internal::RotationFit;

  // A candidate a position repeats.
  struct Match {
    int index = -1;      // -1: none
    double d2 = 0.0;     // squared distance of the prediction to the new position
    double delta = 0.0;  // heading correction used for the prediction
  };

  MeanMergeTracker(std::shared_ptr<const RelocMap> map, const MeanMergeParams& params)
      : TrackerBase(std::move(map), params) {}

  void MoveAll(const Odometry& odometry);
  void Observe(std::optional<CategoryId> cl, double rl, std::optional<CategoryId> cr, double rr,
               bool has_left, bool has_right, StepResult& result);
  void ObserveBoth(CategoryId cl, double rl, CategoryId cr, double rr, StepResult& result);
  void ObserveOne(CategoryId c, double r, bool left_side, StepResult& result);
  [[nodiscard]] Match FindMatch(WorldPoint q, WorldPoint pl, double rl, WorldPoint pr,
                                double rr) const;
  // Repeats m.index with q, or adds q as a new candidate.
  void Apply(WorldPoint q, WorldPoint pl, double rl, WorldPoint pr, double rr, const Match& m,
             StepResult& result);
  [[nodiscard]] Candidate ToCandidate(const Hypothesis& h) const;

  std::vector<tracker_internal::SearchDisc> discs_;  // scratch of a tracking step
};

}  // namespace digmap::reloc
