// The classic objects (object_family 0 on the classic layouts): daily placement of the
// classic shapes, their rasterization and ground truth; builds a whole classic day.
#pragma once

#include "core/sim/layout.h"
#include "core/sim/site_simulator.h"

namespace digmap::sim::internal {

constexpr std::int64_t kDailyIdBase = 1000000;

// Fills `flight` with day `day` of the classic site (every family 0, layout 0 or 1), reusing
// its buffers. Thread-safe (per-thread scratch).
void BuildClassicDay(const SimConfig& cfg, const SiteTruth& site, const LayoutData& lay, int day,
                     DayFlight* flight);

}  // namespace digmap::sim::internal
