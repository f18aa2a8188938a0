// IngestQueue and ProgressHub.
#include "server/ingest_queue.h"

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include "absl/strings/str_cat.h"
#include "server/sync.h"

namespace digmap::server {

void ProgressHub::Publish(ProgressEvent event) {
  MutexLock lock(&mu_);
  events_.emplace_back(next_seq_++, std::move(event));
  if (events_.size() > kHistory) events_.pop_front();
}

std::uint64_t ProgressHub::Latest() const {
  MutexLock lock(&mu_);
  return next_seq_ - 1;
}

std::vector<ProgressEvent> ProgressHub::WaitForEvents(std::int64_t site_id, std::uint64_t* cursor,
                                                      std::chrono::milliseconds timeout) {
  MutexLock lock(&mu_);
  const std::uint64_t seen = *cursor;
  auto newer = [this, seen]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return next_seq_ - 1 > seen; };
  (void)AwaitWithTimeout(mu_, newer, timeout);
  std::vector<ProgressEvent> out;
  for (const auto& [seq, ev] : events_) {
    if (seq > *cursor && ev.site_id == site_id) out.push_back(ev);
  }
  *cursor = next_seq_ - 1;
  return out;
}

IngestQueue::IngestQueue(int workers, std::size_t max_queued) : max_queued_(max_queued) {
  for (int i = 0; i < workers; ++i) workers_.emplace_back([this] { Run(); });
}

IngestQueue::~IngestQueue() { Stop(); }

std::future<absl::Status> IngestQueue::Submit(std::function<absl::Status()> job) {
  Job j{std::move(job), {}};
  auto future = j.done.get_future();
  MutexLock lock(&mu_);
  if (stopping_) {
    j.done.set_value(absl::UnavailableError("server is shutting down"));
    return future;
  }
  if (jobs_.size() >= max_queued_) {
    j.done.set_value(absl::ResourceExhaustedError(absl::StrCat(
        "the ingest queue is full (", max_queued_, " uploads waiting); retry later")));
    return future;
  }
  jobs_.push_back(std::move(j));
  return future;
}

void IngestQueue::Stop() {
  MutexLock stop(&stop_mu_);
  std::deque<Job> dropped;
  {
    MutexLock lock(&mu_);
    stopping_ = true;
    dropped.swap(jobs_);
  }
  for (auto& t : workers_) {
    if (t.joinable()) t.join();
  }
  workers_.clear();
  // Queued jobs never ran: their waiters get a status instead of a broken promise.
  for (auto& job : dropped) {
    job.done.set_value(absl::CancelledError("server shut down before the upload was processed"));
  }
}

void LowerIngestPriority() {
  // SCHED_IDLE: the kernel runs this thread only when no normal thread wants the core, and
  // a waking RPC thread preempts it at once (nice 10 still cost queries ~3 ms at p99: CFS
  // lets a niced thread finish its slice). Where the policy is refused, nice 19.
  const sched_param param{};
  if (pthread_setschedparam(pthread_self(), SCHED_IDLE, &param) == 0) return;
  (void)setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 19);
}

std::size_t IngestQueue::queued() const {
  MutexLock lock(&mu_);
  return jobs_.size();
}

void IngestQueue::Run() {
  // Ingest yields the CPU to the RPC threads: queries keep their latency during an upload.
  // Threads the job starts (tile compression, region extraction) inherit the policy.
  LowerIngestPriority();
  while (true) {
    Job job;
    {
      MutexLock lock(&mu_);
      Await(mu_, [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return HasWork(); });
      if (stopping_ || jobs_.empty()) return;
      job = std::move(jobs_.front());
      jobs_.pop_front();
    }
    absl::Status st;
    running_.fetch_add(1, std::memory_order_relaxed);
    try {
      st = job.run();
    } catch (const std::exception& e) {
      st = absl::InternalError(std::string("ingest failed: ") + e.what());
    }
    running_.fetch_sub(1, std::memory_order_relaxed);
    job.done.set_value(std::move(st));
  }
}

}  // namespace digmap::server
