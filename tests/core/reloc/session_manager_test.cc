// Tests of relocalization sessions: lifecycle, idle expiry with a fake clock, cap, threads.
#include "core/reloc/session_manager.h"

#include <atomic>
#include <thread>

#include "gtest/gtest.h"

namespace digmap::reloc {
namespace {

using std::chrono::seconds;
using TimePoint = std::chrono::steady_clock::time_point;

std::shared_ptr<const RelocMap> TwoNodeMap() {
  NodeMap m;
  EXPECT_TRUE(m.AddNode("pole", {0, 4}).ok());
  EXPECT_TRUE(m.AddNode("toilet", {0, -4}).ok());
  return *RelocMap::Create(std::move(m));
}

Observation Obs() { return {SideObservation{"pole", 4.0}, SideObservation{"toilet", 4.0}}; }

// One candidate per intersection (the tangent point of Obs()), so a step converges.
SessionParams OneCandidateParams() {
  SessionParams p;
  p.tracker.filter.max_heading_slice_rad = 0.0;
  p.tracker.filter.glancing_sin = 0.0;
  return p;
}

struct FakeClock {
  std::shared_ptr<std::atomic<std::int64_t>> s = std::make_shared<std::atomic<std::int64_t>>(0);
  SessionManager::Clock fn() const {
    auto p = s;
    return [p] { return TimePoint(seconds(p->load())); };
  }
};

TEST(SessionManagerTest, LifecycleAndErrors) {
  FakeClock clock;
  SessionParams params = OneCandidateParams();
  auto mgr = SessionManager::Create(params, clock.fn());
  ASSERT_TRUE(mgr.ok());
  auto& m = **mgr;
  ASSERT_TRUE(m.Open("truck-1", TwoNodeMap()).ok());
  EXPECT_EQ(m.Open("truck-1", TwoNodeMap()).code(), absl::StatusCode::kAlreadyExists);
  EXPECT_EQ(m.Open("", TwoNodeMap()).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(m.Open("x", nullptr).code(), absl::StatusCode::kInvalidArgument);
  auto r = m.Step("truck-1", std::nullopt, Obs());
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->converged);
  auto c = m.Candidates("truck-1");
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->size(), 1u);
  EXPECT_EQ(m.Step("nobody", std::nullopt, Obs()).status().code(), absl::StatusCode::kNotFound);
  EXPECT_TRUE(m.Close("truck-1").ok());
  EXPECT_EQ(m.Close("truck-1").code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(m.size(), 0);
}

TEST(SessionManagerTest, IdleSessionsExpire) {
  FakeClock clock;
  SessionParams params;
  params.idle_timeout = seconds(60);
  auto m = *SessionManager::Create(params, clock.fn());
  ASSERT_TRUE(m->Open("a", TwoNodeMap()).ok());
  ASSERT_TRUE(m->Open("b", TwoNodeMap()).ok());
  clock.s->store(50);
  ASSERT_TRUE(m->Step("a", std::nullopt, Obs()).ok());  // refreshes a
  clock.s->store(100);                                  // b idle 100 s, a idle 50 s
  EXPECT_EQ(m->ExpireIdle(), 1);
  EXPECT_EQ(m->size(), 1);
  EXPECT_EQ(m->Step("b", std::nullopt, Obs()).status().code(), absl::StatusCode::kNotFound);
  clock.s->store(111);  // a idle 61 s: gone on next use
  EXPECT_EQ(m->Candidates("a").status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(m->size(), 0);
}

TEST(SessionManagerTest, CapFreesIdleSessions) {
  FakeClock clock;
  SessionParams params;
  params.max_sessions = 2;
  params.idle_timeout = seconds(10);
  auto m = *SessionManager::Create(params, clock.fn());
  ASSERT_TRUE(m->Open("a", TwoNodeMap()).ok());
  ASSERT_TRUE(m->Open("b", TwoNodeMap()).ok());
  EXPECT_EQ(m->Open("c", TwoNodeMap()).code(), absl::StatusCode::kResourceExhausted);
  clock.s->store(11);
  EXPECT_TRUE(m->Open("c", TwoNodeMap()).ok());  // a and b expired
  EXPECT_EQ(m->size(), 1);
  params.max_sessions = 0;
  EXPECT_FALSE(SessionManager::Create(params).ok());
}

// One client cannot take every session: its own cap answers RESOURCE_EXHAUSTED while other
// clients still open theirs; closing one (or its expiry) makes room.
TEST(SessionManagerTest, EachOwnerHasItsOwnCap) {
  FakeClock clock;
  SessionParams params;
  params.max_sessions = 100;
  params.max_sessions_per_owner = 2;
  params.idle_timeout = seconds(10);
  auto m = *SessionManager::Create(params, clock.fn());
  ASSERT_TRUE(m->Open("a1", TwoNodeMap(), "10.0.0.1").ok());
  ASSERT_TRUE(m->Open("a2", TwoNodeMap(), "10.0.0.1").ok());
  const absl::Status third = m->Open("a3", TwoNodeMap(), "10.0.0.1");
  EXPECT_EQ(third.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(third.message().find("holds 2 relocalization sessions"), absl::string_view::npos);
  EXPECT_TRUE(m->Open("b1", TwoNodeMap(), "10.0.0.2").ok());  // another client
  ASSERT_TRUE(m->Close("a1").ok());
  EXPECT_TRUE(m->Open("a3", TwoNodeMap(), "10.0.0.1").ok());
  clock.s->store(11);
  EXPECT_TRUE(m->Open("a4", TwoNodeMap(), "10.0.0.1").ok());  // a2, a3 expired
  params.max_sessions_per_owner = 0;
  EXPECT_FALSE(SessionManager::Create(params).ok());
}

TEST(SessionManagerTest, ConcurrentSessions) {
  auto m = *SessionManager::Create(OneCandidateParams());
  auto map = TwoNodeMap();
  constexpr int kThreads = 4, kSteps = 200;
  for (int t = 0; t < kThreads; ++t) ASSERT_TRUE(m->Open("s" + std::to_string(t), map).ok());
  std::atomic<int> ok{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < kSteps; ++i) {
        // Two threads share each session: steps on one session are serialized.
        auto r = m->Step("s" + std::to_string(t % 2), Odometry{0, 0, 0}, Obs());
        if (r.ok() && r->converged) ++ok;
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(ok.load(), kThreads * kSteps);
  EXPECT_EQ((*m->Candidates("s0")).size(), 1u);
}

}  // namespace
}  // namespace digmap::reloc
