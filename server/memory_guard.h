// Admission by memory: while digmapd's resident set is above max_rss_mb, the calls that
// allocate a lot (uploads, exports, model training and import, queries that need a costmap
// the snapshot has not built yet) are refused; everything else, health included, answers.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string_view>

#include "absl/status/status.h"

namespace digmap::server {

class MemoryGuard {
 public:
  // The process's resident set [bytes].
  using RssFn = std::function<std::int64_t()>;
  // max_rss_mb 0: off (Admit is always OK and reads nothing). `rss` defaults to
  // /proc/self/statm (ResidentBytes, server/metrics.h).
  explicit MemoryGuard(std::int64_t max_rss_mb, RssFn rss = nullptr);

  // OK, or RESOURCE_EXHAUSTED "server memory above max_rss_mb (RSS 812 MiB > 512 MiB):
  // <what> refused; ...". Counts refusals. Thread-safe.
  [[nodiscard]] absl::Status Admit(std::string_view what) const;

  [[nodiscard]] std::int64_t cap_bytes() const { return cap_bytes_; }
  [[nodiscard]] std::int64_t refused() const { return refused_.load(); }

 private:
  std::int64_t cap_bytes_;
  RssFn rss_;
  mutable std::atomic<std::int64_t> refused_{0};
};

// `memory`'s Admit, or OK without a guard.
[[nodiscard]] inline absl::Status Admit(const MemoryGuard* memory, std::string_view what) {
  return memory ? memory->Admit(what) : absl::OkStatus();
}

}  // namespace digmap::server
