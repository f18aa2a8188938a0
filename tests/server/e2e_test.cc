// End to end: the real digmapd on loopback, driven through gRPC like its users: create a
// site, upload simulated days, check detections / parking / paths / relocalization against
// the simulator's truth, restart the daemon, feed it garbage.
//
// ctest runs every case in its own process. Step1 uploads the days; every other case starts
// its daemon on a copy of that site's data dir, built once per build of the daemon and the
// test (under a file lock, so concurrent cases build it once) and kept in the build tree.
#include <fcntl.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <gdal.h>
#include <ogr_api.h>
#include <cpl_conv.h>
#include <cpl_vsi.h>
#include <ogr_srs_api.h>

#include "core/export/geotiff_writer.h"
#include "core/grid/geometry.h"
#include "core/reloc/map_file.h"
#include "core/reloc/semantic_map.h"
#include "core/sim/site_simulator.h"
#include "digmap/v1/detection.grpc.pb.h"
#include "digmap/v1/export.grpc.pb.h"
#include "digmap/v1/flight.grpc.pb.h"
#include "digmap/v1/query.grpc.pb.h"
#include "digmap/v1/reloc.grpc.pb.h"
#include "digmap/v1/semantic_map.grpc.pb.h"
#include "digmap/v1/site.grpc.pb.h"
#include "digmap/v1/surface.grpc.pb.h"
#include "tests/server/daemon_process.h"

namespace digmap::server {
namespace {

constexpr int kDays = 4;

// The simulated site, its days as GeoTIFF bytes, shared by the tests (generated once).
struct SimData {
  sim::SiteSimulator sim;
  std::vector<std::string> tiffs;
  std::vector<std::string> orthos;  // RGB GeoTIFFs, uploaded with the DEMs
  std::vector<sim::DayFlight> days;
};

const SimData& Data() {
  static const SimData* data = [] {
    auto cfg = sim::SimConfig::Default();
    cfg.num_days = kDays;
    cfg.with_ortho = true;
    auto s = sim::SiteSimulator::Create(cfg);
    auto* d = new SimData{std::move(*s), {}, {}, {}};
    for (int k = 0; k < kDays; ++k) {
      auto day = d->sim.Day(k);
      auto bytes = exporting::EncodeDemGeoTiff(day->dem);
      auto ortho = exporting::EncodeRgbGeoTiff(d->sim.site().grid, day->ortho->rgb);
      if (!bytes.ok() || !ortho.ok()) std::abort();
      d->tiffs.emplace_back(bytes->begin(), bytes->end());
      d->orthos.emplace_back(ortho->begin(), ortho->end());
      d->days.push_back(std::move(*day));
    }
    return d;
  }();
  return *data;
}

// The share of cells whose surface class a client got equals the truth, and the share of
// true road cells found as road.
struct SurfaceAgreement {
  double all = 0.0;
  double roads = 0.0;
};
SurfaceAgreement AgreeWithTruth(const v1::SurfaceClasses& got,
                                const std::vector<std::uint8_t>& truth) {
  EXPECT_EQ(got.classes().size(), truth.size());
  if (got.classes().size() != truth.size()) return {};
  std::size_t agree = 0, roads = 0, roads_found = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const auto c = static_cast<std::uint8_t>(got.classes()[i]);
    if (c == truth[i]) ++agree;
    if (truth[i] == 1) {
      ++roads;
      if (c == 1) ++roads_found;
    }
  }
  return {static_cast<double>(agree) / truth.size(),
          static_cast<double>(roads_found) / std::max<std::size_t>(1, roads)};
}

// What a build of the daemon and of this test is: their sizes and modification times.
std::string BuildStamp() {
  std::string stamp;
  for (const char* path : {DIGMAPD_PATH, DIGMAP_DEFAULT_MODEL, "/proc/self/exe"}) {
    struct stat st {};
    stat(path, &st);
    stamp += std::to_string(st.st_size) + "." + std::to_string(st.st_mtim.tv_sec) + "." +
             std::to_string(st.st_mtim.tv_nsec) + " ";
  }
  return stamp;
}

class E2eTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/digmap_e2e_XXXXXX";
    work_dir_ = mkdtemp(tmpl);
    data_dir_ = work_dir_ + "/data";
  }
  void TearDown() override {
    daemon_.reset();
    std::filesystem::remove_all(work_dir_);
  }

  void StartDaemon() {
    daemon_ = std::make_unique<DaemonProcess>(DIGMAPD_PATH, std::vector<std::string>{}, data_dir_);
    ASSERT_TRUE(daemon_->Start()) << daemon_->log();
    channel_ = grpc::CreateChannel(daemon_->address(), grpc::InsecureChannelCredentials());
  }

  // Step 1's work on this case's data dir: the site created, every day uploaded (with its
  // orthophoto), one day again (idempotent). Stops the daemon.
  void UploadDays() {
    StartDaemon();
    const auto& site = Data().sim.site();
    site_id_ = CreateSimulatedSite("simulated");
    ASSERT_GT(site_id_, 0);
    for (int k = 0; k < kDays; ++k) {
      v1::UploadFlightResponse resp;
      auto st = Upload(site_id_, Data().tiffs[k], site.dates[k], &resp, Data().orthos[k]);
      ASSERT_TRUE(st.ok()) << st.error_message() << "\n" << daemon_->log();
      EXPECT_FALSE(resp.duplicate());
      EXPECT_GT(resp.flight().num_detections(), 10);
      flight_ids_.push_back(resp.flight().id());
    }
    // The same bytes again: idempotent.
    v1::UploadFlightResponse again;
    ASSERT_TRUE(Upload(site_id_, Data().tiffs[1], site.dates[1], &again, Data().orthos[1]).ok());
    EXPECT_TRUE(again.duplicate());
    EXPECT_EQ(again.flight().id(), flight_ids_[1]);
    EXPECT_EQ(daemon_->Stop(SIGTERM), 0) << daemon_->log();
  }

  // The uploaded site's copy in the build tree: a lock file beside it serializes the cases
  // that build or read it; its stamp names the build it was made by.
  class BaseLock {
   public:
    BaseLock() {
      std::filesystem::create_directories(kBase);
      fd_ = open((std::string(kBase) + ".lock").c_str(), O_CREAT | O_RDWR, 0644);
      if (fd_ >= 0) flock(fd_, LOCK_EX);
    }
    ~BaseLock() {
      if (fd_ < 0) return;
      flock(fd_, LOCK_UN);
      close(fd_);
    }
    // The site and flight ids of a base made by this build; false when there is none.
    bool Read(std::int64_t& site, std::vector<std::int64_t>& flights) const {
      std::ifstream in(std::string(kBase) + "/stamp");
      std::string stamp, ids;
      std::getline(in, stamp);
      std::getline(in, ids);
      if (stamp != BuildStamp()) return false;
      std::istringstream parse(ids);
      parse >> site;
      for (std::int64_t f; parse >> f;) flights.push_back(f);
      return true;
    }
    // Makes `data_dir` (the daemon stopped) the base.
    void Write(const std::string& data_dir, std::int64_t site,
               const std::vector<std::int64_t>& flights) const {
      std::filesystem::remove_all(std::string(kBase) + "/data");
      std::filesystem::copy(data_dir, std::string(kBase) + "/data",
                            std::filesystem::copy_options::recursive);
      std::ofstream out(std::string(kBase) + "/stamp");
      out << BuildStamp() << "\n" << site;
      for (std::int64_t f : flights) out << " " << f;
      out << "\n";
    }

   private:
    static constexpr const char* kBase = E2E_BASE_DIR;
    int fd_ = -1;
  };

  // Step 1's work, published as the base when this build has none yet.
  void UploadDaysAndPublish() {
    BaseLock lock;
    UploadDays();
    std::int64_t site = 0;
    std::vector<std::int64_t> flights;
    if (!HasFailure() && !lock.Read(site, flights)) lock.Write(data_dir_, site_id_, flight_ids_);
  }

  // Starts the daemon on a copy of the uploaded site (made by the first case that needs it
  // in this build).
  void StartOnUploadedSite() {
    {
      BaseLock lock;
      if (lock.Read(site_id_, flight_ids_)) {
        std::filesystem::remove_all(data_dir_);
        std::filesystem::copy(std::string(E2E_BASE_DIR) + "/data", data_dir_,
                              std::filesystem::copy_options::recursive);
      } else {
        UploadDays();
        if (!HasFailure()) lock.Write(data_dir_, site_id_, flight_ids_);
      }
    }
    ASSERT_EQ(flight_ids_.size(), static_cast<std::size_t>(kDays));
    StartDaemon();
  }

  static std::unique_ptr<grpc::ClientContext> Ctx(int seconds = 60) {
    return DeadlineContext(seconds);
  }

  // A site with the simulated site's grid and entrance; 0 on failure.
  std::int64_t CreateSimulatedSite(const std::string& name) {
    const auto& site = Data().sim.site();
    const v1::CreateSiteRequest req =
        SiteRequest(name, site.grid, site.entrance.position, site.entrance.yaw);
    v1::Site created;
    auto st = v1::SiteService::NewStub(channel_)->CreateSite(Ctx().get(), req, &created);
    EXPECT_TRUE(st.ok()) << st.error_message();
    return st.ok() ? created.id() : 0;
  }

  grpc::Status Upload(std::int64_t site_id, const std::string& bytes, const std::string& time,
                      v1::UploadFlightResponse* resp, const std::string& ortho = "") {
    return UploadGeoTiff(channel_, site_id, bytes, time, resp, ortho);
  }

  // The dump-truck parking suggestions (with the path to the best), 3 of them.
  v1::SuggestParkingResponse DumpTruckParking() {
    v1::SuggestParkingRequest req;
    req.set_site_id(site_id_);
    req.set_vehicle("dump_truck");
    req.set_k(3);
    req.set_with_path(true);
    v1::SuggestParkingResponse resp;
    auto st = v1::QueryService::NewStub(channel_)->SuggestParking(Ctx().get(), req, &resp);
    EXPECT_TRUE(st.ok()) << st.error_message();
    return resp;
  }

  // The simulator's landmarks imported as the site's sparse map (the paper's format).
  void ImportLandmarkMap() {
    std::vector<reloc::Landmark> landmarks;
    for (const auto& l : Data().sim.site().landmarks) landmarks.push_back({l.category, l.position});
    auto built = reloc::BuildNodeMap({}, landmarks);
    ASSERT_TRUE(built.ok());
    v1::ImportSparseMapRequest imp;
    imp.set_site_id(site_id_);
    imp.set_map_file(reloc::ExportMapText(built->map));
    v1::SparseMap imported;
    ASSERT_TRUE(v1::RelocalizationService::NewStub(channel_)
                    ->ImportSparseMap(Ctx().get(), imp, &imported)
                    .ok());
    EXPECT_TRUE(imported.imported());
  }

  std::string work_dir_;
  std::string data_dir_;
  std::int64_t site_id_ = 0;
  std::vector<std::int64_t> flight_ids_;
  std::unique_ptr<DaemonProcess> daemon_;
  std::shared_ptr<grpc::Channel> channel_;
};

TEST_F(E2eTest, Step1CreateSiteAndUploadDays) { UploadDaysAndPublish(); }

TEST_F(E2eTest, Step2DetectionsMatchTheTruth) {
  StartOnUploadedSite();
  ASSERT_FALSE(flight_ids_.empty());
  const auto& grid = Data().sim.site().grid;
  v1::ListDetectionsRequest req;
  req.set_flight_id(flight_ids_[0]);
  v1::ListDetectionsResponse resp;
  ASSERT_TRUE(
      v1::DetectionService::NewStub(channel_)->ListDetections(Ctx().get(), req, &resp).ok());
  // A true object (>= 0.5 m, not noise) is found when a detection of its class has its box
  // centre inside the object's box.
  int found = 0, total = 0;
  for (const auto& obj : Data().days[0].truth.objects) {
    if (obj.object_class == ObjectClass::kNoise || obj.height < 0.5f) continue;
    ++total;
    for (const auto& d : resp.detections()) {
      if (static_cast<int>(d.object_class()) - 1 != ToIndex(obj.object_class)) continue;
      if (obj.box.Contains({d.box().center().x(), d.box().center().y()})) {
        ++found;
        break;
      }
    }
  }
  ASSERT_GT(total, 30);
  const double recall = static_cast<double>(found) / total;
  std::printf("e2e: %d of %d true objects detected with the right class (%.2f)\n", found, total,
              recall);
  EXPECT_GE(recall, 0.8);  // measured 0.89
  (void)grid;

  // The orthophotos' buildings are landmarks of the derived sparse map: one near the site
  // office (measured 0.1 m from it).
  v1::GetSparseMapRequest sreq;
  sreq.set_site_id(site_id_);
  v1::SparseMap sparse;
  ASSERT_TRUE(
      v1::RelocalizationService::NewStub(channel_)->GetSparseMap(Ctx().get(), sreq, &sparse).ok());
  EXPECT_FALSE(sparse.imported());
  double nearest = 1e9;
  for (const auto& l : Data().sim.site().landmarks) {
    if (l.category != "site_office") continue;
    for (const auto& n : sparse.nodes()) {
      if (n.category() != "building") continue;
      nearest = std::min(
          nearest, std::hypot(n.position().x() - l.position.x, n.position().y() - l.position.y));
    }
  }
  std::printf("e2e: building node %.1f m from the site office\n", nearest);
  EXPECT_LT(nearest, 10.0);
}

TEST_F(E2eTest, Step3ParkingLandsInTheTrueDumpTruckArea) {
  StartOnUploadedSite();
  const v1::SuggestParkingResponse parking_ = DumpTruckParking();
  ASSERT_FALSE(parking_.suggestions().empty()) << parking_.reason();
  const int last = kDays - 1;
  for (const auto& s : parking_.suggestions()) {
    bool inside = false;
    for (const auto& area : Data().sim.site().areas) {
      if (area.object_class != ObjectClass::kDumpTruck || area.first_day > last ||
          area.last_day < last)
        continue;
      inside |= PolygonContains(area.polygon, {s.pose().x(), s.pose().y()});
    }
    EXPECT_TRUE(inside) << "suggestion at " << s.pose().x() << ", " << s.pose().y();
  }
  EXPECT_GT(parking_.path().points_size(), 1);
}

TEST_F(E2eTest, Step4SemanticPathAvoidsOccupiedAreas) {
  StartOnUploadedSite();
  const v1::SuggestParkingResponse parking_ = DumpTruckParking();
  ASSERT_FALSE(parking_.suggestions().empty());
  v1::PlanPathRequest req;
  req.set_site_id(site_id_);
  req.mutable_goal()->set_x(parking_.suggestions(0).pose().x());
  req.mutable_goal()->set_y(parking_.suggestions(0).pose().y());
  req.set_vehicle("dump_truck");
  req.set_compare_obstacle_only(true);
  v1::PlanPathResponse resp;
  auto st = v1::QueryService::NewStub(channel_)->PlanPath(Ctx().get(), req, &resp);
  ASSERT_TRUE(st.ok()) << st.error_message();
  std::printf(
      "e2e: semantic path %.1f m, %.1f%% occupied, %.1f%% on road; obstacle-only %.1f m, %.1f%% "
      "occupied, %.1f%% on road\n",
      resp.path().length_m(), 100 * resp.path().occupied_share(), 100 * resp.path().road_share(),
      resp.obstacle_only().length_m(), 100 * resp.obstacle_only().occupied_share(),
      100 * resp.obstacle_only().road_share());
  // The latest orthophoto's surface classes, as a client gets them, against the truth. The
  // default surface model learnt from these very simulated days (in-sample: this checks the
  // wiring; held-out accuracy, 0.967 / 0.988, is surface_sim_test's, docs/surface.md).
  v1::GetSemanticMapRequest sreq;
  sreq.set_site_id(site_id_);
  sreq.set_with_surface(true);
  v1::GetSemanticMapResponse smap;
  ASSERT_TRUE(
      v1::SemanticMapService::NewStub(channel_)->GetSemanticMap(Ctx().get(), sreq, &smap).ok());
  const auto& grid = Data().sim.site().grid;
  ASSERT_EQ(smap.surface().rows(), grid.rows);
  ASSERT_EQ(smap.surface().cols(), grid.cols);
  ASSERT_EQ(smap.surface().scale(), 1);
  ASSERT_GT(smap.surface().class_names_size(), 1);
  EXPECT_EQ(smap.surface().class_names(1), "road");
  const SurfaceAgreement agree =
      AgreeWithTruth(smap.surface(), Data().days[kDays - 1].ortho->surface);
  std::printf("e2e: surface classes agree with the truth on %.1f%% of the cells, roads %.1f%%\n",
              100.0 * agree.all, 100.0 * agree.roads);
  EXPECT_GT(agree.all, 0.9);
  EXPECT_GT(agree.roads, 0.9);
  // The orthophotos' roads: measured 35% of the semantic path on road, 11% of the other.
  EXPECT_GT(resp.path().road_share(), resp.obstacle_only().road_share() + 0.1);
  // Measured: 22% vs 76% of the length, 20% longer (the detour around the occupied areas).
  EXPECT_LE(resp.path().occupied_share(), 0.75 * resp.obstacle_only().occupied_share());
  EXPECT_LE(resp.path().length_m(), 1.3 * resp.obstacle_only().length_m());
}

TEST_F(E2eTest, Step5RelocalizationConvergesOnTheDrive) {
  StartOnUploadedSite();
  ImportLandmarkMap();
  auto stub = v1::RelocalizationService::NewStub(channel_);

  v1::StartRelocalizationRequest start;
  start.set_site_id(site_id_);
  v1::StartRelocalizationResponse session;
  ASSERT_TRUE(stub->StartRelocalization(Ctx().get(), start, &session).ok());
  const auto drive = Data().sim.Drive();
  ASSERT_GT(drive.size(), 20u);
  bool converged = false;
  double error = 1e9;
  for (std::size_t i = 0; i < drive.size() && !converged; ++i) {
    const auto& step = drive[i];
    v1::ObserveRequest obs;
    obs.set_session_id(session.session_id());
    const auto& lms = Data().sim.site().landmarks;
    if (step.left_landmark >= 0) {
      obs.mutable_left()->set_category(lms[step.left_landmark].category);
      obs.mutable_left()->set_distance_m(step.left_distance);
    }
    if (step.right_landmark >= 0) {
      obs.mutable_right()->set_category(lms[step.right_landmark].category);
      obs.mutable_right()->set_distance_m(step.right_distance);
    }
    if (i > 0) {
      obs.set_odom_forward_m(step.odom_forward);
      obs.set_odom_left_m(step.odom_left);
      obs.set_odom_yaw_rad(step.odom_yaw);
    }
    v1::ObserveResponse resp;
    auto st = stub->Observe(Ctx().get(), obs, &resp);
    ASSERT_TRUE(st.ok()) << st.error_message();
    if (resp.converged()) {
      converged = true;
      error = std::hypot(resp.best().pose().x() - step.pose.position.x,
                         resp.best().pose().y() - step.pose.position.y);
      std::printf("e2e: relocalization converged after %d steps, error %.2f m (+- %.2f m)\n",
                  resp.step(), error, resp.best().position_sigma_m());
      // The filter's own uncertainty is reported, finite and not wildly off the error.
      EXPECT_GT(resp.best().position_sigma_m(), 0.0);
      EXPECT_LT(resp.best().position_sigma_m(), 5.0);
    }
  }
  EXPECT_TRUE(converged);
  EXPECT_LT(error, 2.0);
  v1::EndRelocalizationRequest end;
  end.set_session_id(session.session_id());
  v1::EndRelocalizationResponse ended;
  EXPECT_TRUE(stub->EndRelocalization(Ctx().get(), end, &ended).ok());
}

TEST_F(E2eTest, Step6RestartGivesTheSameAnswers) {
  StartOnUploadedSite();
  ImportLandmarkMap();
  const v1::SuggestParkingResponse parking_ = DumpTruckParking();
  EXPECT_EQ(daemon_->Stop(SIGKILL), 128 + SIGKILL);
  StartDaemon();
  v1::ListFlightsRequest lf;
  lf.set_site_id(site_id_);
  v1::ListFlightsResponse flights;
  ASSERT_TRUE(v1::FlightService::NewStub(channel_)->ListFlights(Ctx().get(), lf, &flights).ok());
  EXPECT_EQ(flights.flights_size(), kDays);
  v1::SuggestParkingRequest req;
  req.set_site_id(site_id_);
  req.set_vehicle("dump_truck");
  req.set_k(3);
  req.set_with_path(true);
  v1::SuggestParkingResponse again;
  ASSERT_TRUE(v1::QueryService::NewStub(channel_)->SuggestParking(Ctx().get(), req, &again).ok());
  ASSERT_EQ(again.suggestions_size(), parking_.suggestions_size());
  for (int i = 0; i < again.suggestions_size(); ++i) {
    EXPECT_DOUBLE_EQ(again.suggestions(i).pose().x(), parking_.suggestions(i).pose().x());
    EXPECT_DOUBLE_EQ(again.suggestions(i).pose().y(), parking_.suggestions(i).pose().y());
  }
  v1::SparseMap sparse;
  v1::GetSparseMapRequest gs;
  gs.set_site_id(site_id_);
  ASSERT_TRUE(
      v1::RelocalizationService::NewStub(channel_)->GetSparseMap(Ctx().get(), gs, &sparse).ok());
  EXPECT_TRUE(sparse.imported()) << "the imported sparse map survives a restart";
}

TEST_F(E2eTest, Step7GarbageGetsClearStatusesAndLosesNothing) {
  StartOnUploadedSite();
  v1::UploadFlightResponse resp;
  auto st = Upload(site_id_, std::string(5000, '\x42'), "2026-05-01", &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  // A truncated GeoTIFF.
  st = Upload(site_id_, Data().tiffs[0].substr(0, Data().tiffs[0].size() / 3), "2026-05-02", &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  // A VRT reading a server file (issue 15): refused, and no server path in the answer.
  st = Upload(site_id_,
              "<VRTDataset rasterXSize=\"8\" rasterYSize=\"8\"><VRTRasterBand dataType=\"Byte\" "
              "band=\"1\" subClass=\"VRTRawRasterBand\"><SourceFilename>/etc/passwd"
              "</SourceFilename></VRTRasterBand></VRTDataset>",
              "2026-05-02", &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  EXPECT_EQ(st.error_message().find('/'), std::string::npos) << st.error_message();
  st = Upload(site_id_, Data().tiffs[0], "not a date", &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  st = Upload(987654, Data().tiffs[0], "2026-05-03", &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::NOT_FOUND);
  // A good DEM with a broken orthophoto: rejected as a whole, nothing stored.
  st = Upload(site_id_, Data().tiffs[0], "2026-05-04", &resp, std::string(3000, '\x17'));
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  EXPECT_NE(st.error_message().find("orthophoto"), std::string::npos) << st.error_message();

  auto q = v1::QueryService::NewStub(channel_);
  v1::PlanPathRequest path;
  path.set_site_id(site_id_);
  path.mutable_goal()->set_x(0.0);  // far outside the site
  path.mutable_goal()->set_y(0.0);
  v1::PlanPathResponse path_resp;
  EXPECT_EQ(q->PlanPath(Ctx().get(), path, &path_resp).error_code(),
            grpc::StatusCode::OUT_OF_RANGE);
  path.mutable_goal()->set_x(std::nan(""));
  EXPECT_EQ(q->PlanPath(Ctx().get(), path, &path_resp).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  v1::SuggestParkingRequest park;
  park.set_site_id(site_id_);
  park.set_vehicle("spaceship");
  v1::SuggestParkingResponse park_resp;
  EXPECT_EQ(q->SuggestParking(Ctx().get(), park, &park_resp).error_code(),
            grpc::StatusCode::NOT_FOUND);

  auto r = v1::RelocalizationService::NewStub(channel_);
  v1::ImportSparseMapRequest imp;
  imp.set_site_id(site_id_);
  imp.set_map_file("pole, 1, 2: 0, 5\nbad line\n");
  v1::SparseMap sm;
  auto ist = r->ImportSparseMap(Ctx().get(), imp, &sm);
  EXPECT_EQ(ist.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(ist.error_message().find("line"), std::string::npos) << ist.error_message();
  v1::ObserveRequest obs;
  obs.set_session_id("no-such-session");
  v1::ObserveResponse obs_resp;
  EXPECT_EQ(r->Observe(Ctx().get(), obs, &obs_resp).error_code(), grpc::StatusCode::NOT_FOUND);

  // Nothing stored was lost, and the daemon still serves.
  v1::ListFlightsRequest lf;
  lf.set_site_id(site_id_);
  v1::ListFlightsResponse flights;
  ASSERT_TRUE(v1::FlightService::NewStub(channel_)->ListFlights(Ctx().get(), lf, &flights).ok());
  EXPECT_EQ(flights.flights_size(), kDays);
  EXPECT_EQ(HealthCheck(channel_, ""), "SERVING");
  EXPECT_EQ(daemon_->Stop(SIGTERM), 0) << daemon_->log();
}

// The operator's loop: label every detection of the uploaded days with the simulator's
// truth (the class of the true object whose box holds the detection's centre, else noise),
// train the site's classifier, and find it active.
TEST_F(E2eTest, Step8LabelledDaysTrainTheSiteModel) {
  StartOnUploadedSite();
  auto det = v1::DetectionService::NewStub(channel_);
  for (int k = 0; k < kDays; ++k) {
    v1::ListDetectionsRequest lreq;
    lreq.set_flight_id(flight_ids_[k]);
    v1::ListDetectionsResponse dets;
    ASSERT_TRUE(det->ListDetections(Ctx().get(), lreq, &dets).ok());
    v1::LabelDetectionsRequest label;
    label.set_flight_id(flight_ids_[k]);
    for (const auto& d : dets.detections()) {
      ObjectClass truth = ObjectClass::kNoise;
      for (const auto& obj : Data().days[k].truth.objects) {
        if (obj.box.Contains({d.box().center().x(), d.box().center().y()})) {
          truth = obj.object_class;
          break;
        }
      }
      auto* l = label.add_labels();
      l->set_detection_id(d.id());
      l->set_object_class(static_cast<v1::ObjectClass>(ToIndex(truth) + 1));
    }
    v1::LabelDetectionsResponse labelled;
    auto st = det->LabelDetections(Ctx().get(), label, &labelled);
    ASSERT_TRUE(st.ok()) << st.error_message();
    EXPECT_EQ(labelled.labelled(), dets.detections_size());
  }
  // One labelled flight is too few.
  v1::TrainClassifierRequest one;
  one.set_site_id(site_id_);
  one.add_flight_ids(flight_ids_[0]);
  v1::ModelInfo info;
  EXPECT_EQ(det->TrainClassifier(Ctx(300).get(), one, &info).error_code(),
            grpc::StatusCode::FAILED_PRECONDITION);
  v1::TrainClassifierRequest all;
  all.set_site_id(site_id_);
  auto st = det->TrainClassifier(Ctx(300).get(), all, &info);
  ASSERT_TRUE(st.ok()) << st.error_message() << "\n" << daemon_->log();
  std::printf("e2e: site model %lld: %s\n", static_cast<long long>(info.model_id()),
              info.description().c_str());
  EXPECT_EQ(info.site_id(), site_id_);
  EXPECT_NE(info.description().find("cross-validated over 4"), std::string::npos);
  EXPECT_GT(info.mean_iou(), 0.5);
  int support = 0;
  for (const auto& e : info.evaluation()) support += e.support();
  EXPECT_GT(support, 100);  // the four held-out flights' objects
  v1::GetModelInfoRequest get;
  get.set_site_id(site_id_);
  v1::ModelInfo active;
  ASSERT_TRUE(det->GetModelInfo(Ctx().get(), get, &active).ok());
  EXPECT_EQ(active.model_id(), info.model_id());
}

// A camera with another colour response (channels rotated, darker): the default surface
// model, trained on the simulator's colours, no longer finds the roads. An operator labels
// three flights' orthophotos (a rectangle first, then whole rasters), trains the site's
// model, and the fourth flight -- never labelled -- is re-classified with it. Garbage gets
// clear statuses and changes no labels.
TEST_F(E2eTest, Step9OperatorSurfaceLabelsTrainTheSiteSurfaceModel) {
  StartOnUploadedSite();
  const std::int64_t site = CreateSimulatedSite("other-camera");
  ASSERT_GT(site, 0);
  const auto& grid = Data().sim.site().grid;
  std::vector<std::int64_t> flights;
  for (int k = 0; k < kDays; ++k) {
    std::vector<std::uint8_t> rgb = Data().days[k].ortho->rgb;
    for (std::size_t i = 0; i + 2 < rgb.size(); i += 3) {
      const std::uint8_t r = rgb[i], g = rgb[i + 1], b = rgb[i + 2];
      rgb[i] = static_cast<std::uint8_t>(20 + 0.75 * g);
      rgb[i + 1] = static_cast<std::uint8_t>(20 + 0.75 * b);
      rgb[i + 2] = static_cast<std::uint8_t>(20 + 0.75 * r);
    }
    auto ortho = exporting::EncodeRgbGeoTiff(grid, rgb);
    ASSERT_TRUE(ortho.ok());
    v1::UploadFlightResponse resp;
    auto st = Upload(site, Data().tiffs[k], Data().sim.site().dates[k], &resp,
                     std::string(ortho->begin(), ortho->end()));
    ASSERT_TRUE(st.ok()) << st.error_message();
    flights.push_back(resp.flight().id());
  }
  auto maps = v1::SemanticMapService::NewStub(channel_);
  auto latest_surface = [&](SurfaceAgreement* out) {
    v1::GetSemanticMapRequest req;
    req.set_site_id(site);
    req.set_with_surface(true);
    v1::GetSemanticMapResponse resp;
    auto st = maps->GetSemanticMap(Ctx().get(), req, &resp);
    ASSERT_TRUE(st.ok()) << st.error_message();
    EXPECT_EQ(resp.surface().flight_id(), flights.back());
    *out = AgreeWithTruth(resp.surface(), Data().days[kDays - 1].ortho->surface);
  };
  SurfaceAgreement before;
  latest_surface(&before);

  auto surf = v1::SurfaceService::NewStub(channel_);
  v1::SurfaceModelInfo info;
  v1::GetSurfaceModelInfoRequest get;
  get.set_site_id(site);
  ASSERT_TRUE(surf->GetSurfaceModelInfo(Ctx().get(), get, &info).ok());
  EXPECT_FALSE(info.site_model());
  ASSERT_EQ(info.class_names_size(), 8);
  EXPECT_EQ(info.class_names(1), "road");

  // A 10 m x 5 m rectangle on cell edges: exactly 40 x 20 cells of road.
  v1::LabelSurfaceRequest rect;
  rect.set_flight_id(flights[0]);
  auto* region = rect.add_regions();
  region->set_surface_class("road");
  const double x0 = grid.origin_x + 10.0, y0 = grid.origin_y + 10.0;
  for (const auto& [x, y] : std::vector<std::pair<double, double>>{
           {x0, y0}, {x0 + 10, y0}, {x0 + 10, y0 + 5}, {x0, y0 + 5}}) {
    auto* v = region->mutable_polygon()->add_vertices();
    v->set_x(x);
    v->set_y(y);
  }
  v1::LabelSurfaceResponse labelled;
  ASSERT_TRUE(surf->LabelSurface(Ctx().get(), rect, &labelled).ok());
  EXPECT_EQ(labelled.labelled_cells(),
            static_cast<std::int64_t>(10 * 5 / (grid.cell_size * grid.cell_size)));
  EXPECT_EQ(labelled.cells_per_class(1), labelled.labelled_cells());
  // One labelled flight is too few.
  v1::TrainSurfaceClassifierRequest train;
  train.set_site_id(site);
  EXPECT_EQ(surf->TrainSurfaceClassifier(Ctx(120).get(), train, &info).error_code(),
            grpc::StatusCode::FAILED_PRECONDITION);

  // Whole rasters (as painted in a GIS) on three flights, replacing the rectangle.
  for (int k = 0; k < 3; ++k) {
    v1::LabelSurfaceRequest req;
    req.set_flight_id(flights[k]);
    const auto& truth = Data().days[k].ortho->surface;
    req.set_raster(std::string(truth.begin(), truth.end()));
    ASSERT_TRUE(surf->LabelSurface(Ctx().get(), req, &labelled).ok());
    EXPECT_EQ(labelled.labelled_cells(), grid.num_cells());
  }

  // Garbage: clear statuses.
  auto code = [&](const v1::LabelSurfaceRequest& req) {
    v1::LabelSurfaceResponse r;
    return surf->LabelSurface(Ctx().get(), req, &r).error_code();
  };
  v1::LabelSurfaceRequest bad = rect;
  bad.set_flight_id(987654);
  EXPECT_EQ(code(bad), grpc::StatusCode::NOT_FOUND);
  bad = rect;
  bad.mutable_regions(0)->set_surface_class("lava");
  EXPECT_EQ(code(bad), grpc::StatusCode::INVALID_ARGUMENT);
  bad = rect;
  bad.mutable_regions(0)->mutable_polygon()->mutable_vertices(1)->set_x(NAN);
  EXPECT_EQ(code(bad), grpc::StatusCode::INVALID_ARGUMENT);
  bad = rect;
  for (auto& v : *bad.mutable_regions(0)->mutable_polygon()->mutable_vertices()) {
    v.set_x(v.x() - 1e5);  // far outside the site
  }
  EXPECT_EQ(code(bad), grpc::StatusCode::INVALID_ARGUMENT);
  bad = rect;
  bad.set_raster("abc");
  EXPECT_EQ(code(bad), grpc::StatusCode::INVALID_ARGUMENT);
  bad.clear_regions();
  bad.set_raster(std::string(grid.num_cells(), '\x09'));  // class 9 does not exist
  EXPECT_EQ(code(bad), grpc::StatusCode::INVALID_ARGUMENT);
  {  // A flight uploaded without an orthophoto (dated before the others: not the latest).
    v1::UploadFlightResponse resp;
    ASSERT_TRUE(Upload(site, Data().tiffs[0], "2026-01-01", &resp).ok());
    bad = rect;
    bad.set_flight_id(resp.flight().id());
    EXPECT_EQ(code(bad), grpc::StatusCode::FAILED_PRECONDITION);
  }

  auto st = surf->TrainSurfaceClassifier(Ctx(300).get(), train, &info);
  ASSERT_TRUE(st.ok()) << st.error_message() << "\n" << daemon_->log();
  std::printf("e2e: site surface model: %s\n", info.description().c_str());
  {  // The daemon's timing of it.
    std::istringstream log(daemon_->log());
    for (std::string line; std::getline(log, line);) {
      if (line.find("surface model trained in") != std::string::npos) {
        std::printf("e2e: %s\n", line.c_str());
      }
    }
  }
  EXPECT_TRUE(info.site_model());
  EXPECT_EQ(info.labelled_flights(), 3);
  EXPECT_EQ(info.trained_cells(), 3 * grid.num_cells());
  EXPECT_GT(info.held_out_accuracy(), 0.9);
  EXPECT_EQ(info.classes(1).surface_class(), "road");
  EXPECT_GT(info.classes(1).iou(), 0.9);
  EXPECT_EQ(info.reclassified_flight_id(), flights.back());

  SurfaceAgreement after;
  latest_surface(&after);
  std::printf(
      "e2e: other camera, unlabelled latest flight: surface agrees with the truth on %.1f%% of "
      "the cells (roads %.1f%%) with the default model, %.1f%% (roads %.1f%%) with the site's\n",
      100 * before.all, 100 * before.roads, 100 * after.all, 100 * after.roads);
  EXPECT_LT(before.roads, 0.5);
  EXPECT_GT(after.all, 0.9);
  EXPECT_GT(after.roads, 0.9);

  // After a restart: the site's model is active and the re-classified surface is served.
  EXPECT_EQ(daemon_->Stop(SIGKILL), 128 + SIGKILL);
  StartDaemon();
  surf = v1::SurfaceService::NewStub(channel_);
  maps = v1::SemanticMapService::NewStub(channel_);
  ASSERT_TRUE(surf->GetSurfaceModelInfo(Ctx().get(), get, &info).ok());
  EXPECT_TRUE(info.site_model());
  EXPECT_EQ(info.trained_cells(), 3 * grid.num_cells());
  SurfaceAgreement restarted;
  latest_surface(&restarted);
  EXPECT_DOUBLE_EQ(restarted.all, after.all);

  // A corrupted stored model: reported as DATA_LOSS, and uploads go on with the default.
  if (std::system("command -v sqlite3 >/dev/null") != 0) GTEST_SKIP() << "sqlite3 CLI missing";
  EXPECT_EQ(daemon_->Stop(SIGTERM), 0);
  const std::string corrupt =
      "sqlite3 " + data_dir_ + "/digmap.db \"UPDATE surface_models SET bytes = x'00ff'\"";
  ASSERT_EQ(std::system(corrupt.c_str()), 0);
  StartDaemon();
  surf = v1::SurfaceService::NewStub(channel_);
  EXPECT_EQ(surf->GetSurfaceModelInfo(Ctx().get(), get, &info).error_code(),
            grpc::StatusCode::DATA_LOSS);
  v1::UploadFlightResponse resp;
  auto up = Upload(site, Data().tiffs[kDays - 1], "2026-12-01", &resp, Data().orthos[kDays - 1]);
  EXPECT_TRUE(up.ok()) << up.error_message();
  EXPECT_NE(daemon_->log().find("classifying with the default surface model"), std::string::npos);
}


// Exports as a GIS or robotics user opens them: every file streamed by ExportService reopens
// with GDAL/OGR, carries the site CRS and geotransform, and holds what the API answers.
struct ExportedFile {
  std::string bytes;
  std::string media_type;
};

// The files of one Export call by name; the status in `status`.
std::map<std::string, ExportedFile> RunExport(const std::shared_ptr<grpc::Channel>& channel,
                                              const v1::ExportRequest& req, grpc::Status* status) {
  auto ctx = DeadlineContext(120);
  auto reader = v1::ExportService::NewStub(channel)->Export(ctx.get(), req);
  std::map<std::string, ExportedFile> files;
  std::map<std::string, std::int64_t> declared;
  std::string current;
  v1::ExportChunk chunk;
  while (reader->Read(&chunk)) {
    if (!chunk.file_name().empty()) {
      current = chunk.file_name();
      files[current].media_type = chunk.media_type();
      declared[current] = chunk.file_bytes();
    }
    EXPECT_FALSE(current.empty());
    EXPECT_LE(chunk.data().size(), std::size_t{1} << 20);
    files[current].bytes += chunk.data();
  }
  *status = reader->Finish();
  for (const auto& [name, f] : files) {
    EXPECT_EQ(static_cast<std::int64_t>(f.bytes.size()), declared[name]) << name;
  }
  return files;
}

// A GDAL dataset over `bytes` (a /vsimem/ file, removed with the dataset).
class MemDataset {
 public:
  MemDataset(std::string bytes, bool vector) : bytes_(std::move(bytes)) {
    static int counter = 0;
    path_ = "/vsimem/e2e_export_" + std::to_string(++counter);
    VSIFCloseL(VSIFileFromMemBuffer(path_.c_str(),
                                    reinterpret_cast<GByte*>(bytes_.data()),
                                    static_cast<vsi_l_offset>(bytes_.size()), FALSE));
    ds_ = GDALOpenEx(path_.c_str(), (vector ? GDAL_OF_VECTOR : GDAL_OF_RASTER) | GDAL_OF_READONLY,
                     nullptr, nullptr, nullptr);
  }
  ~MemDataset() {
    if (ds_) GDALClose(ds_);
    VSIUnlink(path_.c_str());
  }
  GDALDatasetH get() const { return ds_; }
  // Band `b` (1-based) as floats, row-major.
  std::vector<float> Band(int b) const {
    const int w = GDALGetRasterXSize(ds_), h = GDALGetRasterYSize(ds_);
    std::vector<float> v(static_cast<std::size_t>(w) * h);
    EXPECT_EQ(GDALRasterIO(GDALGetRasterBand(ds_, b), GF_Read, 0, 0, w, h, v.data(), w, h,
                           GDT_Float32, 0, 0),
              CE_None);
    return v;
  }

 private:
  std::string bytes_;  // the file's memory (GDAL reads it in place)
  std::string path_;
  GDALDatasetH ds_ = nullptr;
};

int EpsgOf(const char* wkt) {
  OGRSpatialReferenceH srs = OSRNewSpatialReference(wkt);
  int code = 0;
  if (srs && OSRAutoIdentifyEPSG(srs) == OGRERR_NONE) {
    const char* c = OSRGetAuthorityCode(srs, nullptr);
    code = c ? std::atoi(c) : 0;
  }
  if (srs) OSRDestroySpatialReference(srs);
  return code;
}

TEST_F(E2eTest, Step10ExportsReopenInGdalAndHoldWhatTheApiSays) {
  StartOnUploadedSite();
  GDALAllRegister();
  const SiteGrid& grid = Data().sim.site().grid;
  const int last = kDays - 1;
  auto raster = [&](v1::RasterLayer layer, std::function<void(v1::ExportRequest&)> more = {}) {
    v1::ExportRequest req;
    req.set_site_id(site_id_);
    req.mutable_raster()->set_layer(layer);
    if (more) more(req);
    grpc::Status st;
    auto files = RunExport(channel_, req, &st);
    EXPECT_TRUE(st.ok()) << st.error_message();
    EXPECT_EQ(files.size(), 1u);
    return files.empty() ? ExportedFile{} : files.begin()->second;
  };
  // A raster on the whole site grid: size, geotransform, CRS, NaN nodata.
  auto check_georef = [&](const MemDataset& ds, int bands) {
    ASSERT_NE(ds.get(), nullptr);
    EXPECT_EQ(GDALGetRasterXSize(ds.get()), grid.cols);
    EXPECT_EQ(GDALGetRasterYSize(ds.get()), grid.rows);
    EXPECT_EQ(GDALGetRasterCount(ds.get()), bands);
    double gt[6];
    ASSERT_EQ(GDALGetGeoTransform(ds.get(), gt), CE_None);
    const auto want = grid.GeoTransform();
    for (int i = 0; i < 6; ++i) EXPECT_NEAR(gt[i], want[i], 1e-6) << i;
    EXPECT_EQ(EpsgOf(GDALGetProjectionRef(ds.get())), 6691);
    int has_nodata = 0;
    const double nodata = GDALGetRasterNoDataValue(GDALGetRasterBand(ds.get(), 1), &has_nodata);
    EXPECT_TRUE(has_nodata && std::isnan(nodata));
  };

  // The DEM (COG): the uploaded day's max layer, cell for cell.
  {
    const ExportedFile f = raster(v1::RASTER_LAYER_DEM, [](auto& r) { r.mutable_raster()->set_cog(true); });
    EXPECT_NE(f.media_type.find("cloud-optimized"), std::string::npos);
    MemDataset ds(f.bytes, false);
    check_georef(ds, 3);
    const std::vector<float> max = ds.Band(1);
    const Layer& truth = Data().days[last].dem.at(layers::kMax);
    std::int64_t same = 0, valid = 0;
    for (std::size_t i = 0; i < max.size(); ++i) {
      if (std::isnan(truth.data()[i])) continue;
      ++valid;
      same += std::abs(max[i] - truth.data()[i]) < 1e-4f;
    }
    EXPECT_GT(valid, grid.num_cells() / 2);
    EXPECT_EQ(same, valid);
  }
  // Ground and height above ground: height = the DEM's top surface minus the ground.
  {
    MemDataset dem(raster(v1::RASTER_LAYER_DEM).bytes, false);
    MemDataset ground(raster(v1::RASTER_LAYER_GROUND).bytes, false);
    MemDataset hag(raster(v1::RASTER_LAYER_HEIGHT_ABOVE_GROUND).bytes, false);
    check_georef(ground, 1);
    check_georef(hag, 1);
    const auto top = dem.Band(1), g = ground.Band(1), h = hag.Band(1);
    std::int64_t checked = 0, high = 0;
    for (std::size_t i = 0; i < h.size(); ++i) {
      if (std::isnan(top[i]) || std::isnan(g[i])) continue;
      ++checked;
      EXPECT_NEAR(h[i], top[i] - g[i], 1e-3f) << i;
      high += h[i] >= 0.5f;
      if (HasFailure()) break;
    }
    EXPECT_GT(checked, grid.num_cells() / 2);
    EXPECT_GT(high, 1000);  // the objects
  }
  // A fused field: GetSemanticMap's raster at full resolution (x 255, rounded).
  {
    MemDataset ds(raster(v1::RASTER_LAYER_FIELD, [](auto& r) {
                    r.mutable_raster()->set_object_class(v1::OBJECT_CLASS_DUMP_TRUCK);
                  }).bytes,
                  false);
    check_georef(ds, 1);
    v1::GetSemanticMapRequest mreq;
    mreq.set_site_id(site_id_);
    mreq.set_field_format(v1::GetSemanticMapRequest::FIELD_FORMAT_RASTER);
    mreq.add_classes(v1::OBJECT_CLASS_DUMP_TRUCK);
    mreq.set_max_field_pixels(grid.num_cells());
    mreq.set_with_surface(true);
    v1::GetSemanticMapResponse map;
    ASSERT_TRUE(v1::SemanticMapService::NewStub(channel_)->GetSemanticMap(Ctx().get(), mreq, &map).ok());
    ASSERT_EQ(map.fields_size(), 1);
    ASSERT_EQ(map.fields(0).scale(), 1);
    const std::string& u8 = map.fields(0).values_u8();
    const auto v = ds.Band(1);
    ASSERT_EQ(u8.size(), v.size());
    float peak = 0;
    for (std::size_t i = 0; i < v.size(); ++i) {
      ASSERT_NEAR(v[i], static_cast<std::uint8_t>(u8[i]) / 255.0f, 0.5f / 255 + 1e-4f) << i;
      peak = std::max(peak, v[i]);
    }
    EXPECT_GT(peak, 0.5f);
    // Every class as a band, named.
    MemDataset all(raster(v1::RASTER_LAYER_FIELD).bytes, false);
    check_georef(all, kNumObjectClasses);
    EXPECT_STREQ(GDALGetDescription(GDALGetRasterBand(all.get(), 3)), "dump_truck");
    // Surface classes: GetSemanticMap's with_surface at scale 1 (255 = unknown = NaN).
    MemDataset surface(raster(v1::RASTER_LAYER_SURFACE_CLASSES).bytes, false);
    check_georef(surface, 1);
    ASSERT_EQ(map.surface().scale(), 1);
    const auto s = surface.Band(1);
    ASSERT_EQ(map.surface().classes().size(), s.size());
    for (std::size_t i = 0; i < s.size(); ++i) {
      const auto c = static_cast<std::uint8_t>(map.surface().classes()[i]);
      if (c == 255) {
        ASSERT_TRUE(std::isnan(s[i])) << i;
      } else {
        ASSERT_EQ(s[i], static_cast<float>(c)) << i;
      }
    }
  }
  // The dump truck's costmap: lethal cells are inf, free ones cost >= 1; a window of it.
  {
    MemDataset ds(raster(v1::RASTER_LAYER_COSTMAP).bytes, false);
    check_georef(ds, 1);
    std::int64_t lethal = 0, bad = 0;
    for (float c : ds.Band(1)) {
      lethal += std::isinf(c);
      bad += !(c >= 1.0f);
    }
    EXPECT_GT(lethal, 0);
    EXPECT_EQ(bad, 0);
    MemDataset win(raster(v1::RASTER_LAYER_COSTMAP, [](auto& r) {
                     auto* w = r.mutable_window()->mutable_cells();
                     w->set_row(10);
                     w->set_col(20);
                     w->set_rows(30);
                     w->set_cols(40);
                   }).bytes,
                   false);
    ASSERT_NE(win.get(), nullptr);
    EXPECT_EQ(GDALGetRasterXSize(win.get()), 40);
    double gt[6];
    ASSERT_EQ(GDALGetGeoTransform(win.get(), gt), CE_None);
    EXPECT_NEAR(gt[0], grid.origin_x + 20 * grid.cell_size, 1e-6);
    EXPECT_NEAR(gt[3], grid.origin_y + (grid.rows - 10) * grid.cell_size, 1e-6);
  }

  // Vectors: the GeoPackage holds every layer in the site CRS with the API's counts.
  v1::ListDetectionsRequest dreq;
  dreq.set_flight_id(flight_ids_[last]);
  v1::ListDetectionsResponse dets;
  ASSERT_TRUE(v1::DetectionService::NewStub(channel_)->ListDetections(Ctx().get(), dreq, &dets).ok());
  v1::GetSemanticMapRequest rreq;
  rreq.set_site_id(site_id_);
  v1::GetSemanticMapResponse regions;
  ASSERT_TRUE(v1::SemanticMapService::NewStub(channel_)->GetSemanticMap(Ctx().get(), rreq, &regions).ok());
  v1::SuggestParkingRequest preq;
  preq.set_site_id(site_id_);
  preq.set_k(5);
  v1::SuggestParkingResponse parking;
  ASSERT_TRUE(v1::QueryService::NewStub(channel_)->SuggestParking(Ctx().get(), preq, &parking).ok());
  ASSERT_FALSE(parking.suggestions().empty());
  v1::GetSparseMapRequest sreq;
  sreq.set_site_id(site_id_);
  v1::SparseMap sparse;
  ASSERT_TRUE(v1::RelocalizationService::NewStub(channel_)->GetSparseMap(Ctx().get(), sreq, &sparse).ok());
  {
    v1::ExportRequest req;
    req.set_site_id(site_id_);
    auto* path = req.mutable_vector()->add_paths();
    path->mutable_goal()->set_x(parking.suggestions(0).pose().x());
    path->mutable_goal()->set_y(parking.suggestions(0).pose().y());
    grpc::Status st;
    auto files = RunExport(channel_, req, &st);
    ASSERT_TRUE(st.ok()) << st.error_message();
    ASSERT_EQ(files.size(), 1u);
    EXPECT_EQ(files.begin()->first, "site" + std::to_string(site_id_) + "_features.gpkg");
    MemDataset ds(files.begin()->second.bytes, true);
    ASSERT_NE(ds.get(), nullptr);
    EXPECT_EQ(GDALDatasetGetLayerCount(ds.get()), 8);
    const std::map<std::string, std::int64_t> want = {
        {"detections", dets.detections_size()}, {"detection_boxes", dets.detections_size()},
        {"regions", regions.regions_size()},     {"parking_poses", parking.suggestions_size()},
        {"paths", 1},                            {"map_nodes", sparse.nodes_size()}};
    for (const auto& [name, count] : want) {
      OGRLayerH layer = GDALDatasetGetLayerByName(ds.get(), name.c_str());
      ASSERT_NE(layer, nullptr) << name;
      EXPECT_EQ(OGR_L_GetFeatureCount(layer, TRUE), count) << name;
      char* wkt = nullptr;
      OSRExportToWkt(OGR_L_GetSpatialRef(layer), &wkt);
      EXPECT_EQ(EpsgOf(wkt), 6691) << name;
      CPLFree(wkt);
      OGR_L_ResetReading(layer);
      while (OGRFeatureH f = OGR_L_GetNextFeature(layer)) {
        OGRGeometryH g = OGR_F_GetGeometryRef(f);
        if (g) {
          EXPECT_TRUE(OGR_G_IsValid(g)) << name;
        }
        OGR_F_Destroy(f);
      }
    }
    // The best parking pose where SuggestParking puts it.
    OGRLayerH poses = GDALDatasetGetLayerByName(ds.get(), "parking_poses");
    OGR_L_SetAttributeFilter(poses, "rank = 1");
    OGRFeatureH best = OGR_L_GetNextFeature(poses);
    ASSERT_NE(best, nullptr);
    OGRGeometryH p = OGR_F_GetGeometryRef(best);
    EXPECT_NEAR(OGR_G_GetX(p, 0), parking.suggestions(0).pose().x(), 1e-6);
    EXPECT_NEAR(OGR_G_GetY(p, 0), parking.suggestions(0).pose().y(), 1e-6);
    OGR_F_Destroy(best);
  }
  // GeoJSON: one layer, WGS 84.
  {
    v1::ExportRequest req;
    req.set_site_id(site_id_);
    req.mutable_vector()->set_format(v1::VECTOR_FORMAT_GEOJSON);
    req.mutable_vector()->add_layers("regions");
    grpc::Status st;
    auto files = RunExport(channel_, req, &st);
    ASSERT_TRUE(st.ok()) << st.error_message();
    ASSERT_EQ(files.size(), 1u);
    EXPECT_EQ(files.begin()->second.media_type, "application/geo+json");
    MemDataset ds(files.begin()->second.bytes, true);
    ASSERT_NE(ds.get(), nullptr);
    OGRLayerH layer = GDALDatasetGetLayer(ds.get(), 0);
    EXPECT_EQ(OGR_L_GetFeatureCount(layer, TRUE), regions.regions_size());
    char* wkt = nullptr;
    OSRExportToWkt(OGR_L_GetSpatialRef(layer), &wkt);
    EXPECT_EQ(EpsgOf(wkt), 4326);
    CPLFree(wkt);
  }
  // nav2: the occupancy map (YAML + PGM on the site grid) and the keepout mask with its
  // filter-info parameters.
  {
    v1::ExportRequest req;
    req.set_site_id(site_id_);
    req.mutable_nav2()->set_layer(v1::NAV2_LAYER_OCCUPANCY);
    grpc::Status st;
    auto files = RunExport(channel_, req, &st);
    ASSERT_TRUE(st.ok()) << st.error_message();
    const std::string stem = "site" + std::to_string(site_id_) + "_occupancy";
    ASSERT_EQ(files.count(stem + ".yaml"), 1u);
    ASSERT_EQ(files.count(stem + ".pgm"), 1u);
    const std::string& yaml = files[stem + ".yaml"].bytes;
    EXPECT_NE(yaml.find("image: \"" + stem + ".pgm\""), std::string::npos) << yaml;
    EXPECT_NE(yaml.find("resolution: 0.250000"), std::string::npos) << yaml;
    // P5, a comment, "cols rows", 255, then one byte per cell.
    const std::string& pgm = files[stem + ".pgm"].bytes;
    const std::string dims =
        "\n" + std::to_string(grid.cols) + " " + std::to_string(grid.rows) + "\n255\n";
    EXPECT_EQ(pgm.substr(0, 3), "P5\n");
    const std::size_t at = pgm.find(dims);
    ASSERT_NE(at, std::string::npos);
    EXPECT_EQ(pgm.size(), at + dims.size() + static_cast<std::size_t>(grid.num_cells()));
    req.mutable_nav2()->set_layer(v1::NAV2_LAYER_KEEPOUT);
    files = RunExport(channel_, req, &st);
    ASSERT_TRUE(st.ok()) << st.error_message();
    EXPECT_EQ(files.size(), 3u);
    const std::string mask = "site" + std::to_string(site_id_) + "_keepout_mask";
    EXPECT_NE(files[mask + "_filter_info.yaml"].bytes.find("type: 0"), std::string::npos);
  }
  // Bad requests: clear statuses, and nothing is streamed.
  auto code_of = [&](std::function<void(v1::ExportRequest&)> make) {
    v1::ExportRequest req;
    req.set_site_id(site_id_);
    req.mutable_raster()->set_layer(v1::RASTER_LAYER_DEM);
    make(req);
    grpc::Status st;
    const auto files = RunExport(channel_, req, &st);
    EXPECT_TRUE(files.empty());
    return st.error_code();
  };
  EXPECT_EQ(code_of([](auto& r) { r.set_site_id(999); }), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(code_of([](auto& r) { r.set_flight_id(999999); }), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(code_of([](auto& r) { r.set_name("../../etc/passwd"); }),
            grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(code_of([](auto& r) { r.mutable_raster()->set_layer(v1::RasterLayer(99)); }),
            grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(code_of([](auto& r) { r.mutable_raster()->set_compress("JPEG2000"); }),
            grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(code_of([&](auto& r) {
              auto* w = r.mutable_window()->mutable_cells();
              w->set_row(grid.rows);
              w->set_rows(5);
              w->set_cols(5);
            }),
            grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(code_of([](auto& r) {
              auto* b = r.mutable_window()->mutable_bounds();
              b->set_min_x(0);
              b->set_min_y(0);
              b->set_max_x(1);
              b->set_max_y(1);
            }),
            grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(code_of([](auto& r) { r.mutable_vector()->add_layers("bogus"); }),
            grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(code_of([](auto& r) {
              r.mutable_raster()->set_layer(v1::RASTER_LAYER_COSTMAP);
              r.mutable_raster()->set_vehicle("bogus");
            }),
            grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(code_of([&](auto& r) {
              r.set_flight_id(flight_ids_[0]);
              r.mutable_raster()->set_layer(v1::RASTER_LAYER_FIELD);
            }),
            grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(code_of([](auto& r) { r.clear_raster(); }), grpc::StatusCode::INVALID_ARGUMENT);
  // An older flight's DEM is its own.
  {
    MemDataset ds(raster(v1::RASTER_LAYER_DEM, [&](auto& r) { r.set_flight_id(flight_ids_[0]); }).bytes,
                  false);
    ASSERT_NE(ds.get(), nullptr);
    const auto max = ds.Band(1);
    const Layer& truth = Data().days[0].dem.at(layers::kMax);
    std::int64_t differ = 0;
    for (std::size_t i = 0; i < max.size(); ++i) {
      if (!std::isnan(truth.data()[i])) differ += std::abs(max[i] - truth.data()[i]) >= 1e-4f;
    }
    EXPECT_EQ(differ, 0);
  }
}

}  // namespace
}  // namespace digmap::server
