// Access control: tokens, the method table and the interceptor (see access.h).
#include "server/access.h"

#include <grpcpp/server_context.h>
#include <openssl/evp.h>
#include <openssl/rand.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <charconv>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "digmap/v1/detection.pb.h"
#include "digmap/v1/export.pb.h"
#include "digmap/v1/flight.pb.h"
#include "digmap/v1/query.pb.h"
#include "digmap/v1/reloc.pb.h"
#include "digmap/v1/semantic_map.pb.h"
#include "digmap/v1/site.pb.h"
#include "digmap/v1/surface.pb.h"
#include "server/sync.h"

namespace digmap::server {
namespace {

constexpr char kHex[] = "0123456789abcdef";

std::string Hex(const unsigned char* data, std::size_t n) {
  std::string out;
  out.reserve(2 * n);
  for (std::size_t i = 0; i < n; ++i) {
    out.push_back(kHex[data[i] >> 4]);
    out.push_back(kHex[data[i] & 15]);
  }
  return out;
}

using Extract = std::function<SiteRef(const void*)>;

// Typed extractors: the interceptor receives the request as the handler's own message
// type, so each rule names that type.
template <class Req, class F>
Extract From(F f) {
  return [f](const void* m) -> SiteRef { return f(*static_cast<const Req*>(m)); };
}
template <class Req>
MethodRule BySite(Role role) {
  return {MethodRule::Kind::kToken, role,
          From<Req>([](const Req& r) { return SiteId{r.site_id()}; })};
}
template <class Req>
MethodRule ByFlight(Role role) {
  return {MethodRule::Kind::kToken, role,
          From<Req>([](const Req& r) { return FlightId{r.flight_id()}; })};
}
template <class Req>
MethodRule BySession(Role role) {
  return {MethodRule::Kind::kToken, role,
          From<Req>([](const Req& r) { return SessionId{r.session_id()}; })};
}
MethodRule Global(Role role) { return {MethodRule::Kind::kToken, role, nullptr}; }
MethodRule Public() { return {MethodRule::Kind::kPublic, Role::kVehicle, nullptr, false}; }

// The site of a relocalization session: its id starts "s<site>-" (reloc_service.cc). The
// id as a whole is the session's key, so a forged prefix names no session of that site.
std::optional<std::int64_t> SessionSite(const std::string& id) {
  if (id.size() < 3 || id[0] != 's') return std::nullopt;
  const auto dash = id.find('-');
  if (dash == std::string::npos || dash < 2) return std::nullopt;
  std::int64_t site = 0;
  const auto [ptr, ec] = std::from_chars(id.data() + 1, id.data() + dash, site);
  if (ec != std::errc() || ptr != id.data() + dash) return std::nullopt;
  return site;
}

std::string Who(const Principal& p) {
  return p.name.empty() ? absl::StrCat("token ", p.token_id)
                        : absl::StrCat("token ", p.token_id, " ('", p.name, "')");
}

grpc::Status PermissionDenied(const std::string& message) {
  return {grpc::StatusCode::PERMISSION_DENIED, message};
}

}  // namespace

const char* RoleName(Role role) {
  switch (role) {
    case Role::kVehicle:
      return "vehicle";
    case Role::kOperator:
      return "operator";
    case Role::kAdmin:
      return "admin";
  }
  return "?";
}

std::optional<Role> RoleFromName(absl::string_view name) {
  for (Role r : {Role::kVehicle, Role::kOperator, Role::kAdmin}) {
    if (name == RoleName(r)) return r;
  }
  return std::nullopt;
}

absl::StatusOr<std::string> NewToken() {
  std::array<unsigned char, 32> bytes{};
  if (RAND_bytes(bytes.data(), static_cast<int>(bytes.size())) != 1) {
    return absl::InternalError("OpenSSL RAND_bytes failed: no token made");
  }
  return absl::StrCat("dgm_", Hex(bytes.data(), bytes.size()));
}

std::string HashToken(absl::string_view token) {
  std::array<unsigned char, EVP_MAX_MD_SIZE> md{};
  unsigned int n = 0;
  EVP_Digest(token.data(), token.size(), md.data(), &n, EVP_sha256(), nullptr);
  return Hex(md.data(), n);
}

absl::StatusOr<std::string> CreateToken(Store& store, Role role, std::vector<std::int64_t> sites,
                                        std::string name, TokenRecord* created) {
  std::sort(sites.begin(), sites.end());
  sites.erase(std::unique(sites.begin(), sites.end()), sites.end());
  if (role == Role::kAdmin && !sites.empty()) {
    return absl::InvalidArgumentError("an admin token is global: it takes no --site");
  }
  if (role != Role::kAdmin && sites.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("a ", RoleName(role), " token needs at least one --site ID"));
  }
  for (std::int64_t s : sites) {
    if (s <= 0) return absl::InvalidArgumentError(absl::StrCat("bad site id ", s));
    if (auto site = store.GetSite(s); !site.ok()) return site.status();
  }
  if (name.size() > 128) return absl::InvalidArgumentError("--name has more than 128 characters");
  auto token = NewToken();
  if (!token.ok()) return token.status();
  TokenRecord record;
  record.name = std::move(name);
  record.role = RoleName(role);
  record.site_ids = std::move(sites);
  record.hash = HashToken(*token);
  auto stored = store.CreateToken(std::move(record));
  if (!stored.ok()) return stored.status();
  if (created != nullptr) *created = *stored;
  return token;
}

bool Principal::MayUseSite(std::int64_t site_id) const {
  return role == Role::kAdmin || std::find(sites.begin(), sites.end(), site_id) != sites.end();
}

const std::map<std::string, MethodRule>& AccessTable() {
  namespace v1 = digmap::v1;
  static const auto* table = new std::map<std::string, MethodRule>{
      {"/digmap.v1.ServerInfo/GetServerInfo", Global(Role::kAdmin)},
      {"/digmap.v1.OperationsService/Backup", Global(Role::kAdmin)},
      // Exports of a site's map and flights: what its vehicles may read (nav2 maps,
      // costmaps) and more; the site scope decides.
      {"/digmap.v1.ExportService/Export", BySite<v1::ExportRequest>(Role::kVehicle)},
      // Sites: admins create and delete them; ListSites lists the caller's sites only.
      {"/digmap.v1.SiteService/CreateSite", Global(Role::kAdmin)},
      {"/digmap.v1.SiteService/GetSite", BySite<v1::GetSiteRequest>(Role::kVehicle)},
      {"/digmap.v1.SiteService/ListSites", Global(Role::kVehicle)},
      {"/digmap.v1.SiteService/DeleteSite", BySite<v1::DeleteSiteRequest>(Role::kAdmin)},
      // Flights: the operators of the site.
      {"/digmap.v1.FlightService/UploadFlight",
       {MethodRule::Kind::kToken, Role::kOperator,
        From<v1::UploadFlightRequest>([](const v1::UploadFlightRequest& r) -> SiteRef {
          if (r.has_header()) return SiteId{r.header().site_id()};
          return NoSite{};  // a chunk: the header (first message) decided
        })}},
      {"/digmap.v1.FlightService/GetFlight", ByFlight<v1::GetFlightRequest>(Role::kOperator)},
      {"/digmap.v1.FlightService/ListFlights", BySite<v1::ListFlightsRequest>(Role::kOperator)},
      {"/digmap.v1.FlightService/DeleteFlight", ByFlight<v1::DeleteFlightRequest>(Role::kOperator)},
      {"/digmap.v1.FlightService/WatchUploads", BySite<v1::WatchUploadsRequest>(Role::kOperator)},
      // Detections, labels, training: operators.
      {"/digmap.v1.DetectionService/ListDetections",
       ByFlight<v1::ListDetectionsRequest>(Role::kOperator)},
      {"/digmap.v1.DetectionService/LabelDetections",
       ByFlight<v1::LabelDetectionsRequest>(Role::kOperator)},
      {"/digmap.v1.DetectionService/LabelArea", ByFlight<v1::LabelAreaRequest>(Role::kOperator)},
      // A flight's candidates, or (flight_id 0) the site's.
      {"/digmap.v1.DetectionService/RankForLabelling",
       {MethodRule::Kind::kToken, Role::kOperator,
        From<v1::RankForLabellingRequest>([](const v1::RankForLabellingRequest& r) -> SiteRef {
          if (r.flight_id() != 0) return FlightId{r.flight_id()};
          return SiteId{r.site_id()};
        })}},
      {"/digmap.v1.DetectionService/TrainClassifier",
       BySite<v1::TrainClassifierRequest>(Role::kOperator)},
      {"/digmap.v1.DetectionService/GetModelInfo",
       BySite<v1::GetModelInfoRequest>(Role::kOperator)},
      // Model versions of a site and its re-classification: its operators. A model file
      // names no site, and it carries what a site's labels taught: exports are for admins.
      {"/digmap.v1.DetectionService/ListModels", BySite<v1::ListModelsRequest>(Role::kOperator)},
      {"/digmap.v1.DetectionService/ActivateModel",
       BySite<v1::ActivateModelRequest>(Role::kOperator)},
      {"/digmap.v1.DetectionService/ExportModel", Global(Role::kAdmin)},
      {"/digmap.v1.DetectionService/ImportModel", BySite<v1::ImportModelRequest>(Role::kOperator)},
      {"/digmap.v1.DetectionService/GetReclassification",
       BySite<v1::GetReclassificationRequest>(Role::kOperator)},
      {"/digmap.v1.SurfaceService/LabelSurface",
       ByFlight<v1::LabelSurfaceRequest>(Role::kOperator)},
      {"/digmap.v1.SurfaceService/TrainSurfaceClassifier",
       BySite<v1::TrainSurfaceClassifierRequest>(Role::kOperator)},
      {"/digmap.v1.SurfaceService/GetSurfaceModelInfo",
       BySite<v1::GetSurfaceModelInfoRequest>(Role::kOperator)},
      // The map and its queries: vehicles of the site too.
      {"/digmap.v1.SemanticMapService/GetSemanticMap",
       BySite<v1::GetSemanticMapRequest>(Role::kVehicle)},
      {"/digmap.v1.SemanticMapService/RenderMap", BySite<v1::RenderMapRequest>(Role::kVehicle)},
      {"/digmap.v1.QueryService/SuggestParking", BySite<v1::SuggestParkingRequest>(Role::kVehicle)},
      {"/digmap.v1.QueryService/PlanPath", BySite<v1::PlanPathRequest>(Role::kVehicle)},
      // Relocalization: vehicles; importing a site's node map changes it: operators.
      {"/digmap.v1.RelocalizationService/GetSparseMap",
       BySite<v1::GetSparseMapRequest>(Role::kVehicle)},
      {"/digmap.v1.RelocalizationService/ExportSparseMap",
       BySite<v1::GetSparseMapRequest>(Role::kVehicle)},
      {"/digmap.v1.RelocalizationService/ImportSparseMap",
       BySite<v1::ImportSparseMapRequest>(Role::kOperator)},
      {"/digmap.v1.RelocalizationService/StartRelocalization",
       BySite<v1::StartRelocalizationRequest>(Role::kVehicle)},
      {"/digmap.v1.RelocalizationService/Observe", BySession<v1::ObserveRequest>(Role::kVehicle)},
      {"/digmap.v1.RelocalizationService/ObserveStream",
       BySession<v1::ObserveRequest>(Role::kVehicle)},
      {"/digmap.v1.RelocalizationService/EndRelocalization",
       BySession<v1::EndRelocalizationRequest>(Role::kVehicle)},
      // Probes (Docker HEALTHCHECK, Kubernetes) carry no token and reveal only SERVING.
      {"/grpc.health.v1.Health/Check", Public()},
      {"/grpc.health.v1.Health/Watch", Public()},
      // Reflection lists the API: admins. Its handler is gRPC's, which never asks Check():
      // the interceptor blanks a denied caller's responses and replaces the status.
      {"/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
       {MethodRule::Kind::kToken, Role::kAdmin, nullptr, false}},
      {"/grpc.reflection.v1.ServerReflection/ServerReflectionInfo",
       {MethodRule::Kind::kToken, Role::kAdmin, nullptr, false}},
  };
  return *table;
}

// One per call; gRPC creates it before the call's first hook and destroys it with the call.
class AccessControl::Interceptor final : public grpc::experimental::Interceptor {
 public:
  Interceptor(AccessControl& access, grpc::experimental::ServerRpcInfo* info)
      : access_(access), info_(info), context_(info->server_context()) {}
  ~Interceptor() override { access_.End(this, context_); }

  void Intercept(grpc::experimental::InterceptorBatchMethods* m) override {
    using Hook = grpc::experimental::InterceptionHookPoints;
    // The sync server delivers the metadata and a unary request in one batch: in this order.
    if (m->QueryInterceptionHookPoint(Hook::POST_RECV_INITIAL_METADATA)) {
      access_.Begin(this, context_, info_->method(), *m->GetRecvInitialMetadata());
    }
    if (m->QueryInterceptionHookPoint(Hook::POST_RECV_MESSAGE) && m->GetRecvMessage() != nullptr) {
      access_.OnMessage(context_, m->GetRecvMessage());
    }
    if (m->QueryInterceptionHookPoint(Hook::PRE_SEND_MESSAGE) && access_.Denied(context_)) {
      m->GetSerializedSendMessage()->Clear();  // a denied caller learns nothing
    }
    if (m->QueryInterceptionHookPoint(Hook::PRE_SEND_STATUS)) {
      if (auto status = access_.Final(context_)) m->ModifySendStatus(*status);
    }
    m->Proceed();
  }

 private:
  AccessControl& access_;
  grpc::experimental::ServerRpcInfo* info_;
  const grpc::ServerContextBase* context_;
};

class AccessControl::Factory final : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit Factory(AccessControl& access) : access_(access) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override {
    return new Interceptor(access_, info);
  }

 private:
  AccessControl& access_;
};

AccessControl::AccessControl() = default;

const AccessControl& AccessControl::Off() {
  static const auto* off = new AccessControl();
  return *off;
}

AccessControl::AccessControl(const std::vector<TokenRecord>& tokens, FlightSite flight_site)
    : enabled_(true), flight_site_(std::move(flight_site)) {
  for (const TokenRecord& t : tokens) {
    const std::optional<Role> role = RoleFromName(t.role);
    if (t.revoked_unix != 0) continue;
    if (!role) {
      spdlog::warn("token {} has unknown role '{}': ignored", t.id, t.role);
      continue;
    }
    by_hash_[t.hash] = Principal{t.id, t.name, *role, t.site_ids};
  }
}

std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>
AccessControl::InterceptorFactory() {
  return std::make_unique<Factory>(*this);
}

void AccessControl::Begin(const void* owner, const grpc::ServerContextBase* context,
                          const char* method,
                          const std::multimap<grpc::string_ref, grpc::string_ref>& metadata) {
  CallState call;
  call.owner = owner;
  call.method = method != nullptr ? method : "";
  const auto& table = AccessTable();
  if (auto it = table.find(call.method); it != table.end()) call.rule = &it->second;
  if (call.rule == nullptr) {
    // Default deny: a method nobody classified (access_table_test keeps digmap.v1 complete).
    call.decision = PermissionDenied(
        absl::StrCat("method ", call.method, " is not in digmapd's access table: denied"));
  } else if (call.rule->kind == MethodRule::Kind::kPublic) {
    call.site_checked = true;
  } else {
    auto header = metadata.find("authorization");
    if (header == metadata.end()) {
      call.decision = {grpc::StatusCode::UNAUTHENTICATED,
                       "this server requires an API token: send the metadata 'authorization: "
                       "Bearer <token>' (digmap --token or DIGMAP_TOKEN)"};
    } else {
      const absl::string_view value(header->second.data(), header->second.size());
      const absl::string_view kBearer = "Bearer ";
      auto found = absl::StartsWith(value, kBearer)
                       ? by_hash_.find(HashToken(value.substr(kBearer.size())))
                       : by_hash_.end();
      if (!absl::StartsWith(value, kBearer)) {
        call.decision = {grpc::StatusCode::UNAUTHENTICATED,
                         "the authorization metadata is not 'Bearer <token>'"};
      } else if (found == by_hash_.end()) {
        call.decision = {grpc::StatusCode::UNAUTHENTICATED, "unknown or revoked API token"};
      } else {
        call.principal = found->second;
        const Principal& p = *call.principal;
        if (p.role < call.rule->min_role) {
          call.decision =
              PermissionDenied(absl::StrCat(Who(p), " has role ", RoleName(p.role), "; ",
                                            call.method, " needs ", RoleName(call.rule->min_role)));
        } else {
          call.site_checked = p.role == Role::kAdmin || !call.rule->site;
        }
      }
    }
  }
  if (!call.decision.ok()) {
    spdlog::info("access denied: {} {}: {}", call.method,
                 call.principal ? Who(*call.principal) : "(no valid token)",
                 call.decision.error_message());
  }
  MutexLock lock(&mu_);
  calls_.insert_or_assign(context, std::move(call));
}

void AccessControl::OnMessage(const grpc::ServerContextBase* context, const void* message) {
  Principal who;
  const MethodRule* rule = nullptr;
  std::string method;
  {
    MutexLock lock(&mu_);
    auto it = calls_.find(context);
    if (it == calls_.end()) return;
    const CallState& call = it->second;
    if (!call.decision.ok() || !call.principal || call.principal->role == Role::kAdmin ||
        call.rule == nullptr || !call.rule->site) {
      return;
    }
    who = *call.principal;
    rule = call.rule;
    method = call.method;
  }
  // Outside the lock: a flight's site is a store read.
  const SiteRef ref = rule->site(message);
  if (std::holds_alternative<NoSite>(ref)) return;
  grpc::Status decision;
  if (const auto* site = std::get_if<SiteId>(&ref)) {
    if (!who.MayUseSite(site->id)) {
      decision =
          PermissionDenied(absl::StrCat(Who(who), " may not use site ", site->id,
                                        " (its sites: ", absl::StrJoin(who.sites, ", "), ")"));
    }
  } else if (const auto* flight = std::get_if<FlightId>(&ref)) {
    // An unknown flight is denied too: it may be one being committed on another site.
    auto flight_site = flight_site_ ? flight_site_(flight->id)
                                    : absl::StatusOr<std::int64_t>(absl::NotFoundError(""));
    if (!flight_site.ok() || !who.MayUseSite(*flight_site)) {
      decision = PermissionDenied(
          absl::StrCat("flight ", flight->id, " is not on a site ", Who(who),
                       " may use (its sites: ", absl::StrJoin(who.sites, ", "), ")"));
    }
  } else if (const auto* session = std::get_if<SessionId>(&ref)) {
    const std::optional<std::int64_t> site = SessionSite(session->id);
    if (!site || !who.MayUseSite(*site)) {
      // The session id is the caller's input: named only as far as its site prefix.
      decision = PermissionDenied(
          absl::StrCat("the relocalization session is not on a site ", Who(who),
                       " may use (its sites: ", absl::StrJoin(who.sites, ", "), ")"));
    }
  }
  if (!decision.ok()) {
    spdlog::info("access denied: {} {}: {}", method, Who(who), decision.error_message());
  }
  MutexLock lock(&mu_);
  auto it = calls_.find(context);
  if (it == calls_.end()) return;
  if (!decision.ok()) {
    if (it->second.decision.ok()) it->second.decision = decision;  // a denial sticks
  } else {
    it->second.site_checked = true;
  }
}

grpc::Status AccessControl::Check(const grpc::ServerContextBase* context,
                                  std::optional<Principal>* who) const {
  if (who != nullptr) who->reset();
  if (!enabled_) return grpc::Status::OK;
  MutexLock lock(&mu_);
  auto it = calls_.find(context);
  if (it == calls_.end()) return PermissionDenied("no access decision for this call: denied");
  CallState& call = it->second;
  call.consulted = true;
  if (!call.decision.ok()) return call.decision;
  if (!call.site_checked) {
    return PermissionDenied(absl::StrCat(call.method, ": the request names no site ",
                                         call.principal ? Who(*call.principal) : "the caller",
                                         " may use"));
  }
  if (who != nullptr) *who = call.principal;
  return grpc::Status::OK;
}

bool AccessControl::Denied(const grpc::ServerContextBase* context) {
  MutexLock lock(&mu_);
  auto it = calls_.find(context);
  return it != calls_.end() && !it->second.decision.ok();
}

std::optional<grpc::Status> AccessControl::Final(const grpc::ServerContextBase* context) {
  MutexLock lock(&mu_);
  auto it = calls_.find(context);
  if (it == calls_.end()) return std::nullopt;
  const CallState& call = it->second;
  if (!call.decision.ok()) return call.decision;
  if (call.rule != nullptr && call.rule->handler_checks && !call.consulted) {
    spdlog::error("server bug: the handler of {} did not check access; the call is refused",
                  call.method);
    return PermissionDenied(
        absl::StrCat(call.method, ": the server did not check access for this call: refused"));
  }
  return std::nullopt;
}

void AccessControl::End(const void* owner, const grpc::ServerContextBase* context) {
  MutexLock lock(&mu_);
  auto it = calls_.find(context);
  if (it != calls_.end() && it->second.owner == owner) calls_.erase(it);
}

}  // namespace digmap::server
