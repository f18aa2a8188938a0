// Starts the real digmapd binary and talks to it over a loopback gRPC channel.

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "digmap/v1/server.grpc.pb.h"
#include "digmap/v1/site.grpc.pb.h"
#include "tests/server/daemon_process.h"

namespace digmap::server {
namespace {

TEST(DaemonTest, ServesHealthAndInfoThenStopsOnSigterm) {
  DaemonProcess d(DIGMAPD_PATH);
  ASSERT_TRUE(d.Start()) << d.log();
  auto channel = grpc::CreateChannel(d.address(), grpc::InsecureChannelCredentials());

  EXPECT_EQ(HealthCheck(channel, ""), "SERVING");

  auto stub = digmap::v1::ServerInfo::NewStub(channel);
  grpc::ClientContext ctx;
  digmap::v1::GetServerInfoResponse info;
  ASSERT_TRUE(stub->GetServerInfo(&ctx, {}, &info).ok());
  EXPECT_EQ(info.version(), "0.1.0");
  EXPECT_EQ(info.object_classes_size(), 7);
  EXPECT_EQ(info.object_classes(2), "dump_truck");

  // A client that keeps its channel open must not hold the shutdown past the grace period.
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(d.Stop(SIGTERM), 0) << d.log();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(8));
  EXPECT_NE(d.log().find("digmapd stopped"), std::string::npos) << d.log();
}

TEST(DaemonTest, SitesSurviveAKill9AndRestart) {
  char tmpl[] = "/tmp/digmapd_restart_XXXXXX";
  const std::string data_dir = std::string(mkdtemp(tmpl)) + "/data";
  std::int64_t site_id = 0;
  {
    DaemonProcess d(DIGMAPD_PATH, {}, data_dir);
    ASSERT_TRUE(d.Start()) << d.log();
    auto stub = digmap::v1::SiteService::NewStub(
        grpc::CreateChannel(d.address(), grpc::InsecureChannelCredentials()));
    digmap::v1::CreateSiteRequest req;
    req.set_name("restart-me");
    auto* g = req.mutable_grid();
    g->set_crs("EPSG:6691");
    g->set_origin_x(381000.125);
    g->set_origin_y(3951000.375);
    g->set_cell_size(0.25);
    g->set_rows(100);
    g->set_cols(200);
    grpc::ClientContext ctx;
    digmap::v1::Site site;
    ASSERT_TRUE(stub->CreateSite(&ctx, req, &site).ok());
    site_id = site.id();
    EXPECT_EQ(d.Stop(SIGKILL), 128 + SIGKILL);
  }
  DaemonProcess d(DIGMAPD_PATH, {}, data_dir);
  ASSERT_TRUE(d.Start()) << d.log();
  auto channel = grpc::CreateChannel(d.address(), grpc::InsecureChannelCredentials());
  EXPECT_EQ(HealthCheck(channel, ""), "SERVING");
  auto stub = digmap::v1::SiteService::NewStub(channel);
  grpc::ClientContext ctx;
  digmap::v1::GetSiteRequest get;
  get.set_site_id(site_id);
  digmap::v1::Site site;
  ASSERT_TRUE(stub->GetSite(&ctx, get, &site).ok());
  EXPECT_EQ(site.name(), "restart-me");
  EXPECT_DOUBLE_EQ(site.grid().origin_x(), 381000.125);  // float64 end to end
  EXPECT_DOUBLE_EQ(site.grid().origin_y(), 3951000.375);
  EXPECT_EQ(d.Stop(SIGTERM), 0) << d.log();
  std::filesystem::remove_all(std::filesystem::path(data_dir).parent_path());
}

TEST(DaemonTest, RefusesACorruptStore) {
  char tmpl[] = "/tmp/digmapd_corrupt_XXXXXX";
  const std::string root = mkdtemp(tmpl);
  std::filesystem::create_directories(root + "/data");
  std::ofstream(root + "/data/digmap.db") << std::string(10000, 'z');
  DaemonProcess d(DIGMAPD_PATH, {}, root + "/data");
  EXPECT_EQ(d.RunToExit(), 1);
  EXPECT_NE(d.log().find("store"), std::string::npos) << d.log();
  std::filesystem::remove_all(root);
}

TEST(DaemonTest, StopsCleanlyOnSigint) {
  DaemonProcess d(DIGMAPD_PATH);
  ASSERT_TRUE(d.Start()) << d.log();
  EXPECT_EQ(d.Stop(SIGINT), 0) << d.log();
}

TEST(DaemonTest, RefusesBadFlagsWithUsage) {
  DaemonProcess d(DIGMAPD_PATH, {"--workers=zero"});
  EXPECT_EQ(d.RunToExit(), 2);
  EXPECT_NE(d.log().find("not an integer"), std::string::npos) << d.log();
}

TEST(DaemonTest, FailsWhenDataDirIsAFile) {
  const std::string file = "/tmp/digmap_not_a_dir";
  std::ofstream(file) << "x";
  DaemonProcess d(DIGMAPD_PATH, {"--data-dir", file + "/sub"});
  EXPECT_EQ(d.RunToExit(), 1);
  EXPECT_NE(d.log().find("cannot create data dir"), std::string::npos) << d.log();
  std::filesystem::remove(file);
}

}  // namespace
}  // namespace digmap::server
