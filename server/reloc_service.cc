// RelocalizationService.
#include "server/reloc_service.h"


#include <algorithm>
#include <cmath>
#include <random>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/reloc/map_file.h"
#include "server/convert.h"
#include "server/status_util.h"

namespace digmap::server {
namespace {

constexpr std::size_t kMaxMapFileBytes = 16 << 20;

absl::StatusOr<std::shared_ptr<const reloc::RelocMap>> SparseMapOf(const SiteSnapshot& snap) {
  if (!snap.sparse_map) {
    return absl::FailedPreconditionError(absl::StrCat(
        "site ", snap.site.id, " has no sparse map yet: upload flights or import a map file"));
  }
  return snap.sparse_map;
}

void FillSparseMap(const SiteSnapshot& snap, v1::SparseMap* out) {
  out->set_site_id(snap.site.id);
  out->set_imported(snap.sparse_map_imported);
  if (!snap.sparse_map) return;
  const auto& map = snap.sparse_map->map();
  for (std::size_t i = 0; i < map.size(); ++i) {
    auto* n = out->add_nodes();
    n->set_index(static_cast<int>(i));
    n->set_category(map.CategoryName(map.nodes()[i].category));
    *n->mutable_position() = ToProto(map.nodes()[i].position);
  }
}

absl::StatusOr<std::optional<reloc::SideObservation>> SideFrom(const v1::ObserveRequest& r,
                                                               bool left) {
  const bool has = left ? r.has_left() : r.has_right();
  if (!has) return std::optional<reloc::SideObservation>();
  const v1::SideObservation& s = left ? r.left() : r.right();
  if (s.category().empty()) return std::optional<reloc::SideObservation>();
  // Category names are short words ("dump_truck"); a long one is a client bug, refused before
  // it is copied into the session.
  if (s.category().size() > 64) {
    return absl::InvalidArgumentError(
        absl::StrCat(left ? "left" : "right", ".category is longer than 64 bytes"));
  }
  if (!std::isfinite(s.distance_m()) || s.distance_m() < 0 || s.distance_m() > 1e4) {
    return absl::InvalidArgumentError(
        absl::StrCat(left ? "left" : "right", ".distance_m must be in [0, 10000] m"));
  }
  return std::optional<reloc::SideObservation>(
      reloc::SideObservation{s.category(), s.distance_m()});
}

}  // namespace

grpc::Status RelocalizationService::GetSparseMap(grpc::ServerContext* context,
                                                 const v1::GetSparseMapRequest* request,
                                                 v1::SparseMap* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  auto snap = sites_.Get(request->site_id());
  if (!snap.ok()) return ToGrpc(snap.status());
  FillSparseMap(**snap, response);
  return grpc::Status::OK;
}

grpc::Status RelocalizationService::ExportSparseMap(grpc::ServerContext* context,
                                                    const v1::GetSparseMapRequest* request,
                                                    v1::ExportSparseMapResponse* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  auto run = [&]() -> absl::Status {
    DIGMAP_ASSIGN_OR_RETURN(auto snap, sites_.Get(request->site_id()));
    DIGMAP_ASSIGN_OR_RETURN(auto map, SparseMapOf(*snap));
    response->set_map_file(reloc::ExportMapText(map->map()));
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

grpc::Status RelocalizationService::ImportSparseMap(grpc::ServerContext* context,
                                                    const v1::ImportSparseMapRequest* request,
                                                    v1::SparseMap* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  auto run = [&]() -> absl::Status {
    if (request->map_file().size() > kMaxMapFileBytes) {
      return absl::ResourceExhaustedError("map file larger than 16 MiB");
    }
    DIGMAP_ASSIGN_OR_RETURN(auto next,
                            sites_.ImportSparseMap(request->site_id(), request->map_file()));
    FillSparseMap(*next, response);
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

grpc::Status RelocalizationService::StartRelocalization(
    grpc::ServerContext* context, const v1::StartRelocalizationRequest* request,
    v1::StartRelocalizationResponse* response) {
  std::optional<Principal> who;
  if (auto denied = access_.Check(context, &who); !denied.ok()) return denied;
  auto run = [&]() -> absl::Status {
    DIGMAP_ASSIGN_OR_RETURN(auto snap, sites_.Get(request->site_id()));
    DIGMAP_ASSIGN_OR_RETURN(auto map, SparseMapOf(*snap));
    // Who holds the session, for the per-client cap: the token, else the peer's address
    // (without its port: one machine is one client).
    std::string owner;
    if (who) {
      owner = absl::StrCat("token:", who->token_id);
    } else {
      owner = context->peer();
      if (const auto colon = owner.rfind(':'); colon != std::string::npos) owner.resize(colon);
    }
    static thread_local std::mt19937_64 rng(std::random_device{}());
    const std::string id = absl::StrCat("s", request->site_id(), "-", next_session_.fetch_add(1),
                                        "-", absl::Hex(rng() & 0xffffffff));
    DIGMAP_RETURN_IF_ERROR(sessions_->Open(id, map, owner));
    response->set_session_id(id);
    response->set_num_nodes(static_cast<int>(map->nodes().size()));
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

absl::Status RelocalizationService::Step(const v1::ObserveRequest& request,
                                         v1::ObserveResponse* response) {
  reloc::Observation obs;
  DIGMAP_ASSIGN_OR_RETURN(obs.left, SideFrom(request, true));
  DIGMAP_ASSIGN_OR_RETURN(obs.right, SideFrom(request, false));
  std::optional<reloc::Odometry> odom;
  if (request.odom_forward_m() != 0 || request.odom_left_m() != 0 || request.odom_yaw_rad() != 0) {
    if (!std::isfinite(request.odom_forward_m()) || !std::isfinite(request.odom_left_m()) ||
        !std::isfinite(request.odom_yaw_rad()) || std::abs(request.odom_forward_m()) > 1e4 ||
        std::abs(request.odom_left_m()) > 1e4) {
      return absl::InvalidArgumentError("odometry must be finite and under 10 km per step");
    }
    odom = reloc::Odometry{request.odom_forward_m(), request.odom_left_m(), request.odom_yaw_rad()};
  }
  DIGMAP_ASSIGN_OR_RETURN(auto result, sessions_->Step(request.session_id(), odom, obs));
  DIGMAP_ASSIGN_OR_RETURN(auto candidates, sessions_->Candidates(request.session_id()));
  // Only the best kMaxReturned are returned: a partial sort, not a sort of all candidates.
  constexpr std::size_t kMaxReturned = 100;
  const auto returned =
      candidates.begin() + static_cast<std::ptrdiff_t>(std::min(kMaxReturned, candidates.size()));
  std::partial_sort(candidates.begin(), returned, candidates.end(),
                    [](const auto& a, const auto& b) { return a.score > b.score; });
  auto to_proto = [](const reloc::Candidate& from, v1::Candidate* to) {
    to->mutable_pose()->set_x(from.position.x);
    to->mutable_pose()->set_y(from.position.y);
    to->mutable_pose()->set_yaw(from.heading);
    to->set_score(from.score);
    to->set_position_sigma_m(from.position_sigma);
    to->set_heading_sigma_rad(from.heading_sigma);
  };
  for (std::size_t i = 0; i < candidates.size() && i < kMaxReturned; ++i) {
    to_proto(candidates[i], response->add_candidates());
  }
  response->set_converged(result.converged);
  response->set_step(result.step);
  response->set_margin(result.margin);
  if (result.best) to_proto(*result.best, response->mutable_best());
  return absl::OkStatus();
}

grpc::Status RelocalizationService::Observe(grpc::ServerContext* context,
                                            const v1::ObserveRequest* request,
                                            v1::ObserveResponse* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  return ToGrpc(Step(*request, response));
}

grpc::Status RelocalizationService::ObserveStream(
    grpc::ServerContext* context,
    grpc::ServerReaderWriter<v1::ObserveResponse, v1::ObserveRequest>* stream) {
  v1::ObserveRequest req;
  bool any = false;
  while (stream->Read(&req)) {
    any = true;
    // Every message names its session: each is checked against the token's sites.
    if (auto denied = access_.Check(context); !denied.ok()) return denied;
    v1::ObserveResponse resp;
    if (auto st = Step(req, &resp); !st.ok()) return ToGrpc(st);
    if (!stream->Write(resp)) break;
  }
  if (!any) return access_.Check(context);  // nothing observed; a scoped token named no site
  return grpc::Status::OK;
}

grpc::Status RelocalizationService::EndRelocalization(grpc::ServerContext* context,
                                                      const v1::EndRelocalizationRequest* request,
                                                      v1::EndRelocalizationResponse* /*response*/) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  return ToGrpc(sessions_->Close(request->session_id()));
}

}  // namespace digmap::server
