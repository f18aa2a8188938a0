// digmap.v1.QueryService: parking suggestions and paths, read from the latest snapshot.
#pragma once

#include <memory>
#include <mutex>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "core/plan/astar.h"
#include "digmap/v1/query.grpc.pb.h"
#include "server/site_registry.h"

namespace digmap::server {

class QueryService final : public v1::QueryService::Service {
 public:
  explicit QueryService(SiteRegistry& registry) : registry_(registry) {}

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
    std::mutex mu_;
    std::vector<std::unique_ptr<plan::PlannerWorkspace>> free_ ABSL_GUARDED_BY(mu_);
  };

  SiteRegistry& registry_;
  WorkspacePool workspaces_;
};

}  // namespace digmap::server
