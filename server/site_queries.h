// Parking and path queries of a site, from their requests to core answers: shared by
// QueryService (answers them) and ExportService (writes them as GIS layers), so both read
// the same snapshot, costmap cache and planner workspaces.
#pragma once

#include <memory>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "core/common/cancel.h"
#include "core/plan/astar.h"
#include "core/plan/costmap.h"
#include "core/sitemap/site_queries.h"
#include "digmap/v1/query.pb.h"
#include "server/memory_guard.h"
#include "server/site_state.h"

namespace digmap::server {

// A parking answer and the snapshot it was computed on.
struct ParkingReply {
  std::shared_ptr<const SiteSnapshot> snapshot;
  VehicleProfile vehicle;
  sitemap::ParkingAnswer answer;
};

struct PathReply {
  std::shared_ptr<const SiteSnapshot> snapshot;
  plan::PathReport report;
};

class SiteQueries {
 public:
  explicit SiteQueries(const SiteState& sites) : sites_(sites) {}

  // The site's snapshot with a fused map and a latest flight, or FAILED_PRECONDITION.
  [[nodiscard]] absl::StatusOr<std::shared_ptr<const SiteSnapshot>> ReadySite(
      std::int64_t site_id) const;

  // The site's vehicle profile `name` ("" = dump_truck), or NOT_FOUND.
  [[nodiscard]] static absl::StatusOr<VehicleProfile> Vehicle(const SiteSnapshot& snap,
                                                              const std::string& name);

  // The snapshot's costmap for `vehicle` (built once per snapshot and parameters).
  // `semantic_weight` as sitemap::VehicleCostmapParams. A costmap not built yet asks
  // `memory` first (RESOURCE_EXHAUSTED above max_rss_mb); a cached one is served.
  [[nodiscard]] static absl::StatusOr<std::shared_ptr<const plan::Costmap>> Costmap(
      const SiteSnapshot& snap, const VehicleProfile& vehicle, double semantic_weight,
      const CancelToken& cancel, const MemoryGuard* memory = nullptr);

  // Admission by memory for new costmaps (server/memory_guard.h); none: no check.
  void set_memory_guard(const MemoryGuard* memory) { memory_ = memory; }

  // The request validated and run on the site's current snapshot (its site_id is used).
  // INVALID_ARGUMENT naming the bad field; NOT_FOUND; FAILED_PRECONDITION; the planners'.
  [[nodiscard]] absl::StatusOr<ParkingReply> SuggestParking(const v1::SuggestParkingRequest& request,
                                                            const CancelToken& cancel);
  [[nodiscard]] absl::StatusOr<PathReply> PlanPath(const v1::PlanPathRequest& request,
                                                   const CancelToken& cancel);

  [[nodiscard]] static sitemap::SiteView ViewOf(const SiteSnapshot& snap) {
    return {&snap.site.grid, snap.site.entrance, snap.latest.get(), snap.semantic.get()};
  }

 private:
  // Planner workspaces are reused across calls (fresh per-cell buffers cost page faults).
  class WorkspacePool {
   public:
    std::unique_ptr<plan::PlannerWorkspace> Acquire();
    void Release(std::unique_ptr<plan::PlannerWorkspace> ws);

   private:
    absl::Mutex mu_;
    std::vector<std::unique_ptr<plan::PlannerWorkspace>> free_ ABSL_GUARDED_BY(mu_);
  };

  const SiteState& sites_;
  const MemoryGuard* memory_ = nullptr;
  WorkspacePool workspaces_;
};

}  // namespace digmap::server
