// digmap.v1.QueryService: parking suggestions and paths, read from the latest snapshot.
#pragma once

#include "digmap/v1/query.grpc.pb.h"
#include "server/access.h"
#include "server/call_context.h"
#include "server/site_queries.h"

namespace digmap::server {

class QueryService final : public v1::QueryService::Service {
 public:
  QueryService(SiteQueries& queries, CallWatcher& calls,
               const AccessControl& access = AccessControl::Off())
      : queries_(queries), access_(access), calls_(calls) {}

  grpc::Status SuggestParking(grpc::ServerContext* context,
                              const v1::SuggestParkingRequest* request,
                              v1::SuggestParkingResponse* response) override;
  grpc::Status PlanPath(grpc::ServerContext* context, const v1::PlanPathRequest* request,
                        v1::PlanPathResponse* response) override;

 private:
  SiteQueries& queries_;
  const AccessControl& access_;  // every handler asks it first (server/access.h)
  CallWatcher& calls_;
};

}  // namespace digmap::server
