// Helpers shared by the services: the call's deadline as a CancelToken, site lookup.
#pragma once

#include <grpcpp/server_context.h>

#include <chrono>
#include <memory>

#include "absl/strings/str_cat.h"
#include "core/common/cancel.h"
#include "server/site_registry.h"

namespace digmap::server {

// A token that expires at the call's deadline (none when the client set none).
// Client cancellation is noticed by the deadline poll of long core calls through
// `context->IsCancelled()` where the service checks it.
[[nodiscard]] inline CancelToken TokenFor(const grpc::ServerContext* context) {
  const auto remaining = context->deadline() - std::chrono::system_clock::now();
  if (remaining > std::chrono::hours(24 * 365)) return CancelToken();
  return CancelToken::WithTimeout(
      std::chrono::duration_cast<CancelToken::Clock::duration>(remaining));
}

// The site's snapshot, or NOT_FOUND.
[[nodiscard]] inline absl::StatusOr<std::shared_ptr<const SiteSnapshot>> FindSite(
    const SiteRegistry& registry, std::int64_t site_id) {
  auto snap = registry.Get(site_id);
  if (!snap) return absl::NotFoundError(absl::StrCat("no site with id ", site_id));
  return snap;
}

}  // namespace digmap::server
