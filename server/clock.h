// Time for digmapd: the wall clock for stored timestamps and call deadlines, the monotonic
// clock for idle timeouts. Injected, so that tests can set it.
#pragma once

#include <chrono>
#include <cstdint>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "server/sync.h"

namespace digmap::server {

// Thread-safe.
class Clock {
 public:
  virtual ~Clock() = default;
  // Wall time (created_unix of stored records; a call's deadline is measured against it).
  [[nodiscard]] virtual std::chrono::system_clock::time_point Now() const = 0;
  // Monotonic time (idle timeouts).
  [[nodiscard]] virtual std::chrono::steady_clock::time_point SteadyNow() const = 0;

  [[nodiscard]] std::int64_t NowUnix() const {
    return std::chrono::duration_cast<std::chrono::seconds>(Now().time_since_epoch()).count();
  }
};

// The system's clocks. Lives for the process.
[[nodiscard]] inline Clock& RealClock() {
  class Real final : public Clock {
   public:
    std::chrono::system_clock::time_point Now() const override {
      return std::chrono::system_clock::now();
    }
    std::chrono::steady_clock::time_point SteadyNow() const override {
      return std::chrono::steady_clock::now();
    }
  };
  static Real* const clock = new Real();
  return *clock;
}

// A clock that stands still until a test moves it. Both times move together.
class ManualClock final : public Clock {
 public:
  explicit ManualClock(std::chrono::system_clock::time_point start = std::chrono::system_clock::now())
      : wall_(start), steady_(std::chrono::steady_clock::now()) {}

  std::chrono::system_clock::time_point Now() const override {
    MutexLock lock(&mu_);
    return wall_;
  }
  std::chrono::steady_clock::time_point SteadyNow() const override {
    MutexLock lock(&mu_);
    return steady_;
  }
  void Advance(std::chrono::nanoseconds d) {
    MutexLock lock(&mu_);
    wall_ += std::chrono::duration_cast<std::chrono::system_clock::duration>(d);
    steady_ += std::chrono::duration_cast<std::chrono::steady_clock::duration>(d);
  }

 private:
  mutable absl::Mutex mu_;
  std::chrono::system_clock::time_point wall_ ABSL_GUARDED_BY(mu_);
  std::chrono::steady_clock::time_point steady_ ABSL_GUARDED_BY(mu_);
};

}  // namespace digmap::server
