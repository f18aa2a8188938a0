// SiteService: request conversion and SiteState calls.
#include "server/site_service.h"

#include <cmath>
#include <numbers>
#include <set>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "server/convert.h"
#include "server/status_util.h"

namespace digmap::server {
namespace {

absl::StatusOr<SiteRecord> SiteFromRequest(const v1::CreateSiteRequest& req) {
  SiteRecord site;
  if (req.name().empty() || req.name().size() > 128) {
    return absl::InvalidArgumentError("name must have 1-128 characters");
  }
  site.name = req.name();
  if (!req.has_grid()) return absl::InvalidArgumentError("grid is required");
  DIGMAP_ASSIGN_OR_RETURN(site.grid, FromProto(req.grid()));
  if (req.has_entrance()) {
    const auto& e = req.entrance();
    if (!std::isfinite(e.yaw())) return absl::InvalidArgumentError("entrance: yaw must be finite");
    site.entrance = {e.x(), e.y()};
    if (!site.grid.Contains(site.entrance)) {
      return absl::OutOfRangeError(
          absl::StrCat("entrance (", e.x(), ", ", e.y(), ") is outside the site"));
    }
    site.entrance_yaw = e.yaw();
  } else {
    // Middle of the south edge, one cell in, heading north.
    site.entrance = {site.grid.origin_x + 0.5 * site.grid.width_m(),
                     site.grid.origin_y + 0.5 * site.grid.cell_size};
    site.entrance_yaw = std::numbers::pi / 2;
  }
  std::set<std::string> names;
  for (const auto& v : req.vehicles()) {
    DIGMAP_ASSIGN_OR_RETURN(VehicleProfile profile, FromProto(v));
    if (!names.insert(profile.name).second) {
      return absl::InvalidArgumentError(absl::StrCat("vehicle profile '", profile.name, "' twice"));
    }
    site.vehicles.push_back(std::move(profile));
  }
  if (site.vehicles.empty()) site.vehicles = DefaultVehicleProfiles();
  return site;
}

}  // namespace

grpc::Status SiteService::CreateSite(grpc::ServerContext* context,
                                     const v1::CreateSiteRequest* request, v1::Site* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  auto run = [&]() -> absl::Status {
    DIGMAP_ASSIGN_OR_RETURN(SiteRecord site, SiteFromRequest(*request));
    DIGMAP_ASSIGN_OR_RETURN(auto snap, sites_.CreateSite(std::move(site)));
    *response = ToProto(snap->site, 0);
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

grpc::Status SiteService::GetSite(grpc::ServerContext* context, const v1::GetSiteRequest* request,
                                  v1::Site* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  auto snap = sites_.Get(request->site_id());
  if (!snap.ok()) return ToGrpc(snap.status());
  *response = ToProto((*snap)->site, static_cast<int>((*snap)->flights.size()));
  return grpc::Status::OK;
}

grpc::Status SiteService::ListSites(grpc::ServerContext* context,
                                    const v1::ListSitesRequest* /*request*/,
                                    v1::ListSitesResponse* response) {
  std::optional<Principal> who;
  if (auto denied = access_.Check(context, &who); !denied.ok()) return denied;
  for (const SiteListing& s : sites_.List()) {
    if (who && !who->MayUseSite(s.site.id)) continue;  // a scoped token sees its sites only
    *response->add_sites() = ToProto(s.site, s.num_flights);
  }
  return grpc::Status::OK;
}

grpc::Status SiteService::DeleteSite(grpc::ServerContext* context,
                                     const v1::DeleteSiteRequest* request,
                                     v1::DeleteSiteResponse* /*response*/) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  return ToGrpc(sites_.DeleteSite(request->site_id()));
}

}  // namespace digmap::server
