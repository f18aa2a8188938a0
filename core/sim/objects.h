// Object families: the kinds of every class with real-world dimension ranges and poses, built
// as models of solids (see solids.h). Family 0 is the classic simulator's shapes (shapes.h).
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/common/object_class.h"
#include "core/sim/solids.h"

namespace digmap::sim {

inline constexpr int kNumObjectFamilies = 4;  // 0 classic, 1 compact, 2 heavy, 3 mixed

// One kind of object.
struct KindSpec {
  const char* name;  // "excavator_20t", "tipper_4t", "pile_cone", ...
  ObjectClass object_class;
  float min_height;  // every model of the kind has min <= MaxTop() <= max [m] (above
  float max_height;  // its seating plane)
  float persist;     // probability that an instance stays to the next flight day
};

// Every kind of families 1-3 (family 0 kinds are the classic shapes' kinds).
[[nodiscard]] const std::vector<KindSpec>& AllKinds();
// The kind called `name`, nullptr if none.
[[nodiscard]] const KindSpec* FindKind(const std::string& name);

// The kinds family `family` (1..3) builds for class `c`, with their relative weights.
[[nodiscard]] std::vector<std::pair<const KindSpec*, double>> FamilyKinds(int family,
                                                                          ObjectClass c);

// Where the placement puts an object; poses follow (an excavator at a pit rim reaches down into
// it, a queued truck is not tipping, a parked machine is in its transport pose).
struct PoseHint {
  enum class Where : std::uint8_t { kAny, kParked, kPitRim, kInPit, kQueued, kDumping };
  Where where = Where::kAny;
  double pit_depth = 0.0;   // [m] below the seat, for kPitRim
  double max_radius = 0.0;  // [m] largest footprint radius wanted (piles); 0: any
};

// Builds a model of `kind` in the style of family `family` (1..3), deterministic for `seed`.
// The model's nominal footprint (fu0..fv1) is set.
[[nodiscard]] Model BuildModel(int family, const KindSpec& kind, std::uint64_t seed,
                               const PoseHint& hint = {});

// A classic-shape model of class `c` (family 0), deterministic for `seed`; sediment piles fit
// an area whose max pile height is `max_pile_height` [m].
[[nodiscard]] Model BuildClassicModel(ObjectClass c, std::uint64_t seed,
                                      double max_pile_height = 3.0);

// The height range [m] of the truth objects of class `c` in family `family` (the union of its
// kinds' ranges; family 0: ClassHeightRange).
[[nodiscard]] std::pair<float, float> FamilyHeightRange(int family, ObjectClass c);

}  // namespace digmap::sim
