// SiteService: validation, store, snapshot publication.
#include "server/site_service.h"

#include <spdlog/spdlog.h>

#include <cmath>
#include <numbers>
#include <set>

#include "absl/strings/str_cat.h"
#include "core/io/crs.h"
#include "server/convert.h"
#include "server/status_util.h"

namespace digmap::server {
namespace {

absl::StatusOr<SiteRecord> SiteFromRequest(const v1::CreateSiteRequest& req,
                                           const SiteLimits& limits) {
  SiteRecord site;
  if (req.name().empty() || req.name().size() > 128) {
    return absl::InvalidArgumentError("name must have 1-128 characters");
  }
  site.name = req.name();
  if (!req.has_grid()) return absl::InvalidArgumentError("grid is required");
  auto grid = FromProto(req.grid());
  if (!grid.ok()) return grid.status();
  if (auto st = io::ValidateSiteCrs(grid->crs); !st.ok()) return st;
  if (grid->num_cells() > limits.max_site_cells) {
    return absl::InvalidArgumentError(absl::StrCat(
        "site has ", grid->num_cells(), " cells, more than the limit of ", limits.max_site_cells));
  }
  site.grid = *grid;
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
    auto profile = FromProto(v);
    if (!profile.ok()) return profile.status();
    if (!names.insert(profile->name).second) {
      return absl::InvalidArgumentError(
          absl::StrCat("vehicle profile '", profile->name, "' twice"));
    }
    site.vehicles.push_back(*profile);
  }
  if (site.vehicles.empty()) site.vehicles = DefaultVehicleProfiles();
  return site;
}

}  // namespace

grpc::Status SiteService::CreateSite(grpc::ServerContext* /*context*/,
                                     const v1::CreateSiteRequest* request, v1::Site* response) {
  auto site = SiteFromRequest(*request, limits_);
  if (!site.ok()) return ToGrpc(site.status());
  auto stored = store_.CreateSite(*site);
  if (!stored.ok()) return ToGrpc(stored.status());
  if (auto st = models_.AddSite(*stored); !st.ok()) return ToGrpc(st);
  auto snap = std::make_shared<SiteSnapshot>();
  snap->site = *stored;
  registry_.Publish(snap);
  spdlog::info("created site {} '{}' ({} x {} cells)", stored->id, stored->name, stored->grid.rows,
               stored->grid.cols);
  *response = ToProto(*stored, 0);
  return grpc::Status::OK;
}

grpc::Status SiteService::GetSite(grpc::ServerContext* /*context*/,
                                  const v1::GetSiteRequest* request, v1::Site* response) {
  auto snap = registry_.Get(request->site_id());
  if (!snap) {
    return grpc::Status(grpc::StatusCode::NOT_FOUND,
                        absl::StrCat("no site with id ", request->site_id()));
  }
  *response = ToProto(snap->site, static_cast<int>(snap->flights.size()));
  return grpc::Status::OK;
}

grpc::Status SiteService::ListSites(grpc::ServerContext* /*context*/,
                                    const v1::ListSitesRequest* /*request*/,
                                    v1::ListSitesResponse* response) {
  for (const auto& snap : registry_.All()) {
    *response->add_sites() = ToProto(snap->site, static_cast<int>(snap->flights.size()));
  }
  return grpc::Status::OK;
}

grpc::Status SiteService::DeleteSite(grpc::ServerContext* /*context*/,
                                     const v1::DeleteSiteRequest* request,
                                     v1::DeleteSiteResponse* /*response*/) {
  if (auto st = store_.DeleteSite(request->site_id()); !st.ok()) return ToGrpc(st);
  registry_.Remove(request->site_id());
  models_.RemoveSite(request->site_id());
  spdlog::info("deleted site {}", request->site_id());
  return grpc::Status::OK;
}

}  // namespace digmap::server
