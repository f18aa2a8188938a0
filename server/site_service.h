// digmap.v1.SiteService: create, read, list and delete sites.
#pragma once

#include <cstdint>

#include "digmap/v1/site.grpc.pb.h"
#include "server/site_models.h"
#include "server/site_registry.h"
#include "server/store/store.h"

namespace digmap::server {

struct SiteLimits {
  std::int64_t max_site_cells = std::int64_t{1} << 26;  // 64M cells (2 km x 2 km at 0.25 m)
};

class SiteService final : public v1::SiteService::Service {
 public:
  SiteService(Store& store, SiteRegistry& registry, SiteModels& models, SiteLimits limits = {})
      : store_(store), registry_(registry), models_(models), limits_(limits) {}

  grpc::Status CreateSite(grpc::ServerContext* context, const v1::CreateSiteRequest* request,
                          v1::Site* response) override;
  grpc::Status GetSite(grpc::ServerContext* context, const v1::GetSiteRequest* request,
                       v1::Site* response) override;
  grpc::Status ListSites(grpc::ServerContext* context, const v1::ListSitesRequest* request,
                         v1::ListSitesResponse* response) override;
  grpc::Status DeleteSite(grpc::ServerContext* context, const v1::DeleteSiteRequest* request,
                          v1::DeleteSiteResponse* response) override;

 private:
  Store& store_;
  SiteRegistry& registry_;
  SiteModels& models_;
  SiteLimits limits_;
};

}  // namespace digmap::server
