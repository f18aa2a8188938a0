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

namespace {

std::int64_t Nanos(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
}

}  // namespace

CallWatcher::Watch::Watch(Watch&& other) noexcept
    : watcher_(other.watcher_), id_(other.id_), token_(other.token_), idle_(other.idle_) {
  other.watcher_ = nullptr;
}

void CallWatcher::Watch::Active() const {
  if (idle_ && watcher_ != nullptr) {
    idle_->last_ns.store(Nanos(watcher_->clock_.SteadyNow()), std::memory_order_relaxed);
  }
}

void CallWatcher::Watch::EndIdle() const {
  if (idle_) idle_->ended.store(true, std::memory_order_relaxed);
}

bool CallWatcher::Watch::idle_expired() const {
  return idle_ && idle_->expired.load(std::memory_order_relaxed);
}

CallWatcher::Watch::~Watch() {
  if (watcher_ != nullptr) watcher_->End(id_);
}

CallWatcher::Watch CallWatcher::Begin(grpc::ServerContext* context,
                                      std::chrono::milliseconds idle_timeout) {
  CancelToken token = DeadlineToken(*context, clock_);
  auto idle = std::make_shared<Watch::Idle>();
  idle->last_ns.store(Nanos(clock_.SteadyNow()));
  MutexLock lock(&mu_);
  const std::uint64_t id = next_id_++;
  watched_.emplace(id, Watched{context, token, idle_timeout, idle});
  return Watch(this, id, token, idle_timeout.count() > 0 ? idle : nullptr);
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
    const std::int64_t now = Nanos(clock_.SteadyNow());
    for (auto& [id, w] : watched_) {
      if (!w.token.cancelled() && w.context->IsCancelled()) w.token.Cancel();
      if (w.idle_timeout.count() > 0 && !w.idle->expired.load(std::memory_order_relaxed) &&
          !w.idle->ended.load(std::memory_order_relaxed) &&
          now - w.idle->last_ns.load(std::memory_order_relaxed) >
              std::chrono::duration_cast<std::chrono::nanoseconds>(w.idle_timeout).count()) {
        w.idle->expired.store(true, std::memory_order_relaxed);
        w.token.Cancel();
        w.context->TryCancel();
      }
    }
  }
}

}  // namespace digmap::server
