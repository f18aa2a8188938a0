// MemoryGuard: the RSS check in front of the expensive calls.
#include "server/memory_guard.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "server/metrics.h"

namespace digmap::server {

MemoryGuard::MemoryGuard(std::int64_t max_rss_mb, RssFn rss)
    : cap_bytes_(max_rss_mb * (std::int64_t{1} << 20)),
      rss_(rss ? std::move(rss) : RssFn(ResidentBytes)) {}

absl::Status MemoryGuard::Admit(std::string_view what) const {
  if (cap_bytes_ <= 0) return absl::OkStatus();
  const std::int64_t rss = rss_();
  if (rss <= cap_bytes_) return absl::OkStatus();
  refused_.fetch_add(1);
  return absl::ResourceExhaustedError(absl::StrCat(
      "server memory above max_rss_mb (RSS ", rss >> 20, " MiB > ", cap_bytes_ >> 20,
      " MiB): ", std::string(what),
      " refused; queries that need no new memory and health still answer; retry later"));
}

}  // namespace digmap::server
