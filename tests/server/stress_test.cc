// The whole server under concurrent load for a bounded time: uploads (the real pipeline on
// small simulated days), deletes of flights and sites, sparse-map imports, labels and
// trainings of both models, and queries, on several sites at once, on a SQLite file store.
// Built three times: plain and with AddressSanitizer the clients go through a real gRPC
// channel to the in-process services; with ThreadSanitizer they call the SiteState the
// services call (Debian's gRPC is not built with TSan, so TSan would flag every message
// handed between its threads; the services are conversions over these same calls).
//
// Checks: no crash, no sanitizer report (a report fails the process), every write that was
// acknowledged is present afterwards (also after a restart), and every call's status is one
// its situation explains (never ALREADY_EXISTS for an upload of new bytes, never INTERNAL,
// UNKNOWN or DATA_LOSS).
// Environment: DIGMAP_STRESS_SECONDS (default 30). The load runs that long, and on (up to
// twice as long) until kMinUploads uploads were answered OK: a slow build (TSan on a busy
// machine runs perception ~10x slower) still puts writes under the deletes and trainings.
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
#include "core/plan/astar.h"
#include "core/reloc/map_file.h"
#include "core/reloc/semantic_map.h"
#include "core/sim/site_simulator.h"
#include "core/sitemap/site_queries.h"
#include "core/sitemap/surface_labels.h"
#include "digmap/v1/detection.grpc.pb.h"
#include "digmap/v1/flight.grpc.pb.h"
#include "digmap/v1/query.grpc.pb.h"
#include "digmap/v1/reloc.grpc.pb.h"
#include "digmap/v1/semantic_map.grpc.pb.h"
#include "digmap/v1/site.grpc.pb.h"
#include "digmap/v1/surface.grpc.pb.h"
#include "server/convert.h"
#include "server/services.h"
#include "server/status_util.h"
#include "server/store/sqlite_store.h"
#include "server/sync.h"
#include "tests/server/daemon_process.h"

namespace digmap::server {
namespace {

constexpr int kDays = 4;
constexpr int kSites = 3;  // live sites kept
constexpr int kMinUploads = 4;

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


using Code = grpc::StatusCode;

struct FlightInfo {
  std::int64_t id = 0;
  std::string capture_time;
};

// One client's way into the server: every operation of the load, answering its status.
class Client {
 public:
  virtual ~Client() = default;
  virtual grpc::Status CreateSite(const std::string& name, std::int64_t* site) = 0;
  virtual grpc::Status DeleteSite(std::int64_t site) = 0;
  // Day `day` of the simulation with its orthophoto.
  virtual grpc::Status Upload(std::int64_t site, int day, std::int64_t* flight,
                              bool* duplicate) = 0;
  virtual grpc::Status ListFlights(std::int64_t site, std::vector<FlightInfo>* flights) = 0;
  virtual grpc::Status DeleteFlight(std::int64_t flight) = 0;
  virtual grpc::Status GetFlight(std::int64_t flight, std::int64_t* site) = 0;
  virtual grpc::Status ImportMap(std::int64_t site, const std::string& map_text) = 0;
  // Every detection of the flight labelled with its own class.
  virtual grpc::Status LabelDetections(std::int64_t flight) = 0;
  virtual grpc::Status LabelSurface(std::int64_t flight, const std::vector<std::uint8_t>& raster) = 0;
  virtual grpc::Status TrainClassifier(std::int64_t site) = 0;
  virtual grpc::Status TrainSurface(std::int64_t site) = 0;
  // What a vehicle reads: parking with a path, the semantic map.
  virtual grpc::Status Park(std::int64_t site) = 0;
  virtual grpc::Status SemanticMap(std::int64_t site) = 0;
};

// Through a gRPC channel to the services.
class GrpcClient final : public Client {
 public:
  GrpcClient(std::shared_ptr<grpc::Channel> channel, const Days& days)
      : channel_(std::move(channel)), days_(days) {}

  grpc::Status CreateSite(const std::string& name, std::int64_t* id) override {
    const auto& t = days_.sim.site();
    v1::Site site;
    auto st = v1::SiteService::NewStub(channel_)->CreateSite(
        DeadlineContext().get(), SiteRequest(name, t.grid, t.entrance.position, t.entrance.yaw),
        &site);
    *id = site.id();
    return st;
  }
  grpc::Status DeleteSite(std::int64_t site) override {
    v1::DeleteSiteRequest req;
    req.set_site_id(site);
    v1::DeleteSiteResponse resp;
    return v1::SiteService::NewStub(channel_)->DeleteSite(DeadlineContext().get(), req, &resp);
  }
  grpc::Status Upload(std::int64_t site, int day, std::int64_t* flight, bool* duplicate) override {
    v1::UploadFlightResponse resp;
    auto st = UploadGeoTiff(channel_, site, days_.tiffs[day], days_.sim.site().dates[day], &resp,
                            days_.orthos[day]);
    *flight = resp.flight().id();
    *duplicate = resp.duplicate();
    return st;
  }
  grpc::Status ListFlights(std::int64_t site, std::vector<FlightInfo>* flights) override {
    v1::ListFlightsRequest req;
    req.set_site_id(site);
    v1::ListFlightsResponse resp;
    auto st = v1::FlightService::NewStub(channel_)->ListFlights(DeadlineContext().get(), req, &resp);
    for (const auto& f : resp.flights()) flights->push_back({f.id(), f.capture_time()});
    return st;
  }
  grpc::Status DeleteFlight(std::int64_t flight) override {
    v1::DeleteFlightRequest req;
    req.set_flight_id(flight);
    v1::DeleteFlightResponse resp;
    return v1::FlightService::NewStub(channel_)->DeleteFlight(DeadlineContext().get(), req, &resp);
  }
  grpc::Status GetFlight(std::int64_t flight, std::int64_t* site) override {
    v1::GetFlightRequest req;
    req.set_flight_id(flight);
    v1::Flight got;
    auto st = v1::FlightService::NewStub(channel_)->GetFlight(DeadlineContext().get(), req, &got);
    *site = got.site_id();
    return st;
  }
  grpc::Status ImportMap(std::int64_t site, const std::string& map_text) override {
    v1::ImportSparseMapRequest req;
    req.set_site_id(site);
    req.set_map_file(map_text);
    v1::SparseMap resp;
    return v1::RelocalizationService::NewStub(channel_)->ImportSparseMap(DeadlineContext().get(),
                                                                         req, &resp);
  }
  grpc::Status LabelDetections(std::int64_t flight) override {
    auto stub = v1::DetectionService::NewStub(channel_);
    v1::ListDetectionsRequest list;
    list.set_flight_id(flight);
    v1::ListDetectionsResponse dets;
    auto st = stub->ListDetections(DeadlineContext().get(), list, &dets);
    if (!st.ok() || dets.detections().empty()) return st;
    v1::LabelDetectionsRequest label;
    label.set_flight_id(flight);
    for (const auto& d : dets.detections()) {
      auto* l = label.add_labels();
      l->set_detection_id(d.id());
      l->set_object_class(d.object_class());
    }
    v1::LabelDetectionsResponse labelled;
    return stub->LabelDetections(DeadlineContext().get(), label, &labelled);
  }
  grpc::Status LabelSurface(std::int64_t flight, const std::vector<std::uint8_t>& raster) override {
    v1::LabelSurfaceRequest req;
    req.set_flight_id(flight);
    req.set_raster(std::string(raster.begin(), raster.end()));
    v1::LabelSurfaceResponse resp;
    return v1::SurfaceService::NewStub(channel_)->LabelSurface(DeadlineContext().get(), req, &resp);
  }
  grpc::Status TrainClassifier(std::int64_t site) override {
    v1::TrainClassifierRequest req;
    req.set_site_id(site);
    v1::ModelInfo info;
    return v1::DetectionService::NewStub(channel_)->TrainClassifier(DeadlineContext(300).get(), req,
                                                                    &info);
  }
  grpc::Status TrainSurface(std::int64_t site) override {
    v1::TrainSurfaceClassifierRequest req;
    req.set_site_id(site);
    v1::SurfaceModelInfo info;
    return v1::SurfaceService::NewStub(channel_)->TrainSurfaceClassifier(DeadlineContext(300).get(),
                                                                         req, &info);
  }
  grpc::Status Park(std::int64_t site) override {
    v1::SuggestParkingRequest req;
    req.set_site_id(site);
    req.set_with_path(true);
    v1::SuggestParkingResponse resp;
    return v1::QueryService::NewStub(channel_)->SuggestParking(DeadlineContext().get(), req, &resp);
  }
  grpc::Status SemanticMap(std::int64_t site) override {
    v1::GetSemanticMapRequest req;
    req.set_site_id(site);
    req.set_with_surface(true);
    v1::GetSemanticMapResponse resp;
    return v1::SemanticMapService::NewStub(channel_)->GetSemanticMap(DeadlineContext().get(), req,
                                                                     &resp);
  }

 private:
  std::shared_ptr<grpc::Channel> channel_;
  const Days& days_;
};

// Straight into the SiteState the services call (each method what its service does, less
// the conversions).
class StateClient final : public Client {
 public:
  StateClient(SiteState& state, const Days& days) : state_(state), days_(days) {}

  grpc::Status CreateSite(const std::string& name, std::int64_t* id) override {
    const auto& t = days_.sim.site();
    SiteRecord site;
    site.name = name;
    site.grid = t.grid;
    site.entrance = t.entrance.position;
    site.entrance_yaw = t.entrance.yaw;
    site.vehicles = DefaultVehicleProfiles();
    auto snap = state_.CreateSite(std::move(site));
    if (snap.ok()) *id = (*snap)->site.id;
    return ToGrpc(snap.status());
  }
  grpc::Status DeleteSite(std::int64_t site) override { return ToGrpc(state_.DeleteSite(site)); }
  grpc::Status Upload(std::int64_t site, int day, std::int64_t* flight, bool* duplicate) override {
    UploadedFlight upload;
    upload.capture_time = days_.sim.site().dates[day];
    upload.content_hash = absl::StrCat("day-", day);  // the bytes are the day's
    upload.bytes.assign(days_.tiffs[day].begin(), days_.tiffs[day].end());
    upload.ortho.assign(days_.orthos[day].begin(), days_.orthos[day].end());
    auto added = state_.AddFlight(site, std::move(upload), {},
                                  [](int, double, const std::string&, std::int64_t) {});
    if (added.ok()) {
      *flight = added->flight.id;
      *duplicate = added->duplicate;
    }
    return ToGrpc(added.status());
  }
  grpc::Status ListFlights(std::int64_t site, std::vector<FlightInfo>* flights) override {
    auto snap = state_.Get(site);
    if (snap.ok()) {
      for (const auto& f : (*snap)->flights) flights->push_back({f.id, f.capture_time});
    }
    return ToGrpc(snap.status());
  }
  grpc::Status DeleteFlight(std::int64_t flight) override {
    return ToGrpc(state_.DeleteFlight(flight));
  }
  grpc::Status GetFlight(std::int64_t flight, std::int64_t* site) override {
    auto got = state_.GetFlight(flight);
    if (got.ok()) *site = got->site_id;
    return ToGrpc(got.status());
  }
  grpc::Status ImportMap(std::int64_t site, const std::string& map_text) override {
    return ToGrpc(state_.ImportSparseMap(site, map_text).status());
  }
  grpc::Status LabelDetections(std::int64_t flight) override {
    auto found = state_.Detections(flight);
    if (!found.ok() || found->detections.empty()) return ToGrpc(found.status());
    std::vector<std::pair<std::int64_t, ObjectClass>> labels;
    for (const auto& d : found->detections) labels.emplace_back(d.id, d.object_class);
    return ToGrpc(state_.LabelDetections(flight, labels));
  }
  grpc::Status LabelSurface(std::int64_t flight, const std::vector<std::uint8_t>& raster) override {
    auto labels = sitemap::RasterizeSurfaceLabels(
        days_.sim.site().grid, {},
        std::string_view(reinterpret_cast<const char*>(raster.data()), raster.size()));
    if (!labels.ok()) return ToGrpc(labels.status());
    return ToGrpc(state_.LabelSurface(flight, &labels->labels));
  }
  grpc::Status TrainClassifier(std::int64_t site) override {
    return ToGrpc(state_.TrainClassifier(site, {}, {}).status());
  }
  grpc::Status TrainSurface(std::int64_t site) override {
    return ToGrpc(state_.TrainSurfaceModel(site, {}).status());
  }
  grpc::Status Park(std::int64_t site) override {
    auto snap = state_.Get(site);
    if (!snap.ok()) return ToGrpc(snap.status());
    if (!(*snap)->latest || !(*snap)->semantic) {
      return ToGrpc(absl::FailedPreconditionError("no processed flight yet"));
    }
    const sitemap::SiteView view{&(*snap)->site.grid, (*snap)->site.entrance,
                                 (*snap)->latest.get(), (*snap)->semantic.get()};
    auto costmap = sitemap::BuildSiteCostmap(view, plan::CostmapParams{});
    if (!costmap.ok()) return ToGrpc(costmap.status());
    sitemap::ParkingQuery query;
    query.with_path = true;
    plan::PlannerWorkspace ws;
    return ToGrpc(sitemap::SuggestParking(view, *costmap, query, ws).status());
  }
  grpc::Status SemanticMap(std::int64_t site) override {
    return ToGrpc(state_.SemanticMap(site, {}, {}).status());
  }

 private:
  SiteState& state_;
  const Days& days_;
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
  // A client of its own (its own channel for gRPC).
  std::unique_ptr<Client> NewClient() {
#ifdef DIGMAP_TSAN
    return std::make_unique<StateClient>(*services_->state, SimDays());
#else
    return std::make_unique<GrpcClient>(
        grpc::CreateChannel(address_, grpc::InsecureChannelCredentials()), SimDays());
#endif
  }

  std::string dir_;
  std::unique_ptr<Services> services_;
  std::unique_ptr<grpc::Server> server_;
  std::string address_;
};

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

  auto create_site = [&](Client& client) {
    std::int64_t id = 0;
    auto st = client.CreateSite(absl::StrCat("stress-", next_name++), &id);
    statuses.Record("CreateSite", st, {});
    if (st.ok()) {
      std::lock_guard lock(sites_mu);
      live.push_back(id);
    }
  };
  auto pick_site = [&](std::mt19937& rng) -> std::int64_t {
    std::lock_guard lock(sites_mu);
    if (live.empty()) return 0;
    return live[std::uniform_int_distribution<std::size_t>(0, live.size() - 1)(rng)];
  };
  auto flights_of = [&](Client& client, std::int64_t site) {
    std::vector<FlightInfo> flights;
    statuses.Record("ListFlights", client.ListFlights(site, &flights), {Code::NOT_FOUND});
    return flights;
  };
  for (int i = 0; i < kSites; ++i) create_site(*NewClient());

  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(static_cast<int>(1000 * seconds));
  const auto hard_deadline =
      deadline + std::chrono::milliseconds(static_cast<int>(1000 * seconds));
  std::atomic<int> uploaded{0};  // answered OK
  auto running = [&] {
    const auto now = std::chrono::steady_clock::now();
    return now < deadline || (uploaded < kMinUploads && now < hard_deadline);
  };
  std::vector<std::thread> threads;

  // Uploaders: a random day (with its orthophoto) to a random site.
  for (int u = 0; u < 3; ++u) {
    threads.emplace_back([&, u, client = NewClient()] {
      std::mt19937 rng(100 + u);
      while (running()) {
        const std::int64_t site = pick_site(rng);
        if (site == 0) continue;
        std::int64_t flight = 0;
        bool duplicate = false;
        auto st = client->Upload(site, std::uniform_int_distribution<int>(0, kDays - 1)(rng),
                                 &flight, &duplicate);
        statuses.Record("UploadFlight", st, {Code::NOT_FOUND});
        if (st.ok()) ++uploaded;
        if (st.ok() && !duplicate) ledger.Stored(site, flight);
      }
    });
  }
  // The deleter: a flight now and then, a site (replaced by a new one) more rarely.
  threads.emplace_back([&, client = NewClient()] {
    std::mt19937 rng(7);
    while (running()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(150));
      const std::int64_t site = pick_site(rng);
      if (site == 0) continue;
      if (std::uniform_int_distribution<int>(0, 4)(rng) == 0) {
        auto st = client->DeleteSite(site);
        statuses.Record("DeleteSite", st, {Code::NOT_FOUND});
        if (st.ok()) {
          ledger.SiteDeleted(site);
          {
            std::lock_guard lock(sites_mu);
            live.erase(std::remove(live.begin(), live.end(), site), live.end());
          }
          create_site(*client);
        }
        continue;
      }
      const auto flights = flights_of(*client, site);
      if (flights.empty()) continue;
      const FlightInfo& f =
          flights[std::uniform_int_distribution<std::size_t>(0, flights.size() - 1)(rng)];
      auto st = client->DeleteFlight(f.id);
      statuses.Record("DeleteFlight", st, {Code::NOT_FOUND});
      if (st.ok()) ledger.FlightDeleted(f.id);
    }
  });
  // The importer: the simulator's landmarks as a site's sparse map.
  threads.emplace_back([&, client = NewClient()] {
    std::mt19937 rng(8);
    std::vector<reloc::Landmark> landmarks;
    for (const auto& l : truth.landmarks) landmarks.push_back({l.category, l.position});
    const std::string map_file = reloc::ExportMapText(reloc::BuildNodeMap({}, landmarks)->map);
    while (running()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      const std::int64_t site = pick_site(rng);
      if (site == 0) continue;
      statuses.Record("ImportSparseMap", client->ImportMap(site, map_file), {Code::NOT_FOUND});
    }
  });
  // The trainer: labels flights (detections with their own class, orthophotos with the
  // truth), then trains the site's classifier or its surface model.
  threads.emplace_back([&, client = NewClient()] {
    std::mt19937 rng(9);
    while (running()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      const std::int64_t site = pick_site(rng);
      if (site == 0) continue;
      for (const FlightInfo& f : flights_of(*client, site)) {
        statuses.Record("LabelDetections", client->LabelDetections(f.id), {Code::NOT_FOUND});
        const auto day = std::find(truth.dates.begin(), truth.dates.end(), f.capture_time) -
                         truth.dates.begin();
        if (day >= 0 && day < kDays) {
          statuses.Record("LabelSurface", client->LabelSurface(f.id, days.surfaces[day]),
                          {Code::NOT_FOUND});
        }
      }
      if (std::uniform_int_distribution<int>(0, 1)(rng) == 0) {
        // FAILED_PRECONDITION: fewer than 2 labelled flights; INVALID_ARGUMENT: they show
        // fewer than 2 classes; NOT_FOUND: the site or a flight went meanwhile.
        statuses.Record("TrainClassifier", client->TrainClassifier(site),
                        {Code::NOT_FOUND, Code::FAILED_PRECONDITION, Code::INVALID_ARGUMENT});
      } else {
        statuses.Record("TrainSurfaceClassifier", client->TrainSurface(site),
                        {Code::NOT_FOUND, Code::FAILED_PRECONDITION});
      }
    }
  });
  // A reader: the queries of vehicles and operators.
  threads.emplace_back([&, client = NewClient()] {
    std::mt19937 rng(10);
    while (running()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      const std::int64_t site = pick_site(rng);
      if (site == 0) continue;
      statuses.Record("SuggestParking", client->Park(site),
                      {Code::NOT_FOUND, Code::FAILED_PRECONDITION});
      statuses.Record("GetSemanticMap", client->SemanticMap(site),
                      {Code::NOT_FOUND, Code::FAILED_PRECONDITION});
    }
  });
  for (auto& t : threads) t.join();
  statuses.Report();
  std::printf("stress: load ran %.1f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - deadline).count() +
                  seconds);
  EXPECT_GE(statuses.Count("UploadFlight", Code::OK), kMinUploads);

  // Every acknowledged write is present, also after a restart.
  auto check = [&](const char* when) {
    auto client = NewClient();
    const auto expected = ledger.Expected();
    for (const auto& [flight, site] : expected) {
      std::int64_t got_site = 0;
      auto st = client->GetFlight(flight, &got_site);
      EXPECT_TRUE(st.ok()) << when << ": acknowledged flight " << flight << " of site " << site
                           << ": " << st.error_message();
      EXPECT_EQ(got_site, site) << when;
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
