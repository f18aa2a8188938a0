// server/access.h: the method table covers every RPC, tokens and their hashes, roles.
#include <gtest/gtest.h>

#include <set>

#include "server/access.h"
#include "server/store/sqlite_store.h"
#include "tests/server/digmap_methods.h"
#include "tests/server/test_sites.h"

namespace digmap::server {
namespace {

// A new RPC must be classified before it can ship: unlisted methods are denied when auth
// is on, so this test fails first.
TEST(AccessTableTest, EveryDigmapV1MethodHasARule) {
  const std::set<std::string> methods = DigmapV1Methods();
  ASSERT_GE(methods.size(), 28u);  // the pool is linked in (the services of 2026-12)
  const auto& table = AccessTable();
  for (const std::string& m : methods) {
    auto it = table.find(m);
    ASSERT_NE(it, table.end()) << m << " has no entry in AccessTable() (server/access.cc)";
    EXPECT_EQ(it->second.kind, MethodRule::Kind::kToken) << m << ": digmap.v1 is never public";
    EXPECT_TRUE(it->second.handler_checks) << m;
  }
  for (const auto& [name, rule] : table) {
    if (name.rfind("/digmap.v1.", 0) == 0) {
      EXPECT_TRUE(methods.count(name)) << name << ": stale entry";
    }
  }
  EXPECT_EQ(table.at("/grpc.health.v1.Health/Check").kind, MethodRule::Kind::kPublic);
  EXPECT_EQ(table.at("/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo").min_role,
            Role::kAdmin);
  EXPECT_EQ(table.at("/digmap.v1.ServerInfo/GetServerInfo").min_role, Role::kAdmin);
}

TEST(AccessTableTest, TokensAreRandomAndStoredAsHashesOnly) {
  auto store = OpenSqliteStore(":memory:");
  ASSERT_TRUE(store.ok());
  auto site = (*store)->CreateSite(testing::SmallSite("a"));
  ASSERT_TRUE(site.ok());
  TokenRecord rec;
  auto t1 = CreateToken(**store, Role::kOperator, {site->id}, "crew", &rec);
  auto t2 = CreateToken(**store, Role::kAdmin, {}, "", nullptr);
  ASSERT_TRUE(t1.ok() && t2.ok());
  EXPECT_NE(*t1, *t2);
  EXPECT_EQ(t1->size(), 4u + 64u);  // "dgm_" + 256 bits in hex
  EXPECT_EQ(rec.hash, HashToken(*t1));
  EXPECT_EQ(rec.hash.size(), 64u);
  auto listed = (*store)->ListTokens();
  ASSERT_TRUE(listed.ok());
  ASSERT_EQ(listed->size(), 2u);
  for (const TokenRecord& t : *listed) {
    EXPECT_NE(t.hash, *t1);
    EXPECT_NE(t.hash, *t2);
  }
  EXPECT_EQ((*listed)[0].site_ids, std::vector<std::int64_t>{site->id});
  EXPECT_EQ((*listed)[0].role, "operator");
  // Scope rules and revocation.
  EXPECT_EQ(CreateToken(**store, Role::kAdmin, {site->id}, "", nullptr).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(CreateToken(**store, Role::kVehicle, {}, "", nullptr).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(CreateToken(**store, Role::kVehicle, {site->id + 100}, "", nullptr).status().code(),
            absl::StatusCode::kNotFound);
  EXPECT_TRUE((*store)->RevokeToken(rec.id).ok());
  EXPECT_EQ((*store)->RevokeToken(rec.id).code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ((*store)->RevokeToken(999).code(), absl::StatusCode::kNotFound);
  listed = (*store)->ListTokens();
  ASSERT_TRUE(listed.ok());
  EXPECT_GT((*listed)[0].revoked_unix, 0);
}

TEST(AccessTableTest, RolesAreOrderedAndNamed) {
  EXPECT_LT(Role::kVehicle, Role::kOperator);
  EXPECT_LT(Role::kOperator, Role::kAdmin);
  for (Role r : {Role::kVehicle, Role::kOperator, Role::kAdmin})
    EXPECT_EQ(RoleFromName(RoleName(r)), r);
  EXPECT_FALSE(RoleFromName("root").has_value());
  Principal vehicle{1, "", Role::kVehicle, {3}};
  EXPECT_TRUE(vehicle.MayUseSite(3));
  EXPECT_FALSE(vehicle.MayUseSite(4));
  Principal admin{2, "", Role::kAdmin, {}};
  EXPECT_TRUE(admin.MayUseSite(4));
}

TEST(AccessTableTest, AuthOffAllowsEverything) {
  EXPECT_FALSE(AccessControl::Off().enabled());
  std::optional<Principal> who = Principal{};
  EXPECT_TRUE(AccessControl::Off().Check(nullptr, &who).ok());
  EXPECT_FALSE(who.has_value());
}

}  // namespace
}  // namespace digmap::server
