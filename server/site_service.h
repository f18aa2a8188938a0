// digmap.v1.SiteService: create, read, list and delete sites.
#pragma once

#include "digmap/v1/site.grpc.pb.h"
#include "server/access.h"
#include "server/site_state.h"

namespace digmap::server {

class SiteService final : public v1::SiteService::Service {
 public:
  explicit SiteService(SiteState& sites, const AccessControl& access = AccessControl::Off())
      : sites_(sites), access_(access) {}

  grpc::Status CreateSite(grpc::ServerContext* context, const v1::CreateSiteRequest* request,
                          v1::Site* response) override;
  grpc::Status GetSite(grpc::ServerContext* context, const v1::GetSiteRequest* request,
                       v1::Site* response) override;
  grpc::Status ListSites(grpc::ServerContext* context, const v1::ListSitesRequest* request,
                         v1::ListSitesResponse* response) override;
  grpc::Status DeleteSite(grpc::ServerContext* context, const v1::DeleteSiteRequest* request,
                          v1::DeleteSiteResponse* response) override;

 private:
  SiteState& sites_;
  const AccessControl& access_;  // every handler asks it first (server/access.h)
};

}  // namespace digmap::server
