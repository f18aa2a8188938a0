// A fixed pool of worker threads that runs flight ingests off the RPC threads, with progress
// reporting to watchers. Thread-safe.
#pragma once

#include <chrono>
#include <cstdint>
#include <atomic>
#include <deque>
#include <functional>
#include <future>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"

namespace digmap::server {

// One progress event of a running upload.
struct ProgressEvent {
  std::int64_t site_id = 0;
  std::string upload_id;
  int stage = 0;          // v1::Stage value
  double fraction = 0.0;  // [0, 1]
  std::string message;
  std::int64_t flight_id = 0;
};

// Receives every progress event of every site; Watch() lets RPC handlers wait for them.
class ProgressHub {
 public:
  void Publish(ProgressEvent event);
  // Blocks until an event newer than `*cursor` exists for `site_id` or `timeout` passes;
  // returns the new events and advances the cursor.
  [[nodiscard]] std::vector<ProgressEvent> WaitForEvents(std::int64_t site_id,
                                                         std::uint64_t* cursor,
                                                         std::chrono::milliseconds timeout);
  // The sequence number of the newest event (a cursor that skips the history).
  [[nodiscard]] std::uint64_t Latest() const;

 private:
  static constexpr std::size_t kHistory = 1024;
  mutable absl::Mutex mu_;
  std::deque<std::pair<std::uint64_t, ProgressEvent>> events_ ABSL_GUARDED_BY(mu_);
  std::uint64_t next_seq_ ABSL_GUARDED_BY(mu_) = 1;
};

// Puts the calling thread at the lowest CPU priority (SCHED_IDLE, else nice 19); threads it
// starts inherit it. The ingest workers call it; so does background store maintenance.
void LowerIngestPriority();

class IngestQueue {
 public:
  // At most `max_queued` jobs wait (beyond the running ones); Submit answers
  // RESOURCE_EXHAUSTED when that many are already waiting.
  explicit IngestQueue(int workers, std::size_t max_queued = 64);
  ~IngestQueue();  // finishes running jobs, drops queued ones (their futures get CANCELLED)
  IngestQueue(const IngestQueue&) = delete;
  IngestQueue& operator=(const IngestQueue&) = delete;

  // Queues `job`; the future holds its status. UNAVAILABLE after Stop(), RESOURCE_EXHAUSTED
  // when the queue is full.
  [[nodiscard]] std::future<absl::Status> Submit(std::function<absl::Status()> job);
  // Stops accepting jobs and joins the workers after the running jobs end.
  void Stop();
  // Jobs waiting, and jobs running now (for metrics).
  [[nodiscard]] std::size_t queued() const ABSL_LOCKS_EXCLUDED(mu_);
  [[nodiscard]] int running() const { return running_.load(std::memory_order_relaxed); }

 private:
  void Run();
  [[nodiscard]] bool HasWork() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return stopping_ || !jobs_.empty();
  }

  mutable absl::Mutex mu_;
  const std::size_t max_queued_;
  std::atomic<int> running_{0};
  struct Job {
    std::function<absl::Status()> run;
    std::promise<absl::Status> done;
  };
  std::deque<Job> jobs_ ABSL_GUARDED_BY(mu_);
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::vector<std::thread> workers_;  // touched by the constructor and Stop only
  absl::Mutex stop_mu_;               // one Stop joins the workers
};

}  // namespace digmap::server
