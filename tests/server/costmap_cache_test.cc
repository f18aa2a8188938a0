// CostmapCache: one build per key, a byte budget with least-recently-used eviction, the
// memory guard in front of new builds, and status messages cut to a size every client
// accepts.
#include <gtest/gtest.h>

#include "core/plan/costmap.h"
#include "server/memory_guard.h"
#include "server/site_snapshot.h"
#include "server/status_util.h"

namespace digmap::server {
namespace {

// A small costmap (no obstacles) on a rows x cols grid.
std::shared_ptr<const plan::Costmap> MakeCostmap(int rows, int cols) {
  SiteGrid grid;
  grid.rows = rows;
  grid.cols = cols;
  Layer objects(rows, cols);  // NaN: free
  plan::ObstacleInputs in;
  in.objects = &objects;
  auto built = plan::Costmap::Build(grid, in, nullptr);
  EXPECT_TRUE(built.ok()) << built.status();
  return std::make_shared<const plan::Costmap>(std::move(*built));
}

TEST(CostmapCacheTest, BuildsOncePerKeyAndEvictsTheLeastRecentlyUsedOverBudget) {
  const std::size_t one = CostmapCache::BytesOf(*MakeCostmap(100, 100));
  EXPECT_EQ(one, 102u * 102 * 5 + 100u * 100 * 8);
  CostmapCache cache(3 * one);  // room for three
  int builds = 0;
  auto get = [&](const std::string& key) {
    auto got = cache.GetOrBuild(key, [&]() -> absl::StatusOr<std::shared_ptr<const plan::Costmap>> {
      ++builds;
      return MakeCostmap(100, 100);
    });
    EXPECT_TRUE(got.ok());
    return got.ok() ? *got : nullptr;
  };
  auto a = get("a");
  EXPECT_EQ(get("a"), a);  // the same object, built once
  EXPECT_EQ(builds, 1);
  get("b");
  get("c");
  EXPECT_EQ(cache.bytes(), 3 * one);
  get("a");  // a is now the most recent: b is the least
  get("d");  // over budget: b goes
  EXPECT_EQ(cache.size(), 3u);
  EXPECT_EQ(cache.bytes(), 3 * one);
  EXPECT_EQ(builds, 4);
  get("a");
  get("c");
  get("d");
  EXPECT_EQ(builds, 4) << "a, c and d stayed";
  get("b");
  EXPECT_EQ(builds, 5) << "b was evicted and is built again";
  // 300 distinct keys (e.g. PlanPath weights) never hold more than the budget.
  for (int k = 0; k < 300; ++k) get("w" + std::to_string(k));
  EXPECT_LE(cache.bytes(), 3 * one);
  // A query still holding an evicted costmap keeps it alive.
  EXPECT_EQ(a->grid().rows, 100);
}

TEST(CostmapCacheTest, AFailedBuildIsNotCached) {
  CostmapCache cache;
  int builds = 0;
  auto fail = [&]() -> absl::StatusOr<std::shared_ptr<const plan::Costmap>> {
    ++builds;
    return absl::CancelledError("cancelled");
  };
  EXPECT_EQ(cache.GetOrBuild("k", fail).status().code(), absl::StatusCode::kCancelled);
  EXPECT_EQ(cache.GetOrBuild("k", fail).status().code(), absl::StatusCode::kCancelled);
  EXPECT_EQ(builds, 2);
  EXPECT_EQ(cache.size(), 0u);
}

TEST(MemoryGuardTest, RefusesAboveTheCapCountsRefusalsAndIsOffAtZero) {
  std::int64_t rss = 100 << 20;
  const MemoryGuard guard(200, [&] { return rss; });
  EXPECT_EQ(guard.cap_bytes(), std::int64_t{200} << 20);
  EXPECT_TRUE(guard.Admit("an export").ok());
  rss = (200 << 20) + 1;
  const absl::Status refused = guard.Admit("an export");
  EXPECT_EQ(refused.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(refused.message().find("server memory above max_rss_mb (RSS 200 MiB > 200 MiB): "
                                   "an export refused"),
            std::string::npos)
      << refused;
  EXPECT_EQ(guard.refused(), 1);
  int reads = 0;
  const MemoryGuard off(0, [&] { return ++reads, std::int64_t{1} << 40; });
  EXPECT_TRUE(off.Admit("anything").ok());
  EXPECT_EQ(reads, 0) << "off: RSS is not even read";
  EXPECT_TRUE(Admit(nullptr, "no guard").ok());
}

// As SiteQueries::Costmap uses it: the guard inside the cache's builder, so a cached
// costmap is served above the cap and only a new one is refused.
TEST(MemoryGuardTest, ACachedCostmapIsServedAboveTheCapANewOneIsNot) {
  std::int64_t rss = 0;
  const MemoryGuard guard(64, [&] { return rss; });
  CostmapCache cache;
  auto get = [&](const std::string& key) {
    return cache.GetOrBuild(key, [&]() -> absl::StatusOr<std::shared_ptr<const plan::Costmap>> {
      if (auto st = guard.Admit("a query that needs a new costmap"); !st.ok()) return st;
      return MakeCostmap(50, 50);
    });
  };
  ASSERT_TRUE(get("weight 4").ok());
  rss = std::int64_t{65} << 20;
  EXPECT_TRUE(get("weight 4").ok());
  EXPECT_EQ(get("weight 2").status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(cache.size(), 1u);
  rss = 0;
  EXPECT_TRUE(get("weight 2").ok()) << "below the cap again: built";
}

TEST(StatusMessageTest, LongMessagesAreCutAtACharacterBoundary) {
  EXPECT_EQ(ToGrpc(absl::InvalidArgumentError("short")).error_message(), "short");
  std::string big = "bad name '";
  for (int i = 0; i < 5000; ++i) big += "\xc3\xa9";  // 'é', two bytes each
  const grpc::Status st = ToGrpc(absl::InvalidArgumentError(big));
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_LE(st.error_message().size(), kMaxStatusMessageBytes);
  EXPECT_NE(st.error_message().find(" more bytes)"), std::string::npos);
  // No character is split: the kept prefix is whole two-byte characters after the ASCII.
  const std::string kept = st.error_message().substr(0, st.error_message().find("..."));
  EXPECT_EQ((kept.size() - 10) % 2, 0u);
}

}  // namespace
}  // namespace digmap::server
