// Locking for server/: absl::Mutex with clang's thread-safety annotations, through scoped
// locks that also tell ThreadSanitizer about every acquire and release. Debian's abseil is
// built without TSan, so an absl::Mutex is invisible to it unless annotated here; always
// lock through these (never mu.Lock() or absl::MutexLock) in server code.
#pragma once

#include <chrono>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"

#if defined(__SANITIZE_THREAD__)
#define DIGMAP_TSAN 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define DIGMAP_TSAN 1
#endif
#endif

#ifdef DIGMAP_TSAN
extern "C" void __tsan_acquire(void* addr);
extern "C" void __tsan_release(void* addr);
#endif

namespace digmap::server {

namespace sync_internal {
inline void Acquired([[maybe_unused]] const absl::Mutex* mu) {
#ifdef DIGMAP_TSAN
  __tsan_acquire(const_cast<absl::Mutex*>(mu));
#endif
}
inline void Releasing([[maybe_unused]] const absl::Mutex* mu) {
#ifdef DIGMAP_TSAN
  __tsan_release(const_cast<absl::Mutex*>(mu));
#endif
}
}  // namespace sync_internal

// Holds `mu` exclusively for its scope.
class ABSL_SCOPED_LOCKABLE MutexLock {
 public:
  explicit MutexLock(absl::Mutex* mu) ABSL_EXCLUSIVE_LOCK_FUNCTION(mu) : mu_(mu) {
    mu_->Lock();
    sync_internal::Acquired(mu_);
  }
  ~MutexLock() ABSL_UNLOCK_FUNCTION() {
    sync_internal::Releasing(mu_);
    mu_->Unlock();
  }
  MutexLock(const MutexLock&) = delete;
  MutexLock& operator=(const MutexLock&) = delete;

 private:
  absl::Mutex* const mu_;
};

// Holds `mu` shared for its scope.
class ABSL_SCOPED_LOCKABLE ReaderMutexLock {
 public:
  explicit ReaderMutexLock(absl::Mutex* mu) ABSL_SHARED_LOCK_FUNCTION(mu) : mu_(mu) {
    mu_->ReaderLock();
    sync_internal::Acquired(mu_);
  }
  ~ReaderMutexLock() ABSL_UNLOCK_FUNCTION() {
    sync_internal::Releasing(mu_);
    mu_->ReaderUnlock();
  }
  ReaderMutexLock(const ReaderMutexLock&) = delete;
  ReaderMutexLock& operator=(const ReaderMutexLock&) = delete;

 private:
  absl::Mutex* const mu_;
};

// Holds `mu` exclusively for its scope when it was free at construction (held()). Not
// seen by the thread-safety analysis: guard nothing annotated with such a mutex.
class TryMutexLock {
 public:
  explicit TryMutexLock(absl::Mutex* mu) ABSL_NO_THREAD_SAFETY_ANALYSIS : mu_(mu),
                                                                          held_(mu->TryLock()) {
    if (held_) sync_internal::Acquired(mu_);
  }
  ~TryMutexLock() ABSL_NO_THREAD_SAFETY_ANALYSIS {
    if (!held_) return;
    sync_internal::Releasing(mu_);
    mu_->Unlock();
  }
  [[nodiscard]] bool held() const { return held_; }
  TryMutexLock(const TryMutexLock&) = delete;
  TryMutexLock& operator=(const TryMutexLock&) = delete;

 private:
  absl::Mutex* const mu_;
  const bool held_;
};

namespace sync_internal {
// A condition absl::Mutex evaluates, wherever it does (the waiting thread, or the one that
// unlocks), seen by ThreadSanitizer as evaluated under the lock.
template <typename Cond>
struct AnnotatedCondition {
  const absl::Mutex* mu;
  const Cond* cond;
  static bool Eval(AnnotatedCondition* c) ABSL_NO_THREAD_SAFETY_ANALYSIS {
    Acquired(c->mu);
    const bool met = (*c->cond)();
    Releasing(c->mu);
    return met;
  }
};
}  // namespace sync_internal

// Releases `mu` (held exclusively) until `condition()` holds, then holds it again.
// `condition` is evaluated with `mu` held (annotate it ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu)).
template <typename Cond>
void Await(absl::Mutex& mu, const Cond& condition) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu) {
  sync_internal::AnnotatedCondition<Cond> c{&mu, &condition};
  sync_internal::Releasing(&mu);
  mu.Await(absl::Condition(&sync_internal::AnnotatedCondition<Cond>::Eval, &c));
  sync_internal::Acquired(&mu);
}

// Await for at most `timeout`; whether `condition()` holds.
template <typename Cond>
bool AwaitWithTimeout(absl::Mutex& mu, const Cond& condition, std::chrono::nanoseconds timeout)
    ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu) {
  sync_internal::AnnotatedCondition<Cond> c{&mu, &condition};
  sync_internal::Releasing(&mu);
  const bool met = mu.AwaitWithTimeout(
      absl::Condition(&sync_internal::AnnotatedCondition<Cond>::Eval, &c), absl::FromChrono(timeout));
  sync_internal::Acquired(&mu);
  return met;
}

}  // namespace digmap::server
