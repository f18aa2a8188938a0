// digmap.v1.QueryService: parking suggestions and paths, read from the latest snapshot.
#pragma once

#include "digmap/v1/query.grpc.pb.h"
#include "server/call_context.h"
#include "server/site_queries.h"

namespace digmap::server {

class QueryService final : public v1::QueryService::Service {
 public:
  QueryService(SiteQueries& queries, CallWatcher& calls) : queries_(queries), calls_(calls) {}

  grpc::Status SuggestParking(grpc::ServerContext* context,
                              const v1::SuggestParkingRequest* request,
                              v1::SuggestParkingResponse* response) override;
  grpc::Status PlanPath(grpc::ServerContext* context, const v1::PlanPathRequest* request,
                        v1::PlanPathResponse* response) override;

 private:
  SiteQueries& queries_;
  CallWatcher& calls_;
};

}  // namespace digmap::server
