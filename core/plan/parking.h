// Parking suggestion: free, reachable poses inside a vehicle class's usual area.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/common/cancel.h"
#include "core/common/object_class.h"
#include "core/fuse/semantic_regions.h"
#include "core/grid/geometry.h"
#include "core/plan/costmap.h"

namespace digmap::plan {

struct VehicleSpec {
  ObjectClass object_class = ObjectClass::kDumpTruck;
  double length_m = 8.0;  // [m]
  double width_m = 2.5;   // [m]
  double margin_m = 0.5;  // free ground kept around the vehicle on every side [m]

  [[nodiscard]] absl::Status Validate() const;
  // Half-width, the inflation radius a Costmap for this vehicle should use [m].
  [[nodiscard]] double half_width_m() const { return 0.5 * width_m; }
};

struct ParkingRequest {
  VehicleSpec vehicle;
  WorldPoint start;                   // where the vehicle is now (the server defaults it to
                                      // the site entrance)
  std::optional<WorldPoint> target;   // rank closer poses higher (e.g. a backhoe to load at)
  double target_weight_per_m = 0.01;  // score penalty per metre from the target
  int max_results = 3;
  double lattice_step_m = 1.0;        // candidate spacing inside the region [m]
  double min_separation_m = 0.0;      // between returned poses; 0 = the vehicle width [m]
  // The whole vehicle+margin footprint must lie on region cells at least region_inset_m
  // inside the region's edge (else only its centre must be a region cell). The fused field
  // is 1 up to 2.5 m around every observed vehicle, so a region's edge lies about that far
  // beyond where vehicles actually stood; the inset takes that halo off. [m]
  bool footprint_inside_region = true;
  double region_inset_m = 2.5;
  // A controller that asks for a goal gets one: when no pose fits inside the usual area,
  // free reachable poses within around_area_m of it are ranked by the class's potential
  // over the footprint minus around_area_weight_per_m per metre from the area (the whole
  // site when the class has potential but no region yet), and the answer says the pose is
  // outside the area and why. false: only poses inside the area (kNoFreePose otherwise).
  bool allow_outside_area = true;
  double around_area_m = 60.0;              // [m]
  double around_area_weight_per_m = 0.01;   // score penalty per metre outside the area
  // A start boxed in (objects around it, e.g. trucks queued at the gate: free poses exist
  // but none is reachable) still gets a goal: the search runs again from the nearest free
  // cell within boxed_in_search_m of the start that lies on the site's largest free ground
  // (reachable once the vehicles around the start move), and the answer says so
  // (ParkingResult::boxed_in_start). 0: no such retry (kNoReachablePose). [m]
  double boxed_in_search_m = 40.0;

  [[nodiscard]] absl::Status Validate() const;
};

struct ParkingPose {
  WorldPoint position;
  double yaw = 0.0;            // along the region's main axis [rad]
  OrientedBox footprint;       // vehicle + margin
  double score = 0.0;          // mean_potential - target_weight_per_m * distance_to_target
  float mean_potential = 0.0f; // class potential averaged over the footprint
  double clearance_m = 0.0;    // from the pose centre to the nearest obstacle [m]
  double distance_to_target_m = 0.0;  // 0 without a target
  double distance_to_start_m = 0.0;   // straight line [m]
  int region_index = 0;        // into the class's regions, largest first (-1: none)
  // Where the pose lies: its footprint inside the usual area (as the request's inset asks),
  // its centre inside it, or outside it (distance_to_area_m from its nearest cell).
  enum class Placement { kInsideArea, kCentreInArea, kOutsideArea };
  Placement placement = Placement::kInsideArea;
  double distance_to_area_m = 0.0;  // [m] 0 unless kOutsideArea
  std::string reasons;         // human-readable why
};

enum class ParkingOutcome {
  kOk,
  kNoRegion,         // the class has no semantic region yet
  kStartBlocked,     // the start is outside the site or in a lethal cell
  kNoFreePose,       // every candidate footprint hits an object or too-steep ground
  kNoReachablePose,  // free poses exist but none is reachable from the start
};

struct ParkingResult {
  ParkingOutcome outcome = ParkingOutcome::kOk;
  std::vector<ParkingPose> poses;  // best first; empty unless kOk
  std::string explanation;         // what was tried and why it failed (always filled)
  int candidates = 0;
  int rejected_object = 0;
  int rejected_steep = 0;
  int rejected_unreachable = 0;
  int rejected_outside_region = 0;  // footprint leaves the region (footprint_inside_region)
  // Set when the request's start was boxed in and the poses are reachable from this cell
  // of the site's largest free ground instead (ParkingRequest::boxed_in_search_m).
  std::optional<WorldPoint> boxed_in_start;
};

[[nodiscard]] std::string_view ParkingOutcomeName(ParkingOutcome o);
[[nodiscard]] std::string_view PlacementName(ParkingPose::Placement p);

// Parking in three steps (SuggestParking runs them; another ranking can reuse the first):
//  1. FreeReachablePoses: candidates on a lattice inside the class's regions, yaw along each
//     region's main axis, kept when the vehicle+margin box (inset inside the region when
//     footprint_inside_region) has no object and no too-steep cell and its centre is in the
//     start's reachability component;
//  2. RankPoses: by score, then clearance; poses closer than the separation to a better one
//     dropped;
//  3. the reasons of each pose, or the explanation of why there is none.
// When step 1 finds nothing, it is retried with only the centre inside the area (when the
// request wants the whole footprint inside), then, with allow_outside_area, around the
// area (AroundAreaPoses); a pose's `placement` says which found it.
//
// Step 1 on `regions` (the vehicle class's, largest first) from `request.start` (in the
// grid, not lethal): the valid poses (reasons empty), counting every candidate and
// rejection in `counts`. CANCELLED / DEADLINE_EXCEEDED.
[[nodiscard]] absl::StatusOr<std::vector<ParkingPose>> FreeReachablePoses(
    const Costmap& costmap, const fuse::SemanticMap& semantic,
    const std::vector<const fuse::SemanticRegion*>& regions, const ParkingRequest& request,
    ParkingResult& counts, const CancelToken& cancel = {});

// Step 1 around the area: lattice cells within request.around_area_m of any of `regions`
// (every cell of the site when `regions` is empty), yaw along the nearest region's main axis
// and across it, free and reachable as in step 1; score = mean potential over the footprint
// - around_area_weight_per_m * distance to the nearest region cell (+ the target term).
[[nodiscard]] absl::StatusOr<std::vector<ParkingPose>> AroundAreaPoses(
    const Costmap& costmap, const fuse::SemanticMap& semantic,
    const std::vector<const fuse::SemanticRegion*>& regions, const ParkingRequest& request,
    ParkingResult& counts, const CancelToken& cancel = {});

// Step 2: best first, at most `max_results`, each at least `min_separation_m` from every
// better one kept.
[[nodiscard]] std::vector<ParkingPose> RankPoses(std::vector<ParkingPose> candidates,
                                                 double min_separation_m, int max_results);

// The three steps on `costmap` (built for this vehicle: inflation >= half-width), with the
// separation min_separation_m (0: the footprint width). kNoRegion / kStartBlocked /
// kNoFreePose / kNoReachablePose with an explanation when there is no pose.
// INVALID_ARGUMENT for bad requests or mismatched grids; CANCELLED / DEADLINE_EXCEEDED.
[[nodiscard]] absl::StatusOr<ParkingResult> SuggestParking(const Costmap& costmap,
                                                           const fuse::SemanticMap& semantic,
                                                           const ParkingRequest& request,
                                                           const CancelToken& cancel = {});

}  // namespace digmap::plan
