// Starts the real digmapd binary and talks to it over a loopback gRPC channel.

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "digmap/v1/server.grpc.pb.h"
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
