// Access control of digmapd: API tokens with roles and per-site scopes, and the one table
// that says, for every gRPC method the server answers, which role it needs and where the
// request names its site. docs/security.md has the threat model and the roles.
//
// How a call is checked (auth on):
//   1. AccessControl's server interceptor sees the call's metadata and each received
//      message. It looks the method up in AccessTable() (unlisted: denied), finds the token
//      (`authorization: Bearer <token>`; missing or unknown: UNAUTHENTICATED), compares its
//      role with the method's minimum and, from the first message (and every later one that
//      names a site), the site with the token's scope (PERMISSION_DENIED otherwise).
//   2. gRPC 1.51's sync server gives an interceptor no way to refuse a call before its
//      handler runs, so every digmap.v1 handler's first statement asks Check(context) for the
//      interceptor's decision and returns it when it is a denial (streaming handlers after
//      the first Read). The interceptor still enforces the decision on the way out: a denied
//      call's outgoing messages are blanked and its status is replaced by the denial, and a
//      digmap.v1 call whose handler never asked is answered PERMISSION_DENIED and logged as a
//      server bug. So a forgotten Check leaks nothing and is visible in access_matrix_test.
// Tokens are never logged; log lines name the token's id and name only.
#pragma once

#include <grpcpp/support/server_interceptor.h>
#include <grpcpp/support/status.h>

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/synchronization/mutex.h"
#include "server/store/store.h"

namespace grpc {
class ServerContextBase;
}

namespace digmap::server {

// Ordered: a role may do everything the roles below it may.
enum class Role : int { kVehicle = 1, kOperator = 2, kAdmin = 3 };
[[nodiscard]] const char* RoleName(Role role);
[[nodiscard]] std::optional<Role> RoleFromName(absl::string_view name);

// A new random token: "dgm_" + 64 hex digits (256 bits from OpenSSL's RAND_bytes).
// INTERNAL when the RNG fails.
[[nodiscard]] absl::StatusOr<std::string> NewToken();
// Hex SHA-256 of a token: what the store keeps.
[[nodiscard]] std::string HashToken(absl::string_view token);

// Creates a token record for `role` and `sites` (validated: admin takes no sites, the
// others at least one) and returns the token, which exists nowhere else afterwards.
[[nodiscard]] absl::StatusOr<std::string> CreateToken(Store& store, Role role,
                                                      std::vector<std::int64_t> sites,
                                                      std::string name, TokenRecord* created);

// Who is calling: a token's identity, role and scope.
struct Principal {
  std::int64_t token_id = 0;
  std::string name;
  Role role = Role::kVehicle;
  std::vector<std::int64_t> sites;  // ignored for admin (global)
  [[nodiscard]] bool MayUseSite(std::int64_t site_id) const;
};

// What identifies the site a request is about.
struct SiteId {
  std::int64_t id = 0;
};
struct FlightId {
  std::int64_t id = 0;
};
struct SessionId {
  std::string id;
};                 // "s<site>-<n>-<random>", see reloc_service.cc
struct NoSite {};  // this message names none (an upload's chunk)
using SiteRef = std::variant<NoSite, SiteId, FlightId, SessionId>;

// One method's rule. `site` null: the method is global (no site check; for admin-only
// methods, and ListSites, whose handler lists the caller's sites only).
struct MethodRule {
  enum class Kind { kPublic, kToken };
  Kind kind = Kind::kToken;
  Role min_role = Role::kAdmin;
  std::function<SiteRef(const void* request)> site;
  // Whether the handler is digmap's and asks Check() (false: gRPC's own, e.g. reflection).
  bool handler_checks = true;
};

// Every method digmapd serves, by full gRPC name ("/digmap.v1.SiteService/CreateSite"):
// all digmap.v1 RPCs, grpc.health.v1 (public) and server reflection (admin).
[[nodiscard]] const std::map<std::string, MethodRule>& AccessTable();

class AccessControl {
 public:
  // Maps a flight id to its site (NOT_FOUND for an unknown flight).
  using FlightSite = std::function<absl::StatusOr<std::int64_t>(std::int64_t flight_id)>;

  // Auth off: every call is allowed and Check() is free.
  static const AccessControl& Off();
  // Auth on, with the store's active tokens.
  AccessControl(const std::vector<TokenRecord>& tokens, FlightSite flight_site);
  AccessControl(const AccessControl&) = delete;
  AccessControl& operator=(const AccessControl&) = delete;

  [[nodiscard]] bool enabled() const { return enabled_; }
  // The decision for a call (see the top of this file). OK when auth is off. `who`, when
  // given, is the caller (nullopt: auth off, unrestricted).
  [[nodiscard]] grpc::Status Check(const grpc::ServerContextBase* context,
                                   std::optional<Principal>* who = nullptr) const;
  // For ServerBuilder::experimental().SetInterceptorCreators; only when enabled().
  [[nodiscard]] std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>
  InterceptorFactory();

 private:
  class Interceptor;
  class Factory;
  struct CallState {
    const void* owner = nullptr;       // the interceptor of the call
    const MethodRule* rule = nullptr;  // null: not in the table
    std::string method;
    std::optional<Principal> principal;
    grpc::Status decision;      // a denial once one is decided
    bool site_checked = false;  // the site was checked (or needs none)
    bool consulted = false;     // the handler asked Check()
  };
  AccessControl();  // off

  // The decision after the metadata; after each received message.
  void Begin(const void* owner, const grpc::ServerContextBase* context, const char* method,
             const std::multimap<grpc::string_ref, grpc::string_ref>& metadata);
  void OnMessage(const grpc::ServerContextBase* context, const void* message);
  // The status the call must end with (nullopt: the handler's own).
  std::optional<grpc::Status> Final(const grpc::ServerContextBase* context);
  bool Denied(const grpc::ServerContextBase* context);
  void End(const void* owner, const grpc::ServerContextBase* context);

  bool enabled_ = false;
  std::map<std::string, Principal> by_hash_;  // active tokens; immutable after construction
  FlightSite flight_site_;
  mutable absl::Mutex mu_;
  mutable std::map<const grpc::ServerContextBase*, CallState> calls_ ABSL_GUARDED_BY(mu_);
};

}  // namespace digmap::server
