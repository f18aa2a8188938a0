// Call deadlines and cancellation.
#include "server/call_context.h"

#include "server/sync.h"

namespace digmap::server {

CancelToken DeadlineToken(const grpc::ServerContext& context, const Clock& clock) {
  const auto remaining = context.deadline() - clock.Now();
  if (remaining > std::chrono::hours(24 * 365)) return CancelToken();
  return CancelToken::WithTimeout(
      std::chrono::duration_cast<CancelToken::Clock::duration>(remaining));
}

CallWatcher::CallWatcher(const Clock& clock, std::chrono::milliseconds poll)
    : clock_(clock), poll_(poll), thread_([this] { Run(); }) {}

CallWatcher::~CallWatcher() {
  {
    MutexLock lock(&mu_);
    stopping_ = true;
  }
  thread_.join();
}

CallWatcher::Watch::Watch(Watch&& other) noexcept
    : watcher_(other.watcher_), id_(other.id_), token_(other.token_) {
  other.watcher_ = nullptr;
}

CallWatcher::Watch::~Watch() {
  if (watcher_ != nullptr) watcher_->End(id_);
}

CallWatcher::Watch CallWatcher::Begin(grpc::ServerContext* context) {
  CancelToken token = DeadlineToken(*context, clock_);
  MutexLock lock(&mu_);
  const std::uint64_t id = next_id_++;
  watched_.emplace(id, Watched{context, token});
  return Watch(this, id, token);
}

void CallWatcher::End(std::uint64_t id) {
  MutexLock lock(&mu_);
  watched_.erase(id);
}

void CallWatcher::Run() {
  MutexLock lock(&mu_);
  while (!AwaitWithTimeout(
      mu_, [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return Stopping(); }, poll_)) {
    // Under the lock: a watched call's handler cannot return (End waits), so its context
    // lives while it is polled.
    for (auto& [id, w] : watched_) {
      if (!w.token.cancelled() && w.context->IsCancelled()) w.token.Cancel();
    }
  }
}

}  // namespace digmap::server
