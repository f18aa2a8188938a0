// Object placement of the family simulator: which objects stand where on each day (internal).
#pragma once

#include <cstdint>
#include <vector>

#include "core/common/object_class.h"
#include "core/sim/layout.h"
#include "core/sim/objects.h"
#include "core/sim/site_simulator.h"
#include "core/sim/solids.h"
#include "core/sim/terrain.h"

namespace digmap::sim::internal {

// One object on one day. Its model is rebuilt from (family, kind, seed, hint) each day, so a
// persisting object keeps its shape and pose.
struct Instance {
  std::int64_t id = 0;  // static objects < kDailyIdBase, daily ones (birth day + 1) * 1e6 + k
  ObjectClass object_class = ObjectClass::kNoise;
  const KindSpec* kind = nullptr;  // nullptr: a classic shape (object family 0)
  int static_index = -1;           // >= 0: LayoutData::statics[static_index]
  std::uint64_t seed = 0;
  PoseHint hint;
  double max_pile_height = 3.0;        // classic piles [m]
  double x = 0.0, y = 0.0, yaw = 0.0;  // local metres, radians
  bool in_usual_area = true;
  std::uint8_t allow = 0;       // keep-outs it may stand in (kAllow*)
  bool classic_person = false;  // object family 0: a person beside a machine
};

inline constexpr std::uint8_t kAllowRoad = 1;
inline constexpr std::uint8_t kAllowPit = 2;
inline constexpr std::uint8_t kAllowFill = 4;

// Every day's objects (deterministic for the config): placement styles, counts, persistence
// of the object family (clients/sim/README.md). `works[d]` are the earthworks of day d.
[[nodiscard]] std::vector<std::vector<Instance>> PlanObjects(
    const SimConfig& cfg, const LayoutData& lay,
    const std::vector<std::vector<EarthworkState>>& works);

// The model of an instance (family models, classic shapes or the layout's static objects).
[[nodiscard]] Model InstanceModel(const SimConfig& cfg, const LayoutData& lay, const Instance& in);

// The footprint of `m` placed at (x, y, yaw), local metres.
[[nodiscard]] OrientedBox FootprintBox(const Model& m, double x, double y, double yaw);

}  // namespace digmap::sim::internal
