// Relocalization sessions: one tracker per vehicle, by id, expiring when idle.
#pragma once

#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "core/reloc/tracker.h"

namespace digmap::reloc {

struct SessionParams {
  std::chrono::steady_clock::duration idle_timeout = std::chrono::minutes(10);
  int max_sessions = 1000;
  // Live sessions one owner (a client: its token, else its address) may hold, so one client
  // cannot take every session of the server.
  int max_sessions_per_owner = 64;
  TrackerParams tracker;

  [[nodiscard]] absl::Status Validate() const;
};

// Holds many trackers by session id. Thread-safe: calls on different sessions run in
// parallel (one mutex per session), calls on one session are serialized. A session idle for
// longer than idle_timeout (by the injected clock) is gone: the next call that sees it
// (Step, Candidates, Open, ExpireIdle) removes it and reports NOT_FOUND for it.
class SessionManager {
 public:
  using Clock = std::function<std::chrono::steady_clock::time_point()>;

  // `clock` defaults to std::chrono::steady_clock::now. INVALID_ARGUMENT for bad params.
  [[nodiscard]] static absl::StatusOr<std::unique_ptr<SessionManager>> Create(
      const SessionParams& params, Clock clock = nullptr);

  // Starts a session on `map` for `owner`. ALREADY_EXISTS for a live id, INVALID_ARGUMENT
  // for an empty id or a null map, RESOURCE_EXHAUSTED when max_sessions live sessions (or
  // max_sessions_per_owner of `owner`'s) remain after expiring idle ones.
  [[nodiscard]] absl::Status Open(const std::string& id, std::shared_ptr<const RelocMap> map,
                                  const std::string& owner = "");

  // One tracker step (see RelocTracker::Step). NOT_FOUND for an unknown or expired id.
  [[nodiscard]] absl::StatusOr<StepResult> Step(const std::string& id,
                                                const std::optional<Odometry>& odometry,
                                                const Observation& observation);

  // The session's current candidates. NOT_FOUND for an unknown or expired id.
  [[nodiscard]] absl::StatusOr<std::vector<Candidate>> Candidates(const std::string& id);

  // NOT_FOUND for an unknown id.
  [[nodiscard]] absl::Status Close(const std::string& id);

  // Removes every idle session; returns how many.
  int ExpireIdle();

  [[nodiscard]] int size() const;

 private:
  struct Session {
    explicit Session(RelocTracker t) : tracker(std::move(t)) {}
    absl::Mutex mu;
    RelocTracker tracker ABSL_GUARDED_BY(mu);
    std::chrono::steady_clock::time_point last_used;  // guarded by SessionManager::mu_
    std::string owner;                                // set before it is shared
  };
  SessionManager(const SessionParams& params, Clock clock)
      : params_(params), clock_(std::move(clock)) {}
  // The live session or nullptr (removing it when expired); refreshes last_used.
  std::shared_ptr<Session> Touch(const std::string& id) ABSL_LOCKS_EXCLUDED(mu_);
  int ExpireLocked(std::chrono::steady_clock::time_point now) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const SessionParams params_;
  const Clock clock_;
  mutable absl::Mutex mu_;
  std::map<std::string, std::shared_ptr<Session>> sessions_ ABSL_GUARDED_BY(mu_);
};

}  // namespace digmap::reloc
