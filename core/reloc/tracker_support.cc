// Shared parts of the relocalization trackers.
#include "core/reloc/tracker_support.h"

#include "absl/strings/str_cat.h"

namespace digmap::reloc::tracker_internal {

void CollectPairs(const RelocMap& map, CategoryId cl, double rl, CategoryId cr, double rr,
                  double range_slack, double extra_slack, PairSearch search,
                  const std::vector<SearchDisc>* around, StepResult& result,
                  std::vector<std::pair<int, int>>& pairs, std::vector<int>& near_left,
                  std::vector<int>& near_right) {
  const auto& nodes = map.nodes();
  pairs.clear();
  const double lo = std::max(0.0, std::abs(rl - rr) - range_slack - extra_slack);
  const double hi = rl + rr + range_slack + extra_slack;
  const std::vector<int>& left_nodes = map.NodesOf(cl);
  if (search == PairSearch::kIndexed && around != nullptr) {
    // Tracking: positions that repeat no candidate are dropped, so only pairs with both
    // nodes at about the observed distances from some candidate matter. Cost: per
    // candidate, not per node.
    const double lo2 = lo * lo, hi2 = hi * hi;
    for (const SearchDisc& disc : *around) {
      near_left.clear();
      near_right.clear();
      result.pairs_checked +=
          map.ForEachInAnnulus(cl, disc.x, disc.y, rl - disc.slack, rl + disc.slack,
                               [&](int i, double, double, double) { near_left.push_back(i); });
      result.pairs_checked +=
          map.ForEachInAnnulus(cr, disc.x, disc.y, rr - disc.slack, rr + disc.slack,
                               [&](int j, double, double, double) { near_right.push_back(j); });
      for (int i : near_left) {
        for (int j : near_right) {
          if (i == j) continue;
          const double dx = nodes[j].position.x - nodes[i].position.x;
          const double dy = nodes[j].position.y - nodes[i].position.y;
          const double d2 = dx * dx + dy * dy;
          if (d2 <= hi2 && d2 >= lo2) pairs.emplace_back(i, j);
        }
      }
    }
    std::sort(pairs.begin(), pairs.end());
    pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  } else if (search == PairSearch::kIndexed) {
    for (int i : left_nodes) {
      const WorldPoint pi = nodes[i].position;
      result.pairs_checked +=
          map.ForEachInAnnulus(cr, pi.x, pi.y, lo, hi, [&](int j, double, double, double) {
            if (j != i) pairs.emplace_back(i, j);
          });
    }
    std::sort(pairs.begin(), pairs.end());
  } else {
    const std::vector<int>& right_nodes = map.NodesOf(cr);
    const double lo2 = lo * lo, hi2 = hi * hi;
    for (int i : left_nodes) {
      const WorldPoint pi = nodes[i].position;
      for (int j : right_nodes) {
        ++result.pairs_checked;
        if (j == i) continue;
        const double dx = nodes[j].position.x - pi.x, dy = nodes[j].position.y - pi.y;
        const double d2 = dx * dx + dy * dy;
        if (d2 > hi2 || d2 < lo2) continue;
        pairs.emplace_back(i, j);
      }
    }
  }
}

absl::Status CheckObservation(const Observation& observation) {
  for (const auto* side : {&observation.left, &observation.right}) {
    if (side->has_value() && !((*side)->distance_m >= 0.0 && std::isfinite((*side)->distance_m))) {
      return absl::InvalidArgumentError(absl::StrCat(side == &observation.left ? "left" : "right",
                                                     " distance must be finite and >= 0"));
    }
  }
  return absl::OkStatus();
}

absl::Status CheckOdometry(const Odometry& o) {
  if (!std::isfinite(o.forward_m) || !std::isfinite(o.left_m) || !std::isfinite(o.dyaw_rad)) {
    return absl::InvalidArgumentError("odometry is not finite");
  }
  return absl::OkStatus();
}

absl::Status CheckCreate(const RelocMap* map, absl::Status params_status) {
  if (map == nullptr) return absl::InvalidArgumentError("null map");
  return params_status;
}

}  // namespace digmap::reloc::tracker_internal
