// Cooperative cancellation and deadlines for long-running core calls.
#pragma once

#include <atomic>
#include <chrono>
#include <memory>

#include "absl/status/status.h"

namespace digmap {

// A token that long-running core functions poll. Copies share state: cancelling one
// cancels all. Thread-safe. A default-constructed token never expires.
class CancelToken {
 public:
  using Clock = std::chrono::steady_clock;

  CancelToken() : state_(std::make_shared<State>()) {}

  // A token that expires at `deadline`.
  [[nodiscard]] static CancelToken WithDeadline(Clock::time_point deadline) {
    CancelToken t;
    t.state_->deadline = deadline;
    return t;
  }
  [[nodiscard]] static CancelToken WithTimeout(Clock::duration timeout) {
    return WithDeadline(Clock::now() + timeout);
  }

  void Cancel() const { state_->cancelled.store(true, std::memory_order_relaxed); }

  [[nodiscard]] bool cancelled() const {
    return state_->cancelled.load(std::memory_order_relaxed);
  }
  [[nodiscard]] bool expired() const { return Clock::now() >= state_->deadline; }

  // OK while the work may go on; CANCELLED or DEADLINE_EXCEEDED otherwise.
  // Reads the clock: poll it every few thousand iterations, not per cell.
  [[nodiscard]] absl::Status Check() const {
    if (cancelled()) return absl::CancelledError("operation cancelled");
    if (expired()) return absl::DeadlineExceededError("deadline exceeded");
    return absl::OkStatus();
  }

 private:
  struct State {
    std::atomic<bool> cancelled{false};
    Clock::time_point deadline = Clock::time_point::max();
  };
  std::shared_ptr<State> state_;
};

}  // namespace digmap
