// Starts the real digmapd binary and talks to it over a loopback gRPC channel.

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <thread>

#include "absl/strings/str_cat.h"
#include "core/export/geotiff_writer.h"
#include "core/sim/site_simulator.h"
#include "digmap/v1/flight.grpc.pb.h"
#include "digmap/v1/operations.grpc.pb.h"
#include "digmap/v1/query.grpc.pb.h"
#include "digmap/v1/server.grpc.pb.h"
#include "digmap/v1/site.grpc.pb.h"
#include "tests/server/daemon_process.h"
#include "tests/server/sim_site.h"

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

TEST(DaemonTest, ASecondDaemonOnTheSameDataDirIsRefused) {
  char tmpl[] = "/tmp/digmapd_twice_XXXXXX";
  const std::string root = mkdtemp(tmpl);
  DaemonProcess first(DIGMAPD_PATH, {}, root + "/data");
  ASSERT_TRUE(first.Start()) << first.log();
  DaemonProcess second(DIGMAPD_PATH, {}, root + "/data");
  EXPECT_EQ(second.RunToExit(), 1);
  EXPECT_NE(second.log().find("is in use by another digmapd (pid"), std::string::npos)
      << second.log();
  // The first one serves on; after a SIGKILL the lock is gone with it.
  EXPECT_EQ(HealthCheck(grpc::CreateChannel(first.address(), grpc::InsecureChannelCredentials()), ""),
            "SERVING");
  EXPECT_EQ(first.Stop(SIGKILL), 128 + SIGKILL);
  DaemonProcess third(DIGMAPD_PATH, {}, root + "/data");
  ASSERT_TRUE(third.Start()) << third.log();
  EXPECT_EQ(third.Stop(SIGTERM), 0) << third.log();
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

const SimSite& TinySite() {
  static const SimSite* site = new SimSite(MakeSimSite(60.0));
  return *site;
}

std::unique_ptr<grpc::ClientContext> Ctx(int seconds = 60) { return DeadlineContext(seconds); }

std::int64_t CreateSite(const std::shared_ptr<grpc::Channel>& channel, const std::string& name,
                        const SimSite& sim) {
  digmap::v1::Site site;
  auto st = digmap::v1::SiteService::NewStub(channel)->CreateSite(
      Ctx().get(), SiteRequest(name, sim.grid, sim.entrance.position, sim.entrance.yaw), &site);
  EXPECT_TRUE(st.ok()) << st.error_message();
  return site.id();
}

// grpc.health.v1 answers for the server and for each of its services by full name.
TEST(DaemonTest, HealthAnswersPerServiceName) {
  DaemonProcess d(DIGMAPD_PATH);
  ASSERT_TRUE(d.Start()) << d.log();
  auto channel = grpc::CreateChannel(d.address(), grpc::InsecureChannelCredentials());
  for (const char* name :
       {"", "digmap.v1.ServerInfo", "digmap.v1.SiteService", "digmap.v1.FlightService",
        "digmap.v1.DetectionService", "digmap.v1.SemanticMapService", "digmap.v1.QueryService",
        "digmap.v1.RelocalizationService", "digmap.v1.SurfaceService", "digmap.v1.ExportService"}) {
    EXPECT_EQ(HealthCheck(channel, name), "SERVING") << name;
  }
  EXPECT_NE(HealthCheck(channel, "digmap.v1.NoSuchService"), "SERVING");
  EXPECT_EQ(d.Stop(SIGTERM), 0) << d.log();
}

// An online backup while uploads go on: the copy is checked, older copies beyond
// backup_keep are removed, and a daemon started on a copy (the documented restore: the file
// as <data-dir>/digmap.db) serves what the backup held.
TEST(DaemonTest, OnlineBackupIsCheckedKeptAndRestores) {
  char tmpl[] = "/tmp/digmapd_backup_XXXXXX";
  const std::string root = mkdtemp(tmpl);
  const std::string data_dir = root + "/data";
  std::vector<std::int64_t> sites;
  std::string newest;
  {
    DaemonProcess d(DIGMAPD_PATH, {"--backup-keep", "2"}, data_dir);
    ASSERT_TRUE(d.Start()) << d.log();
    auto channel = grpc::CreateChannel(d.address(), grpc::InsecureChannelCredentials());
    auto ops = digmap::v1::OperationsService::NewStub(channel);
    for (int k = 0; k < 3; ++k) {
      sites.push_back(CreateSite(channel, absl::StrCat("site-", k), TinySite()));
      digmap::v1::UploadFlightResponse up;
      ASSERT_TRUE(UploadGeoTiff(channel, sites.back(), TinySite().tiff, TinySite().capture_time, &up).ok());
    }
    // Uploads on a fourth site while the backups run: both go on.
    const std::int64_t busy = CreateSite(channel, "busy", TinySite());
    std::atomic<int> uploaded{0};
    std::thread uploader([&] {
      for (int k = 0; k < 3; ++k) {
        std::string tiff = TinySite().tiff;
        tiff.append(static_cast<std::size_t>(k + 1), '\0');  // trailing bytes: a new flight, not a repeat
        digmap::v1::UploadFlightResponse up;
        if (UploadGeoTiff(channel, busy, tiff, absl::StrCat("2026-05-0", k + 1), &up).ok()) ++uploaded;
      }
    });
    std::vector<std::string> names;
    for (int k = 0; k < 3; ++k) {
      digmap::v1::BackupResponse b;
      auto st = ops->Backup(Ctx().get(), digmap::v1::BackupRequest(), &b);
      ASSERT_TRUE(st.ok()) << st.error_message() << d.log();
      EXPECT_EQ(b.quick_check(), "ok");
      EXPECT_GE(b.sites(), 4);
      EXPECT_GE(b.flights(), 3);
      EXPECT_GT(b.bytes(), 0);
      EXPECT_EQ(b.file_name().find('/'), std::string::npos) << "no server path";
      EXPECT_EQ(b.kept(), std::min(k + 1, 2));
      names.push_back(b.file_name());
    }
    uploader.join();
    EXPECT_EQ(uploaded.load(), 3);
    int files = 0;
    for (const auto& e : std::filesystem::directory_iterator(data_dir + "/backups")) {
      ++files;
      EXPECT_NE(e.path().filename().string(), names[0]) << "the oldest copy is removed";
    }
    EXPECT_EQ(files, 2);
    newest = names.back();
    EXPECT_EQ(d.Stop(SIGTERM), 0);
  }
  // Restore into a fresh data dir.
  const std::string restored = root + "/restored";
  std::filesystem::create_directories(restored);
  std::filesystem::copy_file(data_dir + "/backups/" + newest, restored + "/digmap.db");
  DaemonProcess d(DIGMAPD_PATH, {}, restored);
  ASSERT_TRUE(d.Start()) << d.log();
  auto channel = grpc::CreateChannel(d.address(), grpc::InsecureChannelCredentials());
  digmap::v1::ListSitesResponse listed;
  ASSERT_TRUE(digmap::v1::SiteService::NewStub(channel)
                  ->ListSites(Ctx().get(), digmap::v1::ListSitesRequest(), &listed)
                  .ok());
  EXPECT_EQ(listed.sites_size(), 4);
  for (std::int64_t id : sites) {
    digmap::v1::ListFlightsRequest req;
    req.set_site_id(id);
    digmap::v1::ListFlightsResponse flights;
    ASSERT_TRUE(digmap::v1::FlightService::NewStub(channel)->ListFlights(Ctx().get(), req, &flights).ok());
    EXPECT_EQ(flights.flights_size(), 1) << "site " << id;
  }
  EXPECT_EQ(d.Stop(SIGTERM), 0);
  std::filesystem::remove_all(root);
}

// Prometheus metrics on metrics_address: calls by method and code, latencies, upload
// stages, and the gauges; other paths are 404.
TEST(DaemonTest, MetricsAreServedOverHttp) {
  const int port = FreePort();
  DaemonProcess d(DIGMAPD_PATH, {"--metrics-address", "127.0.0.1:" + std::to_string(port)});
  ASSERT_TRUE(d.Start()) << d.log();
  auto channel = grpc::CreateChannel(d.address(), grpc::InsecureChannelCredentials());
  const std::int64_t site = CreateSite(channel, "metrics", TinySite());
  digmap::v1::UploadFlightResponse up;
  ASSERT_TRUE(UploadGeoTiff(channel, site, TinySite().tiff, TinySite().capture_time, &up).ok());
  digmap::v1::GetSiteRequest get;
  get.set_site_id(site + 100);
  digmap::v1::Site got;
  EXPECT_EQ(digmap::v1::SiteService::NewStub(channel)->GetSite(Ctx().get(), get, &got).error_code(),
            grpc::StatusCode::NOT_FOUND);
  const std::string text = HttpGet(port, "/metrics");
  ASSERT_NE(text.find("200 OK"), std::string::npos) << text.substr(0, 200) << d.log();
  EXPECT_NE(text.find("text/plain; version=0.0.4"), std::string::npos);
  for (const std::string& want : {
           std::string("digmap_rpc_calls_total{method=\"/digmap.v1.SiteService/GetSite\",code=\"NOT_FOUND\"} 1\n"),
           std::string("digmap_rpc_calls_total{method=\"/digmap.v1.SiteService/CreateSite\",code=\"OK\"} 1\n"),
           std::string("digmap_rpc_latency_seconds_count{method=\"/digmap.v1.FlightService/UploadFlight\"} 1\n"),
           std::string("digmap_rpc_latency_seconds_bucket{method=\"/digmap.v1.FlightService/UploadFlight\",le=\"+Inf\"} 1\n"),
           std::string("digmap_upload_stage_seconds_count{stage=\"perception\"} 1\n"),
           std::string("# TYPE digmap_rpc_latency_seconds histogram\n"),
           std::string("digmap_sites 1\n"), std::string("digmap_ingest_queued 0\n"),
           absl::StrCat("digmap_site_flights{site=\"", site, "\"} 1\n"),
           absl::StrCat("digmap_site_degraded{site=\"", site, "\"} 0\n")}) {
    EXPECT_NE(text.find(want), std::string::npos) << "missing: " << want << "\n" << text;
  }
  const auto rss = text.find("\ndigmap_resident_memory_bytes ");
  ASSERT_NE(rss, std::string::npos);
  EXPECT_GT(std::stod(text.substr(rss + 30)), 10e6);
  EXPECT_NE(HttpGet(port, "/secrets").find("404"), std::string::npos);
  EXPECT_EQ(d.Stop(SIGTERM), 0) << d.log();
}

// A client holding the id of a deleted site never addresses a new one.
TEST(DaemonTest, SiteIdsAreNeverReused) {
  char tmpl[] = "/tmp/digmapd_ids_XXXXXX";
  const std::string root = mkdtemp(tmpl);
  std::int64_t first = 0, second = 0;
  {
    DaemonProcess d(DIGMAPD_PATH, {}, root + "/data");
    ASSERT_TRUE(d.Start()) << d.log();
    auto channel = grpc::CreateChannel(d.address(), grpc::InsecureChannelCredentials());
    first = CreateSite(channel, "a", TinySite());
    second = CreateSite(channel, "b", TinySite());
    auto stub = digmap::v1::SiteService::NewStub(channel);
    digmap::v1::DeleteSiteRequest del;
    del.set_site_id(second);
    digmap::v1::DeleteSiteResponse resp;
    ASSERT_TRUE(stub->DeleteSite(Ctx().get(), del, &resp).ok());
    EXPECT_EQ(d.Stop(SIGTERM), 0);
  }
  DaemonProcess d(DIGMAPD_PATH, {}, root + "/data");
  ASSERT_TRUE(d.Start()) << d.log();
  auto channel = grpc::CreateChannel(d.address(), grpc::InsecureChannelCredentials());
  const std::int64_t third = CreateSite(channel, "b", TinySite());
  EXPECT_GT(third, second) << "site " << second << " was deleted; its id is not handed out again";
  EXPECT_GT(second, first);
  digmap::v1::GetSiteRequest get;
  get.set_site_id(second);
  digmap::v1::Site site;
  EXPECT_EQ(digmap::v1::SiteService::NewStub(channel)->GetSite(Ctx().get(), get, &site).error_code(),
            grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(d.Stop(SIGTERM), 0);
  std::filesystem::remove_all(root);
}

// One corrupt site must not keep the others down: a bad tile of one site's latest flight,
// a bad detection blob of another's, rows = 0 of a third (written with the sqlite3 CLI while
// the daemon is stopped). After a restart the fourth site serves normally; the corrupt
// ones answer DATA_LOSS naming the site and the flight; deleting the flight named serves
// the site again.
TEST(DaemonTest, CorruptSitesAreServedDegradedTheOthersNormally) {
  if (std::system("command -v sqlite3 >/dev/null") != 0) GTEST_SKIP() << "sqlite3 CLI missing";
  char tmpl[] = "/tmp/digmapd_degraded_XXXXXX";
  const std::string root = mkdtemp(tmpl);
  const std::string data_dir = root + "/data";
  std::int64_t sites[4] = {0, 0, 0, 0}, flights[4] = {0, 0, 0, 0};
  {
    DaemonProcess d(DIGMAPD_PATH, {}, data_dir);
    ASSERT_TRUE(d.Start()) << d.log();
    auto channel = grpc::CreateChannel(d.address(), grpc::InsecureChannelCredentials());
    for (int k = 0; k < 4; ++k) {
      sites[k] = CreateSite(channel, absl::StrCat("site-", k), TinySite());
      digmap::v1::UploadFlightResponse resp;
      auto st = UploadGeoTiff(channel, sites[k], TinySite().tiff, TinySite().capture_time, &resp);
      ASSERT_TRUE(st.ok()) << st.error_message() << d.log();
      flights[k] = resp.flight().id();
    }
    EXPECT_EQ(d.Stop(SIGTERM), 0);
  }
  const std::string corrupt = absl::StrCat(
      "sqlite3 ", data_dir, "/digmap.db \"",
      "UPDATE tiles SET data = x'00ff' WHERE flight_id = ", flights[0], " AND layer = 'ground';",
      "UPDATE detections SET cells = x'010203' WHERE flight_id = ", flights[1], ";",
      "UPDATE sites SET rows = 0 WHERE id = ", sites[2], ";\"");
  ASSERT_EQ(std::system(corrupt.c_str()), 0) << corrupt;

  DaemonProcess d(DIGMAPD_PATH, {}, data_dir);
  ASSERT_TRUE(d.Start()) << "one corrupt site kept the daemon down:\n" << d.log();
  auto channel = grpc::CreateChannel(d.address(), grpc::InsecureChannelCredentials());
  EXPECT_EQ(HealthCheck(channel, ""), "SERVING");
  auto site_stub = digmap::v1::SiteService::NewStub(channel);
  auto flight_stub = digmap::v1::FlightService::NewStub(channel);
  auto get = [&](std::int64_t id) {
    digmap::v1::GetSiteRequest req;
    req.set_site_id(id);
    digmap::v1::Site site;
    return site_stub->GetSite(Ctx().get(), req, &site);
  };
  // The healthy site serves, queries included.
  EXPECT_TRUE(get(sites[3]).ok());
  digmap::v1::SuggestParkingRequest park;
  park.set_site_id(sites[3]);
  digmap::v1::SuggestParkingResponse parked;
  auto pst = digmap::v1::QueryService::NewStub(channel)->SuggestParking(Ctx().get(), park, &parked);
  EXPECT_TRUE(pst.ok()) << pst.error_message();
  // The corrupt ones say which site and which flight.
  for (int k = 0; k < 3; ++k) {
    const grpc::Status st = get(sites[k]);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::DATA_LOSS) << k << ": " << st.error_message();
    EXPECT_NE(st.error_message().find(absl::StrCat("site ", sites[k])), std::string::npos)
        << st.error_message();
    if (k < 2) {
      EXPECT_NE(st.error_message().find(absl::StrCat("flight ", flights[k])), std::string::npos)
          << st.error_message();
    }
    digmap::v1::ListFlightsRequest list;
    list.set_site_id(sites[k]);
    digmap::v1::ListFlightsResponse listed;
    EXPECT_EQ(flight_stub->ListFlights(Ctx().get(), list, &listed).error_code(),
              grpc::StatusCode::DATA_LOSS);
  }
  digmap::v1::ListSitesResponse all;
  ASSERT_TRUE(site_stub->ListSites(Ctx().get(), {}, &all).ok());
  EXPECT_EQ(all.sites_size(), 4);
  // Deleting the flight named serves its site again.
  digmap::v1::DeleteFlightRequest del;
  del.set_flight_id(flights[0]);
  digmap::v1::DeleteFlightResponse deleted;
  ASSERT_TRUE(flight_stub->DeleteFlight(Ctx().get(), del, &deleted).ok());
  EXPECT_TRUE(get(sites[0]).ok());
  EXPECT_EQ(d.Stop(SIGTERM), 0) << d.log();
  std::filesystem::remove_all(root);
}

// A client that disconnects mid-upload stops the upload's pipeline within seconds (the
// call's token is cancelled when gRPC reports the call cancelled), and nothing is stored.
// 0.6-0.9 s on 2 busy cores (load 5); the bound of 2 s leaves room for a loaded CI machine
// (1.14 s was seen under a parallel ctest) and is still far below the upload's own run.
TEST(DaemonTest, DisconnectedUploadStopsItsPipelineWithinTwoSeconds) {
  static const SimSite* big = new SimSite(MakeSimSite(400.0));
  DaemonProcess d(DIGMAPD_PATH);
  ASSERT_TRUE(d.Start()) << d.log();
  auto channel = grpc::CreateChannel(d.address(), grpc::InsecureChannelCredentials());
  const std::int64_t site = CreateSite(channel, "big", *big);
  auto stub = digmap::v1::FlightService::NewStub(channel);
  grpc::ClientContext watch_ctx;
  digmap::v1::WatchUploadsRequest watch;
  watch.set_site_id(site);
  auto events = stub->WatchUploads(&watch_ctx, watch);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  grpc::ClientContext upload_ctx;
  digmap::v1::UploadFlightResponse resp;
  auto writer = stub->UploadFlight(&upload_ctx, &resp);
  digmap::v1::UploadFlightRequest msg;
  msg.mutable_header()->set_site_id(site);
  msg.mutable_header()->set_capture_time(big->capture_time);
  msg.mutable_header()->set_format(digmap::v1::FLIGHT_FORMAT_GEOTIFF);
  msg.mutable_header()->set_total_bytes(static_cast<std::int64_t>(big->tiff.size()));
  writer->Write(msg);
  for (std::size_t off = 0; off < big->tiff.size(); off += 1 << 20) {
    msg.set_chunk(big->tiff.substr(off, 1 << 20));
    writer->Write(msg);
  }
  writer->WritesDone();
  // Wait until the pipeline runs (its ground stage), then drop the call.
  digmap::v1::UploadProgress p;
  bool running = false;
  while (!running && events->Read(&p)) running = p.stage() == digmap::v1::STAGE_GROUND;
  ASSERT_TRUE(running);
  const auto t0 = std::chrono::steady_clock::now();
  upload_ctx.TryCancel();
  bool failed = false;
  while (!failed && events->Read(&p)) {
    failed = p.stage() == digmap::v1::STAGE_DONE;
    if (failed) {
      EXPECT_NE(p.message().find("cancel"), std::string::npos) << p.message();
    }
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(failed);
  std::printf("daemon: the disconnected upload stopped %.3f s after the disconnect\n", seconds);
  EXPECT_LT(seconds, 2.0);
  watch_ctx.TryCancel();
  digmap::v1::ListFlightsRequest list;
  list.set_site_id(site);
  digmap::v1::ListFlightsResponse listed;
  ASSERT_TRUE(stub->ListFlights(Ctx().get(), list, &listed).ok());
  EXPECT_EQ(listed.flights_size(), 0);
  EXPECT_EQ(d.Stop(SIGTERM), 0) << d.log();
}

}  // namespace
}  // namespace digmap::server

namespace digmap::server {
namespace {

grpc::Status InfoWithToken(const std::string& address, const std::string& token) {
  auto ctx = DeadlineContext(10);
  if (!token.empty()) ctx->AddMetadata("authorization", "Bearer " + token);
  digmap::v1::GetServerInfoResponse info;
  return digmap::v1::ServerInfo::NewStub(
             grpc::CreateChannel(address, grpc::InsecureChannelCredentials()))
      ->GetServerInfo(ctx.get(), {}, &info);
}

// digmapd token create / list / revoke on a data dir; auth = auto turns on with the first
// token and stays on after the last one is revoked.
TEST(DaemonTest, TokenCommandsCreateListAndRevokeOffline) {
  char tmpl[] = "/tmp/digmapd_tokens_XXXXXX";
  const std::string work = mkdtemp(tmpl);
  struct Cleanup {
    std::string dir;
    ~Cleanup() {
      std::error_code ec;
      std::filesystem::remove_all(dir, ec);
    }
  } cleanup{work};
  const std::string data_dir = work + "/data";
  const std::string bin = DIGMAPD_PATH;
  const std::string admin = CreateTokenOffline(bin, data_dir, "--role admin --name ops");
  ASSERT_EQ(admin.rfind("dgm_", 0), 0u) << admin;
  // A scoped token needs an existing site; an admin token takes none; roles are checked.
  EXPECT_EQ(RunCommand(bin + " token create --data-dir " + data_dir + " --role vehicle --site 5")
                .status, 1);
  EXPECT_EQ(RunCommand(bin + " token create --data-dir " + data_dir + " --role admin --site 1")
                .status, 1);
  EXPECT_EQ(RunCommand(bin + " token create --data-dir " + data_dir + " --role root").status, 2);
  const CommandResult listed = RunCommand(bin + " token list --data-dir " + data_dir);
  EXPECT_EQ(listed.status, 0);
  EXPECT_NE(listed.out.find("admin"), std::string::npos) << listed.out;
  EXPECT_NE(listed.out.find("ops"), std::string::npos) << listed.out;
  EXPECT_EQ(listed.out.find(admin), std::string::npos) << "the list shows a token";
  {
    DaemonProcess d(DIGMAPD_PATH, {}, data_dir);
    ASSERT_TRUE(d.Start()) << d.log();
    EXPECT_TRUE(InfoWithToken(d.address(), admin).ok());
    EXPECT_EQ(InfoWithToken(d.address(), "").error_code(), grpc::StatusCode::UNAUTHENTICATED);
    // The store has one writer: the token commands refuse while the daemon runs.
    const CommandResult busy = RunCommand(bin + " token revoke 1 --data-dir " + data_dir + " 2>&1");
    EXPECT_EQ(busy.status, 1);
    EXPECT_NE(busy.out.find("in use by another digmapd"), std::string::npos) << busy.out;
    EXPECT_EQ(d.Stop(SIGTERM), 0);
    EXPECT_EQ(d.log().find(admin), std::string::npos) << "a token in the log";
  }
  EXPECT_EQ(RunCommand(bin + " token revoke 1 --data-dir " + data_dir).status, 0);
  EXPECT_EQ(RunCommand(bin + " token revoke 1 --data-dir " + data_dir).status, 1);
  EXPECT_EQ(RunCommand(bin + " token revoke 7 --data-dir " + data_dir).status, 1);
  DaemonProcess d(DIGMAPD_PATH, {}, data_dir);
  ASSERT_TRUE(d.Start()) << d.log();
  EXPECT_EQ(InfoWithToken(d.address(), admin).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_NE(d.log().find("auth is on but no token is active"), std::string::npos) << d.log();
}

}  // namespace
}  // namespace digmap::server
