// The life of a call as a CancelToken: it expires at the call's deadline and is cancelled
// soon after the client cancels the call or disconnects, so long work (an upload's
// pipeline, a training, a costmap) stops instead of running for nobody.
#pragma once

#include <grpcpp/server_context.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <thread>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "core/common/cancel.h"
#include "server/clock.h"

namespace digmap::server {

// A token that expires at the call's deadline as `clock` tells time (none when the client
// set none). Client cancellation is not seen by it: see CallWatcher.
[[nodiscard]] CancelToken DeadlineToken(const grpc::ServerContext& context, const Clock& clock);

// Polls the calls it watches and cancels their tokens once gRPC reports them cancelled
// (client cancel, disconnect, deadline). One thread for all calls. Thread-safe.
class CallWatcher {
 public:
  // `poll`: how often the watched calls are looked at (the latency of a cancel).
  explicit CallWatcher(const Clock& clock,
                       std::chrono::milliseconds poll = std::chrono::milliseconds(100));
  ~CallWatcher();  // stops the thread; no Watch may outlive it
  CallWatcher(const CallWatcher&) = delete;
  CallWatcher& operator=(const CallWatcher&) = delete;

  // A call's token for its scope. Destroy it before the handler returns.
  class Watch {
   public:
    Watch(Watch&& other) noexcept;
    Watch& operator=(Watch&&) = delete;
    ~Watch();
    [[nodiscard]] const CancelToken& token() const { return token_; }
    // The client sent something: the idle clock starts again (streams with an idle timeout).
    void Active() const;
    // The client has sent all it will (the server works now): no idle timeout from here.
    void EndIdle() const;
    // Whether the watcher cancelled the call because the client sent nothing for its idle
    // timeout.
    [[nodiscard]] bool idle_expired() const;

   private:
    friend class CallWatcher;
    struct Idle {
      std::atomic<std::int64_t> last_ns{0};  // Clock::SteadyNow of the last activity
      std::atomic<bool> expired{false};
      std::atomic<bool> ended{false};  // EndIdle
    };
    Watch(CallWatcher* watcher, std::uint64_t id, CancelToken token, std::shared_ptr<Idle> idle)
        : watcher_(watcher), id_(id), token_(std::move(token)), idle_(std::move(idle)) {}
    CallWatcher* watcher_;
    std::uint64_t id_;
    CancelToken token_;
    std::shared_ptr<Idle> idle_;
  };

  // Starts watching `context` (which must outlive the Watch): its token expires at the
  // call's deadline and is cancelled within about `poll` of the call's cancellation. With
  // an `idle_timeout` (> 0), a call whose client sends nothing (Watch::Active) for that long
  // is cancelled (grpc TryCancel: a blocked Read returns, the handler ends and frees what
  // the call held) and its token too: a stalled upload does not hold its memory forever.
  [[nodiscard]] Watch Begin(grpc::ServerContext* context,
                            std::chrono::milliseconds idle_timeout = std::chrono::milliseconds(0));

  [[nodiscard]] const Clock& clock() const { return clock_; }

 private:
  struct Watched {
    grpc::ServerContext* context;
    CancelToken token;
    std::chrono::milliseconds idle_timeout;
    std::shared_ptr<Watch::Idle> idle;
  };
  void Run();
  void End(std::uint64_t id);
  [[nodiscard]] bool Stopping() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return stopping_; }

  const Clock& clock_;
  const std::chrono::milliseconds poll_;
  absl::Mutex mu_;
  std::map<std::uint64_t, Watched> watched_ ABSL_GUARDED_BY(mu_);
  std::uint64_t next_id_ ABSL_GUARDED_BY(mu_) = 1;
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::thread thread_;
};

}  // namespace digmap::server
