// Relocalization sessions.
#include "core/reloc/session_manager.h"

#include <algorithm>

#include "absl/strings/str_cat.h"

namespace digmap::reloc {

absl::Status SessionParams::Validate() const {
  if (idle_timeout <= std::chrono::steady_clock::duration::zero()) {
    return absl::InvalidArgumentError("idle_timeout must be > 0");
  }
  if (max_sessions < 1) return absl::InvalidArgumentError("max_sessions must be >= 1");
  if (max_sessions_per_owner < 1) {
    return absl::InvalidArgumentError("max_sessions_per_owner must be >= 1");
  }
  return tracker.Validate();
}

absl::StatusOr<std::unique_ptr<SessionManager>> SessionManager::Create(const SessionParams& params,
                                                                       Clock clock) {
  if (absl::Status st = params.Validate(); !st.ok()) return st;
  if (!clock) clock = [] { return std::chrono::steady_clock::now(); };
  return std::unique_ptr<SessionManager>(new SessionManager(params, std::move(clock)));
}

int SessionManager::ExpireLocked(std::chrono::steady_clock::time_point now) {
  int removed = 0;
  for (auto it = sessions_.begin(); it != sessions_.end();) {
    if (now - it->second->last_used > params_.idle_timeout) {
      it = sessions_.erase(it);
      ++removed;
    } else {
      ++it;
    }
  }
  return removed;
}

absl::Status SessionManager::Open(const std::string& id, std::shared_ptr<const RelocMap> map,
                                  const std::string& owner) {
  if (id.empty()) return absl::InvalidArgumentError("empty session id");
  auto tracker = RelocTracker::Create(std::move(map), params_.tracker);
  if (!tracker.ok()) return tracker.status();
  const auto now = clock_();
  absl::MutexLock lock(&mu_);
  ExpireLocked(now);
  if (sessions_.count(id) > 0) {
    return absl::AlreadyExistsError(absl::StrCat("session '", id, "' already exists"));
  }
  if (static_cast<int>(sessions_.size()) >= params_.max_sessions) {
    return absl::ResourceExhaustedError(
        absl::StrCat("too many relocalization sessions (", params_.max_sessions, ")"));
  }
  const auto owned = std::count_if(sessions_.begin(), sessions_.end(),
                                   [&](const auto& s) { return s.second->owner == owner; });
  if (owned >= params_.max_sessions_per_owner) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "this client holds ", owned, " relocalization sessions, the most one may (",
        params_.max_sessions_per_owner, "): end one (EndRelocalization) or let one expire"));
  }
  auto session = std::make_shared<Session>(*std::move(tracker));
  session->last_used = now;
  session->owner = owner;
  sessions_.emplace(id, std::move(session));
  return absl::OkStatus();
}

std::shared_ptr<SessionManager::Session> SessionManager::Touch(const std::string& id) {
  const auto now = clock_();
  absl::MutexLock lock(&mu_);
  auto it = sessions_.find(id);
  if (it == sessions_.end()) return nullptr;
  if (now - it->second->last_used > params_.idle_timeout) {
    sessions_.erase(it);
    return nullptr;
  }
  it->second->last_used = now;
  return it->second;
}

absl::StatusOr<StepResult> SessionManager::Step(const std::string& id,
                                                const std::optional<Odometry>& odometry,
                                                const Observation& observation) {
  std::shared_ptr<Session> s = Touch(id);
  if (s == nullptr) return absl::NotFoundError(absl::StrCat("no session '", id, "'"));
  absl::MutexLock lock(&s->mu);
  return s->tracker.Step(odometry, observation);
}

absl::StatusOr<std::vector<Candidate>> SessionManager::Candidates(const std::string& id) {
  std::shared_ptr<Session> s = Touch(id);
  if (s == nullptr) return absl::NotFoundError(absl::StrCat("no session '", id, "'"));
  absl::MutexLock lock(&s->mu);
  return s->tracker.candidates();
}

absl::Status SessionManager::Close(const std::string& id) {
  absl::MutexLock lock(&mu_);
  if (sessions_.erase(id) == 0) return absl::NotFoundError(absl::StrCat("no session '", id, "'"));
  return absl::OkStatus();
}

int SessionManager::ExpireIdle() {
  const auto now = clock_();
  absl::MutexLock lock(&mu_);
  return ExpireLocked(now);
}

int SessionManager::size() const {
  absl::MutexLock lock(&mu_);
  return static_cast<int>(sessions_.size());
}

}  // namespace digmap::reloc
