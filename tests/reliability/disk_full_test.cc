// A full disk, against the real daemon: digmapd runs under RLIMIT_FSIZE (no file it writes
// grows past the limit; digmapd ignores SIGXFSZ, so write() fails with EFBIG as on a full
// file system), and uploads go on until the store cannot take one. That upload gets
// RESOURCE_EXHAUSTED naming disk space; the daemon stays up; the flights stored before
// still export the same DEM and queries answer. Restarted without the limit, nothing stored
// before is lost and uploads work again.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "digmap/v1/flight.grpc.pb.h"
#include "digmap/v1/query.grpc.pb.h"
#include "tests/reliability/reliability_util.h"
#include "tests/server/daemon_process.h"

namespace digmap::server {
namespace {

namespace v1 = digmap::v1;

// "name size, ..." of the files in `dir`.
std::string Files(const std::string& dir) {
  std::string out;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.is_regular_file())
      absl::StrAppend(&out, e.path().filename().string(), " ", e.file_size(), ", ");
  }
  return out;
}

std::string Ids(const std::shared_ptr<grpc::Channel>& channel, std::int64_t site) {
  v1::ListFlightsResponse listed;
  auto st = v1::FlightService::NewStub(channel)->ListFlights(
      DeadlineContext().get(), WithSite<v1::ListFlightsRequest>(site), &listed);
  if (!st.ok()) return "error: " + st.error_message();
  std::string out;
  for (const auto& f : listed.flights())
    absl::StrAppend(&out, f.id(), ":", f.content_hash().substr(0, 12), ":", f.state(), ",");
  return out;
}

TEST(DiskFullTest, AFullStoreRefusesTheUploadClearlyAndLosesNothing) {
  const ScratchDir root("digmap_diskfull");
  const std::string data_dir = root.path() + "/data";
  const SimSite& sim = SmallSimSite();
  const std::vector<std::string> args = {"--log-level", "info"};
  std::int64_t site = 0;
  std::map<std::int64_t, std::string> stored;  // flight id -> its DEM export
  // 1. Unlimited: the site and a first flight.
  {
    DaemonProcess d(DIGMAPD_PATH, args, data_dir);
    ASSERT_TRUE(d.Start()) << d.log();
    auto channel = grpc::CreateChannel(d.address(), grpc::InsecureChannelCredentials());
    site = CreateSimSite(channel, "full", sim);
    v1::UploadFlightResponse up;
    auto st = UploadGeoTiff(channel, site, sim.tiff, sim.capture_time, &up);
    ASSERT_TRUE(st.ok()) << st.error_message();
    const ExportedFile dem = ExportFlightDem(channel, site, up.flight().id());
    ASSERT_TRUE(dem.status.ok()) << dem.status.error_message();
    stored[up.flight().id()] = dem.bytes;
    std::printf("disk_full: with one flight: %s\n", Files(data_dir).c_str());
    EXPECT_EQ(d.Stop(SIGTERM), 0) << d.log();
    std::printf("disk_full: after a clean stop: %s\n", Files(data_dir).c_str());
  }
  // 2. Limited to 3 MiB a file. The store (about 30 MB: the site's model) cannot grow at
  // all, as on a full disk; its write-ahead log (removed by the clean stop) takes about
  // four flights of this site before a commit fails.
  const std::int64_t limit = 3 << 20;
  std::string refused_message;
  {
    DaemonProcess d(DIGMAPD_PATH, args, data_dir);
    d.set_file_size_limit(limit);
    ASSERT_TRUE(d.Start()) << d.log();
    auto channel = grpc::CreateChannel(d.address(), grpc::InsecureChannelCredentials());
    int uploads = 0;
    grpc::Status refused;
    for (int k = 1; k <= 40 && refused.ok(); ++k) {
      v1::UploadFlightResponse up;
      const std::string before = Ids(channel, site);
      refused = UploadGeoTiff(channel, site, DistinctTiff(sim, k),
                              absl::StrFormat("2024-07-%02dT08:00:00Z", k % 28 + 1), &up);
      ++uploads;
      if (refused.ok()) {
        const ExportedFile dem = ExportFlightDem(channel, site, up.flight().id());
        ASSERT_TRUE(dem.status.ok()) << dem.status.error_message();
        stored[up.flight().id()] = dem.bytes;
      } else {
        // The refused upload left nothing behind.
        EXPECT_EQ(Ids(channel, site), before);
      }
      ASSERT_TRUE(d.Running()) << "upload " << k << " killed the daemon\n" << d.log();
    }
    std::printf("disk_full: upload %d of the limited run refused: %d '%s'\n", uploads,
                refused.error_code(), refused.error_message().c_str());
    ASSERT_FALSE(refused.ok()) << "40 uploads fit under " << limit << " bytes";
    EXPECT_GT(uploads, 1) << "the limit left no room for one upload";
    EXPECT_EQ(refused.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED)
        << refused.error_message();
    EXPECT_NE(refused.error_message().find("disk space"), std::string::npos)
        << refused.error_message();
    EXPECT_LE(refused.error_message().size(), 1024u);
    refused_message = refused.error_message();
    // Still up: health, the stored flights as they were, queries.
    EXPECT_EQ(HealthCheck(channel, ""), "SERVING");
    for (const auto& [id, dem] : stored) {
      const ExportedFile now = ExportFlightDem(channel, site, id);
      EXPECT_TRUE(now.status.ok()) << id << ": " << now.status.error_message();
      EXPECT_TRUE(now.bytes == dem) << "flight " << id << " changed";
    }
    v1::SuggestParkingRequest parking = WithSite<v1::SuggestParkingRequest>(site);
    parking.set_vehicle("dump_truck");
    v1::SuggestParkingResponse suggestions;
    auto st = v1::QueryService::NewStub(channel)->SuggestParking(DeadlineContext().get(), parking,
                                                                 &suggestions);
    EXPECT_TRUE(st.ok()) << st.error_message();
    // A second try is refused the same way (the daemon did not wedge its writer).
    v1::UploadFlightResponse up;
    st = UploadGeoTiff(channel, site, DistinctTiff(sim, 99), "2024-08-01T08:00:00Z", &up);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << st.error_message();
    const int code = d.Stop(SIGTERM);
    EXPECT_LT(code, 128) << "the daemon died of a signal on shutdown\n" << d.log();
  }
  // 3. Unlimited again: everything there, identical, and uploads work.
  DaemonProcess d(DIGMAPD_PATH, args, data_dir);
  ASSERT_TRUE(d.Start()) << "the store did not reopen after the full disk\n" << d.log();
  auto channel = grpc::CreateChannel(d.address(), grpc::InsecureChannelCredentials());
  v1::ListFlightsResponse listed;
  ASSERT_TRUE(
      v1::FlightService::NewStub(channel)
          ->ListFlights(DeadlineContext().get(), WithSite<v1::ListFlightsRequest>(site), &listed)
          .ok());
  EXPECT_EQ(listed.flights_size(), static_cast<int>(stored.size()));
  for (const auto& [id, dem] : stored) {
    const ExportedFile now = ExportFlightDem(channel, site, id);
    EXPECT_TRUE(now.status.ok()) << id << ": " << now.status.error_message();
    EXPECT_TRUE(now.bytes == dem) << "flight " << id << " changed across the restart";
  }
  v1::UploadFlightResponse up;
  auto st = UploadGeoTiff(channel, site, DistinctTiff(sim, 99), "2024-08-01T08:00:00Z", &up);
  EXPECT_TRUE(st.ok()) << st.error_message();
  EXPECT_FALSE(up.duplicate());
  EXPECT_EQ(d.Stop(SIGTERM), 0) << d.log();
}

}  // namespace
}  // namespace digmap::server
