// Relocalization with an extended Kalman filter per candidate (digmapd's tracker): the
// sparse-map paper's circle intersections seed candidates, odometry predicts, the observed
// ranges update (docs/relocalization.md).
#pragma once

#include <array>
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

struct FilterParams {
  CandidateParams candidates;
  double range_sigma_m = 0.3;  // range noise sigma [m]
  // The squared Mahalanobis gate of a repeat (both ranges jointly, or one).
  double gate_chi2 = 25.0;
  // Odometry noise per step: sigma = odometry_sigma_m + fraction * travel on each axis, and
  // odometry_yaw_sigma_rad + fraction * |turn| on the heading.
  double odometry_sigma_m = 0.05;
  double odometry_yaw_sigma_rad = 0.005;
  double odometry_sigma_fraction = 0.02;
  // The position prior of a new candidate before its two ranges [m] (its heading prior is
  // the left/right arc).
  double initial_position_sigma_m = 5.0;
  double max_reach_m = 25.0;  // the widest search around a prediction [m]
  // A new position gets one candidate per slice of its left/right heading arc no wider
  // than this [rad] (0: one candidate at the arc's middle, as the paper).
  double max_heading_slice_rad = 0.8;
  // Where the pair's circles cross at an angle whose sine is below glancing_sin, the
  // intersections of the ranges moved by +-2 range sigma seed candidates as well, at least
  // glancing_spacing_m from those of this step (0: off).
  double glancing_sin = 0.5;
  double glancing_spacing_m = 1.5;
  // A candidate repeated by a (left, right) pair whose estimate lies within this many sigma
  // of the line through the two nodes gets a twin mirrored across that line, once per pair.
  // There the two ranges cannot tell the sides of the line apart (the circles are tangent),
  // and a single filter that happens to sit on the wrong side follows the mirror branch
  // once the vehicle moves off the line (0: off).
  double mirror_fork_sigmas = 3.0;

  // INVALID_ARGUMENT naming the bad field.
  [[nodiscard]] absl::Status Validate() const;
};

namespace tracker_internal {

// A symmetric 3 x 3 matrix over (x, y, heading): xx, xy, xt, yy, yt, tt.
using Sym3 = std::array<double, 6>;

// One candidate of FilterTracker: its estimate at the last repeat, the odometry since, and
// the prediction they compose to.
struct FilterHypothesis {
  // The prediction (the estimate moved by the odometry since): what queries see.
  double x = 0.0, y = 0.0;
  double heading = 0.0;        // [rad]
  double heading_sigma = 0.0;  // [rad]
  // The estimate at the last repeat (or creation) and its covariance.
  double est_x = 0.0, est_y = 0.0, est_heading = 0.0;
  Sym3 cov{};
  // The odometry since the estimate, in its frame, and the variance it added on each
  // position axis and on the heading.
  double odo_x = 0.0, odo_y = 0.0, odo_yaw = 0.0;
  double odo_var_pos = 0.0, odo_var_yaw = 0.0;
  int score = 0;
  int confirmations = 0;
  int age = 0;
  int step_stamp = 0;            // the last step that repeated or created it
  std::int64_t pair_stamp = 0;   // the last node pair that repeated or created it
  int last_left = -1, last_right = -1;  // the pair of the last repeat or creation (-1: one side)
  int fork_left = -1, fork_right = -1;  // the pair whose mirror twin was made (-1: none)
  std::int64_t fork_id = 0;      // shared by a candidate and its mirror twins (0: none)
  double fit = 0.0;              // sum of the squared Mahalanobis distances of its repeats
};

}  // namespace tracker_internal

// One vehicle's relocalization. Not thread-safe (SessionManager serializes per session).
//
// Step:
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
// A category the map lacks matches no node. Deterministic for equal inputs.
class FilterTracker final
    : public tracker_internal::TrackerBase<FilterTracker, tracker_internal::FilterHypothesis,
                                           FilterParams> {
 public:
  // INVALID_ARGUMENT for bad params or a null map.
  [[nodiscard]] static absl::StatusOr<FilterTracker> Create(std::shared_ptr<const RelocMap> map,
                                                            const FilterParams& params = {});

 private:
  friend class tracker_internal::TrackerBase<FilterTracker, tracker_internal::FilterHypothesis,
                                             FilterParams>;
  using Hypothesis = tracker_internal::FilterHypothesis;
  using Sym3 = tracker_internal::Sym3;

  FilterTracker(std::shared_ptr<const RelocMap> map, const FilterParams& params)
      : TrackerBase(std::move(map), params) {}

  void MoveAll(const Odometry& odometry);
  // Per candidate the best gated pair (or one side) and its filter update, then new
  // candidates from the pairs, then duplicates merged.
  void Observe(std::optional<CategoryId> cl, double rl, std::optional<CategoryId> cr, double rr,
               bool has_left, bool has_right, StepResult& result);
  // The best gated association of `h` with the observation, updated in place.
  bool Repeat(Hypothesis& h, std::optional<CategoryId> cl, double rl,
              std::optional<CategoryId> cr, double rr, StepResult& result);
  void Spawn(CategoryId cl, double rl, CategoryId cr, double rr, StepResult& result);
  void MergeDuplicates();
  // Queues in forks_ the mirror twin of `h` across the line through its repeated pair
  // (a, b) when h lies within mirror_fork_sigmas of it and has no twin for that pair
  // (marking h as forked for it).
  void MaybeForkMirror(Hypothesis& h, WorldPoint a, WorldPoint b);
  [[nodiscard]] Candidate ToCandidate(const Hypothesis& h) const;

  std::int64_t fork_stamp_ = 0;
  std::vector<char> drop_;     // scratch of MergeDuplicates
  std::vector<Hypothesis> forks_;  // mirror twins queued in a step
};

}  // namespace digmap::reloc
