// Tests for the cancel/deadline token.
#include "core/common/cancel.h"

#include <gtest/gtest.h>

namespace digmap {
namespace {

TEST(CancelTokenTest, DefaultNeverExpires) {
  CancelToken t;
  EXPECT_TRUE(t.Check().ok());
  EXPECT_FALSE(t.cancelled());
}

TEST(CancelTokenTest, CancelIsSharedByCopies) {
  CancelToken a;
  CancelToken b = a;
  b.Cancel();
  EXPECT_TRUE(a.cancelled());
  EXPECT_EQ(a.Check().code(), absl::StatusCode::kCancelled);
}

TEST(CancelTokenTest, PastDeadlineIsExceeded) {
  auto t = CancelToken::WithDeadline(CancelToken::Clock::now() - std::chrono::seconds(1));
  EXPECT_EQ(t.Check().code(), absl::StatusCode::kDeadlineExceeded);
}

}  // namespace
}  // namespace digmap
