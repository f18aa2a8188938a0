// The whole server under concurrent load for a bounded time: uploads (the real pipeline on
// small simulated days), deletes of flights and sites, sparse-map imports, labels and
// trainings of both models, and queries, on several sites at once, through a real gRPC
// channel to an in-process server on a SQLite file store. Built three times: plain, with
// AddressSanitizer and with ThreadSanitizer (DIGMAP_SANITIZER_TESTS).
//
// Checks: no crash, no sanitizer report (the sanitizers abort the process), every write
// that was acknowledged is present afterwards (also after a restart), and every call's
// status is one its situation explains (never ALREADY_EXISTS for an upload of new bytes,
// never INTERNAL, UNKNOWN or DATA_LOSS).
// Environment: DIGMAP_STRESS_SECONDS (default 30).
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <thread>

#include "absl/strings/str_cat.h"
#include "core/export/geotiff_writer.h"
#include "core/reloc/map_file.h"
#include "core/reloc/semantic_map.h"
#include "core/sim/site_simulator.h"
#include "digmap/v1/detection.grpc.pb.h"
#include "digmap/v1/flight.grpc.pb.h"
#include "digmap/v1/query.grpc.pb.h"
#include "digmap/v1/reloc.grpc.pb.h"
#include "digmap/v1/semantic_map.grpc.pb.h"
#include "digmap/v1/site.grpc.pb.h"
#include "digmap/v1/surface.grpc.pb.h"
#include "server/services.h"
#include "server/store/sqlite_store.h"
#include "tests/server/daemon_process.h"

namespace digmap::server {
namespace {

constexpr int kDays = 4;
constexpr int kSites = 3;  // live sites kept

struct Days {
  sim::SiteSimulator sim;
  std::vector<std::string> tiffs, orthos;
  std::vector<std::vector<std::uint8_t>> surfaces;  // true surface class per cell
};

const Days& SimDays() {
  static const Days* days = [] {
    auto cfg = sim::SimConfig::Tiny();
    cfg.num_days = kDays;
    cfg.with_ortho = true;
    auto s = sim::SiteSimulator::Create(cfg);
    if (!s.ok()) std::abort();
    auto* d = new Days{std::move(*s), {}, {}, {}};
    for (int k = 0; k < kDays; ++k) {
      auto day = d->sim.Day(k);
      auto tiff = exporting::EncodeDemGeoTiff(day->dem);
      auto ortho = exporting::EncodeRgbGeoTiff(d->sim.site().grid, day->ortho->rgb);
      if (!day.ok() || !tiff.ok() || !ortho.ok()) std::abort();
      d->tiffs.emplace_back(tiff->begin(), tiff->end());
      d->orthos.emplace_back(ortho->begin(), ortho->end());
      d->surfaces.push_back(day->ortho->surface);
    }
    return d;
  }();
  return *days;
}

// Every call's status, by operation and code, and those no situation explains.
class Statuses {
 public:
  void Record(const std::string& op, const grpc::Status& st, std::set<grpc::StatusCode> allowed) {
    std::lock_guard lock(mu_);
    ++counts_[op][st.error_code()];
    if (!st.ok() && !allowed.count(st.error_code())) {
      unexplained_.push_back(absl::StrCat(op, ": ", st.error_code(), " ", st.error_message()));
    }
  }
  void Report() {
    std::lock_guard lock(mu_);
    for (const auto& [op, codes] : counts_) {
      std::string line = op + ":";
      for (const auto& [code, n] : codes) absl::StrAppend(&line, " ", code, "=", n);
      std::printf("stress: %s\n", line.c_str());
    }
    for (const auto& u : unexplained_) ADD_FAILURE() << "unexplained status: " << u;
  }
  int Count(const std::string& op, grpc::StatusCode code) {
    std::lock_guard lock(mu_);
    return counts_[op][code];
  }

 private:
  std::mutex mu_;
  std::map<std::string, std::map<grpc::StatusCode, int>> counts_;
  std::vector<std::string> unexplained_;
};

// What the clients were told was stored, and what they were told was deleted.
class Ledger {
 public:
  void Stored(std::int64_t site, std::int64_t flight) {
    std::lock_guard lock(mu_);
    flights_[flight] = site;
  }
  void FlightDeleted(std::int64_t flight) {
    std::lock_guard lock(mu_);
    deleted_flights_.insert(flight);
  }
  void SiteDeleted(std::int64_t site) {
    std::lock_guard lock(mu_);
    deleted_sites_.insert(site);
  }
  // Acknowledged flights of sites still alive that were not deleted.
  std::map<std::int64_t, std::int64_t> Expected() {
    std::lock_guard lock(mu_);
    std::map<std::int64_t, std::int64_t> out;
    for (const auto& [flight, site] : flights_) {
      if (!deleted_flights_.count(flight) && !deleted_sites_.count(site)) out[flight] = site;
    }
    return out;
  }

 private:
  std::mutex mu_;
  std::map<std::int64_t, std::int64_t> flights_;  // flight -> site
  std::set<std::int64_t> deleted_flights_, deleted_sites_;
};

class StressTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/digmap_stress_XXXXXX";
    dir_ = mkdtemp(tmpl);
    Start();
  }
  void TearDown() override {
    Stop();
    std::filesystem::remove_all(dir_);
  }

  // The whole server on the store of dir_ (as digmapd builds it), on loopback.
  void Start() {
    ServerConfig config;
    config.workers = 2;
    config.data_dir = dir_;
    services_ = std::make_unique<Services>(config, *OpenSqliteStore(dir_ + "/digmap.db"),
                                           RealClock());
    ASSERT_TRUE(services_->LoadModels(DIGMAP_DEFAULT_MODEL, DIGMAP_DEFAULT_SURFACE_MODEL).ok());
    ASSERT_TRUE(services_->Open(config).ok());
    grpc::ServerBuilder b;
    int port = 0;
    b.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    b.SetMaxReceiveMessageSize(64 << 20);
    for (grpc::Service* s : services_->All()) b.RegisterService(s);
    server_ = b.BuildAndStart();
    ASSERT_GT(port, 0);
    address_ = absl::StrCat("127.0.0.1:", port);
  }
  void Stop() {
    if (server_) server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(5));
    server_.reset();
    if (services_) services_->Stop();
    services_.reset();
  }
  std::shared_ptr<grpc::Channel> Channel() {
    return grpc::CreateChannel(address_, grpc::InsecureChannelCredentials());
  }
  static std::unique_ptr<grpc::ClientContext> Ctx(int seconds = 60) {
    return DeadlineContext(seconds);
  }

  std::string dir_;
  std::unique_ptr<Services> services_;
  std::unique_ptr<grpc::Server> server_;
  std::string address_;
};

using Code = grpc::StatusCode;

TEST_F(StressTest, ConcurrentUploadsDeletesImportsAndTrainings) {
  const char* env = std::getenv("DIGMAP_STRESS_SECONDS");
  const double seconds = env != nullptr ? std::atof(env) : 30.0;
  const Days& days = SimDays();
  const auto& truth = days.sim.site();
  Statuses statuses;
  Ledger ledger;
  std::mutex sites_mu;
  std::vector<std::int64_t> live;  // sites the clients work on
  std::atomic<int> next_name{0};

  auto create_site = [&](v1::SiteService::Stub& stub) {
    const auto req = SiteRequest(absl::StrCat("stress-", next_name++), truth.grid,
                                 truth.entrance.position, truth.entrance.yaw);
    v1::Site site;
    auto st = stub.CreateSite(Ctx().get(), req, &site);
    statuses.Record("CreateSite", st, {});
    if (st.ok()) {
      std::lock_guard lock(sites_mu);
      live.push_back(site.id());
    }
  };
  auto pick_site = [&](std::mt19937& rng) -> std::int64_t {
    std::lock_guard lock(sites_mu);
    if (live.empty()) return 0;
    return live[std::uniform_int_distribution<std::size_t>(0, live.size() - 1)(rng)];
  };
  auto flights_of = [&](v1::FlightService::Stub& stub, std::int64_t site) {
    v1::ListFlightsRequest req;
    req.set_site_id(site);
    v1::ListFlightsResponse resp;
    auto st = stub.ListFlights(Ctx().get(), req, &resp);
    statuses.Record("ListFlights", st, {Code::NOT_FOUND});
    return resp;
  };
  {
    auto stub = v1::SiteService::NewStub(Channel());
    for (int i = 0; i < kSites; ++i) create_site(*stub);
  }

  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(static_cast<int>(1000 * seconds));
  auto running = [&] { return std::chrono::steady_clock::now() < deadline; };
  std::vector<std::thread> clients;

  // Uploaders: a random day (with its orthophoto) to a random site.
  for (int u = 0; u < 3; ++u) {
    clients.emplace_back([&, u] {
      std::mt19937 rng(100 + u);
      auto channel = Channel();
      while (running()) {
        const std::int64_t site = pick_site(rng);
        if (site == 0) continue;
        const int k = std::uniform_int_distribution<int>(0, kDays - 1)(rng);
        v1::UploadFlightResponse resp;
        auto st = UploadGeoTiff(channel, site, days.tiffs[k], truth.dates[k], &resp, days.orthos[k]);
        statuses.Record("UploadFlight", st, {Code::NOT_FOUND});
        if (st.ok() && !resp.duplicate()) ledger.Stored(site, resp.flight().id());
      }
    });
  }
  // The deleter: a flight now and then, a site (replaced by a new one) more rarely.
  clients.emplace_back([&] {
    std::mt19937 rng(7);
    auto channel = Channel();
    auto sites = v1::SiteService::NewStub(channel);
    auto flights = v1::FlightService::NewStub(channel);
    while (running()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(150));
      const std::int64_t site = pick_site(rng);
      if (site == 0) continue;
      if (std::uniform_int_distribution<int>(0, 4)(rng) == 0) {
        v1::DeleteSiteRequest req;
        req.set_site_id(site);
        v1::DeleteSiteResponse resp;
        auto st = sites->DeleteSite(Ctx().get(), req, &resp);
        statuses.Record("DeleteSite", st, {Code::NOT_FOUND});
        if (st.ok()) {
          ledger.SiteDeleted(site);
          {
            std::lock_guard lock(sites_mu);
            live.erase(std::remove(live.begin(), live.end(), site), live.end());
          }
          create_site(*sites);
        }
        continue;
      }
      const auto listed = flights_of(*flights, site);
      if (listed.flights().empty()) continue;
      const auto& f = listed.flights(std::uniform_int_distribution<int>(
          0, listed.flights_size() - 1)(rng));
      v1::DeleteFlightRequest req;
      req.set_flight_id(f.id());
      v1::DeleteFlightResponse resp;
      auto st = flights->DeleteFlight(Ctx().get(), req, &resp);
      statuses.Record("DeleteFlight", st, {Code::NOT_FOUND});
      if (st.ok()) ledger.FlightDeleted(f.id());
    }
  });
  // The importer: the simulator's landmarks as a site's sparse map.
  clients.emplace_back([&] {
    std::mt19937 rng(8);
    std::vector<reloc::Landmark> landmarks;
    for (const auto& l : truth.landmarks) landmarks.push_back({l.category, l.position});
    const std::string map_file = reloc::ExportMapText(reloc::BuildNodeMap({}, landmarks)->map);
    auto stub = v1::RelocalizationService::NewStub(Channel());
    while (running()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      const std::int64_t site = pick_site(rng);
      if (site == 0) continue;
      v1::ImportSparseMapRequest req;
      req.set_site_id(site);
      req.set_map_file(map_file);
      v1::SparseMap resp;
      statuses.Record("ImportSparseMap", stub->ImportSparseMap(Ctx().get(), req, &resp),
                      {Code::NOT_FOUND});
    }
  });
  // The trainer: labels flights (detections with their own class, orthophotos with the
  // truth), then trains the site's classifier or its surface model.
  clients.emplace_back([&] {
    std::mt19937 rng(9);
    auto channel = Channel();
    auto flights = v1::FlightService::NewStub(channel);
    auto detections = v1::DetectionService::NewStub(channel);
    auto surface = v1::SurfaceService::NewStub(channel);
    while (running()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      const std::int64_t site = pick_site(rng);
      if (site == 0) continue;
      const auto listed = flights_of(*flights, site);
      for (const auto& f : listed.flights()) {
        v1::ListDetectionsRequest lreq;
        lreq.set_flight_id(f.id());
        v1::ListDetectionsResponse dets;
        auto st = detections->ListDetections(Ctx().get(), lreq, &dets);
        statuses.Record("ListDetections", st, {Code::NOT_FOUND});
        if (!st.ok() || dets.detections().empty()) continue;
        v1::LabelDetectionsRequest label;
        label.set_flight_id(f.id());
        for (const auto& d : dets.detections()) {
          auto* l = label.add_labels();
          l->set_detection_id(d.id());
          l->set_object_class(d.object_class());
        }
        v1::LabelDetectionsResponse labelled;
        statuses.Record("LabelDetections", detections->LabelDetections(Ctx().get(), label, &labelled),
                        {Code::NOT_FOUND});
        const int day = std::find(truth.dates.begin(), truth.dates.end(), f.capture_time()) -
                        truth.dates.begin();
        if (day >= 0 && day < kDays) {
          v1::LabelSurfaceRequest sreq;
          sreq.set_flight_id(f.id());
          sreq.set_raster(std::string(days.surfaces[day].begin(), days.surfaces[day].end()));
          v1::LabelSurfaceResponse sresp;
          statuses.Record("LabelSurface", surface->LabelSurface(Ctx().get(), sreq, &sresp),
                          {Code::NOT_FOUND});
        }
      }
      if (std::uniform_int_distribution<int>(0, 1)(rng) == 0) {
        v1::TrainClassifierRequest req;
        req.set_site_id(site);
        v1::ModelInfo info;
        // FAILED_PRECONDITION: fewer than 2 labelled flights; INVALID_ARGUMENT: they show
        // fewer than 2 classes; NOT_FOUND: the site or a flight went meanwhile.
        statuses.Record("TrainClassifier", detections->TrainClassifier(Ctx(300).get(), req, &info),
                        {Code::NOT_FOUND, Code::FAILED_PRECONDITION, Code::INVALID_ARGUMENT});
      } else {
        v1::TrainSurfaceClassifierRequest req;
        req.set_site_id(site);
        v1::SurfaceModelInfo info;
        statuses.Record("TrainSurfaceClassifier",
                        surface->TrainSurfaceClassifier(Ctx(300).get(), req, &info),
                        {Code::NOT_FOUND, Code::FAILED_PRECONDITION});
      }
    }
  });
  // A reader: the queries of vehicles and operators.
  clients.emplace_back([&] {
    std::mt19937 rng(10);
    auto channel = Channel();
    auto queries = v1::QueryService::NewStub(channel);
    auto maps = v1::SemanticMapService::NewStub(channel);
    auto reloc = v1::RelocalizationService::NewStub(channel);
    while (running()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      const std::int64_t site = pick_site(rng);
      if (site == 0) continue;
      v1::SuggestParkingRequest park;
      park.set_site_id(site);
      park.set_with_path(true);
      v1::SuggestParkingResponse park_resp;
      statuses.Record("SuggestParking", queries->SuggestParking(Ctx().get(), park, &park_resp),
                      {Code::NOT_FOUND, Code::FAILED_PRECONDITION});
      v1::GetSemanticMapRequest map;
      map.set_site_id(site);
      map.set_with_surface(true);
      v1::GetSemanticMapResponse map_resp;
      statuses.Record("GetSemanticMap", maps->GetSemanticMap(Ctx().get(), map, &map_resp),
                      {Code::NOT_FOUND, Code::FAILED_PRECONDITION});
      v1::GetSparseMapRequest sparse;
      sparse.set_site_id(site);
      v1::SparseMap sparse_resp;
      statuses.Record("GetSparseMap", reloc->GetSparseMap(Ctx().get(), sparse, &sparse_resp),
                      {Code::NOT_FOUND});
    }
  });
  for (auto& c : clients) c.join();
  statuses.Report();
  EXPECT_GT(statuses.Count("UploadFlight", Code::OK), 3);

  // Every acknowledged write is present, also after a restart.
  auto check = [&](const char* when) {
    auto flights = v1::FlightService::NewStub(Channel());
    const auto expected = ledger.Expected();
    for (const auto& [flight, site] : expected) {
      v1::GetFlightRequest req;
      req.set_flight_id(flight);
      v1::Flight got;
      auto st = flights->GetFlight(Ctx().get(), req, &got);
      EXPECT_TRUE(st.ok()) << when << ": acknowledged flight " << flight << " of site " << site
                           << ": " << st.error_message();
      EXPECT_EQ(got.site_id(), site) << when;
    }
    std::printf("stress: %s: %zu acknowledged flights present\n", when, expected.size());
  };
  check("after the load");
  Stop();
  Start();
  check("after a restart");
}

}  // namespace
}  // namespace digmap::server
