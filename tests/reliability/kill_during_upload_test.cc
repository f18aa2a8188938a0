// SIGKILL during uploads, against the real daemon: rounds of (start digmapd on the same data
// dir, check what is stored, start two overlapping uploads (one over a slow uplink), SIGKILL at a
// seeded random moment while the bytes stream or the pipeline runs). After every restart: each
// flight whose upload was acknowledged is there, READY, with its content hash and a DEM export
// identical to the reference; a flight that was not acknowledged is either absent or complete
// (READY, its DEM identical), never partial; the store's online copy passes quick_check; and at the
// end a re-upload works.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <functional>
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

// What WatchUploads last reported of each upload: at the kill, the stages of the uploads
// not done (what the kill hit).
class StageLog {
 public:
  void Set(const std::string& upload, v1::Stage stage) {
    std::lock_guard lock(mu_);
    stages_[upload] = stage;
  }
  // "RECEIVING+GROUND" for two uploads at those stages; "none running" when none is reported
  // running.
  std::string Running() {
    std::lock_guard lock(mu_);
    std::string out;
    for (const auto& [upload, stage] : stages_) {
      if (stage == v1::STAGE_DONE) continue;
      absl::StrAppend(&out, out.empty() ? "" : "+", v1::Stage_Name(stage).substr(6));
    }
    return out.empty() ? "none reported running" : out;
  }
  // Whether an upload is in a stage of [from, STAGE_DONE).
  bool AnyAtOrPast(v1::Stage from) {
    std::lock_guard lock(mu_);
    for (const auto& [upload, stage] : stages_) {
      if (stage >= from && stage < v1::STAGE_DONE) return true;
    }
    return false;
  }

 private:
  std::mutex mu_;
  std::map<std::string, v1::Stage> stages_;
};

// An upload over a slow uplink: 64 KiB every 25 ms (so that kills land while bytes stream;
// the server reports RECEIVING only every 8 MiB). `streaming` is true while bytes remain.
grpc::Status SlowUpload(const std::shared_ptr<grpc::Channel>& channel, std::int64_t site,
                        const std::string& bytes, const std::string& capture_time,
                        v1::UploadFlightResponse* response, std::atomic<bool>* streaming) {
  streaming->store(true);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  auto writer = v1::FlightService::NewStub(channel)->UploadFlight(&ctx, response);
  v1::UploadFlightRequest msg;
  msg.mutable_header()->set_site_id(site);
  msg.mutable_header()->set_capture_time(capture_time);
  msg.mutable_header()->set_format(v1::FLIGHT_FORMAT_GEOTIFF);
  msg.mutable_header()->set_total_bytes(static_cast<std::int64_t>(bytes.size()));
  writer->Write(msg);
  for (std::size_t off = 0; off < bytes.size(); off += 64 << 10) {
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
    msg.set_chunk(bytes.substr(off, 64 << 10));
    if (!writer->Write(msg)) break;
  }
  writer->WritesDone();
  streaming->store(false);
  return writer->Finish();
}

TEST(KillDuringUploadTest, AcknowledgedFlightsSurviveAndNoneIsPartial) {
  const int rounds = 12;
  const unsigned seed =
      std::getenv("DIGMAP_KILL_SEED") ? std::atoi(std::getenv("DIGMAP_KILL_SEED")) : 15;
  std::mt19937 rng(seed);
  const ScratchDir root("digmap_kill");
  const std::string data_dir = root.path() + "/data";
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
    auto st = UploadGeoTiff(channel, site, sim.tiff, first.capture_time, &up);
    ASSERT_TRUE(st.ok()) << st.error_message();
    // One more (the first one also loaded the models): how long an upload takes here.
    Started second{"2024-05-02T08:00:00Z", true, {}};
    v1::UploadFlightResponse up2;
    const auto t0 = std::chrono::steady_clock::now();
    st = UploadGeoTiff(channel, site, DistinctTiff(sim, 1), second.capture_time, &up2);
    // At least 0.3 s: on an idle machine one upload alone took 0.08 s, two at once under
    // load several times that, and kills uniform over a window that short missed them.
    upload_seconds = std::max(
        0.3, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    ASSERT_TRUE(st.ok()) << st.error_message();
    second.flight = up2.flight();
    started[second.capture_time] = second;
    first.flight = up.flight();
    started[first.capture_time] = first;
    const ExportedFile dem = ExportFlightDem(channel, site, up.flight().id());
    ASSERT_TRUE(dem.status.ok()) << dem.status.error_message();
    ASSERT_GT(dem.bytes.size(), 1000u);
    reference_dem = dem.bytes;
    EXPECT_EQ(d.Stop(SIGKILL), 128 + SIGKILL);
  }
  std::printf("kill_during_upload: seed %u, one upload takes %.2f s (0.3 at least)\n", seed,
              upload_seconds);
  // Kill points, by round: (0) while the slow upload's bytes stream, 0-150 ms after it
  // started; (1) 0-0.3 upload after an upload entered the pipeline; (2) uniform over
  // [0, 2 x one upload] after the first upload started (the second, over a slow uplink,
  // starts 0-0.5 upload later): anywhere, after both included; (3) 0-20 ms after an upload
  // reported STORING (its transaction).
  std::uniform_real_distribution<double> kill_after(0.0, 2.0 * upload_seconds);
  std::uniform_real_distribution<double> in_pipeline_after(0.0, 0.3 * upload_seconds);
  std::uniform_real_distribution<double> streaming_after(0.0, 0.15);
  std::uniform_real_distribution<double> storing_after(0.0, 0.02);
  std::uniform_real_distribution<double> second_after(0.0, 0.5 * upload_seconds);
  auto wait_for = [](const std::function<bool()>& ready) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (!ready() && std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
  };

  std::map<std::string, int> kills_by_stage;
  int in_doubt_stored = 0, in_doubt_absent = 0, kills_streaming = 0, kills_in_pipeline = 0;
  auto verify = [&](const std::shared_ptr<grpc::Channel>& channel, const std::string& when) {
    v1::ListFlightsResponse listed;
    auto st = v1::FlightService::NewStub(channel)->ListFlights(
        DeadlineContext().get(), WithSite<v1::ListFlightsRequest>(site), &listed);
    ASSERT_TRUE(st.ok()) << when << ": " << st.error_message();
    std::map<std::string, v1::Flight> stored;
    for (const auto& f : listed.flights()) {
      EXPECT_TRUE(stored.emplace(f.capture_time(), f).second)
          << when << ": two flights of " << f.capture_time();
      EXPECT_EQ(f.state(), v1::FLIGHT_STATE_READY)
          << when << ": partial flight " << f.ShortDebugString();
      const auto it = started.find(f.capture_time());
      EXPECT_TRUE(it != started.end())
          << when << ": a flight nobody uploaded: " << f.ShortDebugString();
      const ExportedFile dem = ExportFlightDem(channel, site, f.id());
      EXPECT_TRUE(dem.status.ok())
          << when << ": flight " << f.id() << ": " << dem.status.error_message();
      EXPECT_TRUE(dem.bytes == reference_dem)
          << when << ": flight " << f.id() << " exports another DEM (" << dem.bytes.size()
          << " bytes)";
    }
    for (auto& [time, s] : started) {
      const auto found = stored.find(time);
      if (s.acknowledged) {
        ASSERT_TRUE(found != stored.end())
            << when << ": acknowledged flight lost: " << s.flight.ShortDebugString();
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
      while (watch->Read(&p)) stages.Set(p.upload_id(), p.stage());
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the watch is registered

    std::mutex mu;
    std::atomic<bool> streaming{false};
    std::vector<std::thread> uploads;
    const double second_delay = second_after(rng), kill_delay = kill_after(rng),
                 pipeline_delay = in_pipeline_after(rng), streaming_delay = streaming_after(rng),
                 storing_delay = storing_after(rng);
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
        const std::string tiff = DistinctTiff(sim, round * 2 + j);
        const grpc::Status st = j == 0 ? UploadGeoTiff(channel, site, tiff, time, &up)
                                       : SlowUpload(channel, site, tiff, time, &up, &streaming);
        if (st.ok()) {
          std::lock_guard lock(mu);
          started[time].acknowledged = true;
          started[time].flight = up.flight();
          EXPECT_FALSE(up.duplicate()) << time;
        }
      });
    }
    using Seconds = std::chrono::duration<double>;
    switch (round % 4) {
      case 0:
        wait_for([&] { return streaming.load(); });
        std::this_thread::sleep_for(Seconds(streaming_delay));
        break;
      case 1:
        wait_for([&] { return stages.AnyAtOrPast(v1::STAGE_DECODING); });
        std::this_thread::sleep_for(Seconds(pipeline_delay));
        break;
      case 3:
        wait_for([&] { return stages.AnyAtOrPast(v1::STAGE_STORING); });
        std::this_thread::sleep_for(Seconds(storing_delay));
        break;
      case 2:
        std::this_thread::sleep_until(t0 + Seconds(kill_delay));
    }
    if (streaming.load()) ++kills_streaming;
    if (stages.AnyAtOrPast(v1::STAGE_DECODING)) ++kills_in_pipeline;
    ++kills_by_stage[absl::StrCat(streaming.load() ? "bytes streaming; " : "", stages.Running())];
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

  std::printf(
      "kill_during_upload: %d rounds in %.1f s; kills hit (uploads running, by stage):", rounds,
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_rounds).count());
  for (const auto& [stage, n] : kills_by_stage) std::printf(" %s x %d,", stage.c_str(), n);
  std::printf(" stored flights %zu; not acknowledged: stored %d, absent %d\n", started.size(),
              in_doubt_stored, in_doubt_absent);
  EXPECT_GE(started.size(), 2u);
  // The kills hit uploads in flight: bytes streaming, pipelines running, uploads lost.
  EXPECT_GE(kills_streaming, 2);
  EXPECT_GE(kills_in_pipeline, 2);
  EXPECT_GT(in_doubt_absent, 0);
}

}  // namespace
}  // namespace digmap::server
