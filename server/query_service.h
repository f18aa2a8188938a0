// digmap.v1.QueryService: parking suggestions and paths, read from the latest snapshot.
#pragma once

#include <memory>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "core/plan/astar.h"
#include "digmap/v1/query.grpc.pb.h"
#include "server/access.h"
#include "server/call_context.h"
#include "server/site_state.h"

namespace digmap::server {

class QueryService final : public v1::QueryService::Service {
 public:
  QueryService(SiteState& sites, CallWatcher& calls,
               const AccessControl& access = AccessControl::Off())
      : sites_(sites), access_(access), calls_(calls) {}

  grpc::Status SuggestParking(grpc::ServerContext* context,
                              const v1::SuggestParkingRequest* request,
                              v1::SuggestParkingResponse* response) override;
  grpc::Status PlanPath(grpc::ServerContext* context, const v1::PlanPathRequest* request,
                        v1::PlanPathResponse* response) override;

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

  SiteState& sites_;
  const AccessControl& access_;  // every handler asks it first (server/access.h)
  CallWatcher& calls_;
  WorkspacePool workspaces_;
};

}  // namespace digmap::server
