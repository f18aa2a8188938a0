// SIGKILL during uploads, against the real daemon: rounds of (start digmapd on the same data
// dir, check what is stored, start two overlapping uploads, SIGKILL at a seeded random
// moment while the bytes stream or the pipeline runs). After every restart: each flight whose
// upload was acknowledged is there, READY, with its content hash and a DEM export identical
// to the reference; a flight that was not acknowledged is either absent or complete (READY,
// its DEM identical), never partial; the store's online copy passes quick_check; and at the
// end a re-upload works.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <map>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "digmap/v1/flight.grpc.pb.h"
#include "digmap/v1/operations.grpc.pb.h"
#include "tests/reliability/reliability_util.h"
#include "tests/server/daemon_process.h"

namespace digmap::server {
namespace {

namespace v1 = digmap::v1;

// An upload the test started: its capture time names it.
struct Started {
  std::string capture_time;
  bool acknowledged = false;
  v1::Flight flight;  // as acknowledged
};

// The last stage WatchUploads reported before the kill, over all rounds (what the kills hit).
class StageLog {
 public:
  void Set(int stage) {
    std::lock_guard lock(mu_);
    last_ = std::max(last_, stage);
  }
  int TakeLast() {
    std::lock_guard lock(mu_);
    const int s = last_;
    last_ = 0;
    return s;
  }

 private:
  std::mutex mu_;
  int last_ = 0;
};

std::string StageName(int stage) {
  return stage == 0 ? "before any progress"
                    : v1::Stage_Name(static_cast<v1::Stage>(stage));
}

TEST(KillDuringUploadTest, AcknowledgedFlightsSurviveAndNoneIsPartial) {
  const int rounds = 12;
  const unsigned seed = std::getenv("DIGMAP_KILL_SEED") ? std::atoi(std::getenv("DIGMAP_KILL_SEED")) : 15;
  std::mt19937 rng(seed);
  char tmpl[] = "/tmp/digmap_kill_XXXXXX";
  const std::string root = mkdtemp(tmpl);
  const std::string data_dir = root + "/data";
  const SimSite& sim = SmallSimSite();
  const std::vector<std::string> args = {"--backup-keep", "1"};

  // Round 0: the site and one clean flight, whose DEM export is the reference (every upload
  // is the same DEM plus trailing zero bytes, so every stored flight exports the same file).
  std::int64_t site = 0;
  std::string reference_dem;
  double upload_seconds = 0;
  std::map<std::string, Started> started;  // by capture time
  {
    DaemonProcess d(DIGMAPD_PATH, args, data_dir);
    ASSERT_TRUE(d.Start()) << d.log();
    auto channel = grpc::CreateChannel(d.address(), grpc::InsecureChannelCredentials());
    site = CreateSimSite(channel, "killed", sim);
    Started first{"2024-05-01T08:00:00Z", true, {}};
    v1::UploadFlightResponse up;
    const auto t0 = std::chrono::steady_clock::now();
    auto st = UploadGeoTiff(channel, site, sim.tiff, first.capture_time, &up);
    upload_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_TRUE(st.ok()) << st.error_message();
    first.flight = up.flight();
    started[first.capture_time] = first;
    const ExportedFile dem = ExportFlightDem(channel, site, up.flight().id());
    ASSERT_TRUE(dem.status.ok()) << dem.status.error_message();
    ASSERT_GT(dem.bytes.size(), 1000u);
    reference_dem = dem.bytes;
    EXPECT_EQ(d.Stop(SIGKILL), 128 + SIGKILL);
  }
  std::printf("kill_during_upload: seed %u, one upload takes %.2f s\n", seed, upload_seconds);
  // Kill points: uniform over [0, 2 x one upload] after the first upload starts (the second
  // starts 0-0.5 upload later), so kills land before, during and after the bytes and the
  // pipeline of either.
  std::uniform_real_distribution<double> kill_after(0.0, 2.0 * upload_seconds);
  std::uniform_real_distribution<double> second_after(0.0, 0.5 * upload_seconds);

  std::map<std::string, int> kills_by_stage;
  int in_doubt_stored = 0, in_doubt_absent = 0;
  auto verify = [&](const std::shared_ptr<grpc::Channel>& channel, const std::string& when) {
    v1::ListFlightsResponse listed;
    auto st = v1::FlightService::NewStub(channel)->ListFlights(
        DeadlineContext().get(), WithSite<v1::ListFlightsRequest>(site), &listed);
    ASSERT_TRUE(st.ok()) << when << ": " << st.error_message();
    std::map<std::string, v1::Flight> stored;
    for (const auto& f : listed.flights()) {
      EXPECT_TRUE(stored.emplace(f.capture_time(), f).second) << when << ": two flights of " << f.capture_time();
      EXPECT_EQ(f.state(), v1::FLIGHT_STATE_READY) << when << ": partial flight " << f.ShortDebugString();
      const auto it = started.find(f.capture_time());
      EXPECT_TRUE(it != started.end()) << when << ": a flight nobody uploaded: " << f.ShortDebugString();
      const ExportedFile dem = ExportFlightDem(channel, site, f.id());
      EXPECT_TRUE(dem.status.ok()) << when << ": flight " << f.id() << ": " << dem.status.error_message();
      EXPECT_TRUE(dem.bytes == reference_dem)
          << when << ": flight " << f.id() << " exports another DEM (" << dem.bytes.size() << " bytes)";
    }
    for (auto& [time, s] : started) {
      const auto found = stored.find(time);
      if (s.acknowledged) {
        ASSERT_TRUE(found != stored.end()) << when << ": acknowledged flight lost: " << s.flight.ShortDebugString();
        EXPECT_EQ(found->second.id(), s.flight.id()) << when;
        EXPECT_EQ(found->second.content_hash(), s.flight.content_hash()) << when;
        EXPECT_EQ(found->second.num_detections(), s.flight.num_detections()) << when;
      } else if (found != stored.end()) {
        // Stored but never acknowledged: the kill came between commit and answer. From now
        // on it must stay.
        ++in_doubt_stored;
        s.acknowledged = true;
        s.flight = found->second;
      } else {
        ++in_doubt_absent;
      }
    }
    v1::BackupResponse backup;
    st = v1::OperationsService::NewStub(channel)->Backup(DeadlineContext().get(), {}, &backup);
    ASSERT_TRUE(st.ok()) << when << ": " << st.error_message();
    EXPECT_EQ(backup.quick_check(), "ok") << when;
    // Uploads the kill left unfinished are forgotten: a later round does not expect them.
    for (auto it = started.begin(); it != started.end();) {
      it = it->second.acknowledged ? std::next(it) : started.erase(it);
    }
  };

  const auto t_rounds = std::chrono::steady_clock::now();
  for (int round = 1; round <= rounds; ++round) {
    DaemonProcess d(DIGMAPD_PATH, args, data_dir);
    ASSERT_TRUE(d.Start()) << "round " << round << ": the store did not reopen\n" << d.log();
    auto channel = grpc::CreateChannel(d.address(), grpc::InsecureChannelCredentials());
    EXPECT_EQ(HealthCheck(channel, ""), "SERVING");
    verify(channel, absl::StrCat("after kill ", round - 1));
    if (::testing::Test::HasFatalFailure()) return;

    StageLog stages;
    grpc::ClientContext watch_ctx;
    auto watch = v1::FlightService::NewStub(channel)->WatchUploads(
        &watch_ctx, WithSite<v1::WatchUploadsRequest>(site));
    std::thread watcher([&] {
      v1::UploadProgress p;
      while (watch->Read(&p)) stages.Set(static_cast<int>(p.stage()));
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the watch is registered

    std::mutex mu;
    std::vector<std::thread> uploads;
    const double second_delay = second_after(rng), kill_delay = kill_after(rng);
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<std::string> times;
    for (int j = 0; j < 2; ++j) {
      times.push_back(absl::StrFormat("2024-06-%02dT%02d:00:00Z", round, 10 + j));
      started[times.back()] = Started{times.back(), false, {}};
    }
    for (int j = 0; j < 2; ++j) {
      uploads.emplace_back([&, j, time = times[j]] {
        if (j == 1) {
          std::this_thread::sleep_until(t0 + std::chrono::duration<double>(second_delay));
        }
        v1::UploadFlightResponse up;
        const grpc::Status st =
            UploadGeoTiff(channel, site, DistinctTiff(sim, round * 2 + j), time, &up);
        if (st.ok()) {
          std::lock_guard lock(mu);
          started[time].acknowledged = true;
          started[time].flight = up.flight();
          EXPECT_FALSE(up.duplicate()) << time;
        }
      });
    }
    std::this_thread::sleep_until(t0 + std::chrono::duration<double>(kill_delay));
    ++kills_by_stage[StageName(stages.TakeLast())];
    EXPECT_EQ(d.Stop(SIGKILL), 128 + SIGKILL);
    for (auto& t : uploads) t.join();
    watch_ctx.TryCancel();
    watcher.join();
  }
  // The last restart: everything checked once more, then a new upload and a repeat.
  DaemonProcess d(DIGMAPD_PATH, args, data_dir);
  ASSERT_TRUE(d.Start()) << d.log();
  auto channel = grpc::CreateChannel(d.address(), grpc::InsecureChannelCredentials());
  verify(channel, "after the last kill");
  v1::UploadFlightResponse up;
  auto st = UploadGeoTiff(channel, site, DistinctTiff(sim, 1000), "2024-09-01T08:00:00Z", &up);
  ASSERT_TRUE(st.ok()) << st.error_message();
  EXPECT_FALSE(up.duplicate());
  EXPECT_EQ(up.flight().state(), v1::FLIGHT_STATE_READY);
  const ExportedFile dem = ExportFlightDem(channel, site, up.flight().id());
  EXPECT_TRUE(dem.bytes == reference_dem);
  st = UploadGeoTiff(channel, site, sim.tiff, "2024-09-02T08:00:00Z", &up);
  ASSERT_TRUE(st.ok()) << st.error_message();
  EXPECT_TRUE(up.duplicate()) << "the first flight's bytes are still known";
  EXPECT_EQ(d.Stop(SIGTERM), 0) << d.log();

  std::printf("kill_during_upload: %d rounds in %.1f s; kills after the stage:", rounds,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t_rounds).count());
  for (const auto& [stage, n] : kills_by_stage) std::printf(" %s x %d,", stage.c_str(), n);
  std::printf(" stored flights %zu; not acknowledged: stored %d, absent %d\n", started.size(),
              in_doubt_stored, in_doubt_absent);
  EXPECT_GE(started.size(), 2u);
  // Some kills hit an upload in flight: not every upload finished.
  EXPECT_GT(in_doubt_absent, 0);
  std::error_code ec;
  std::filesystem::remove_all(root, ec);
}

}  // namespace
}  // namespace digmap::server
