// FlightService's upload protocol through a real gRPC channel to an in-process server.
// The processor here is a test double (it makes layers from the bytes) so this test covers
// the protocol, idempotency, limits and atomicity; the end-to-end tests run the real one.
#include "server/flight_service.h"

#include <filesystem>
#include <thread>

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "server/store/sqlite_store.h"

namespace digmap::server {
namespace {

class BytesProcessor final : public FlightProcessor {
 public:
  absl::StatusOr<FlightData> Process(const SiteSnapshot& site, const UploadedFlight& flight,
                                     const CancelToken& cancel, const ProgressFn& progress) override {
    if (flight.bytes.size() >= 3 && flight.bytes[0] == 'B' && flight.bytes[1] == 'A' &&
        flight.bytes[2] == 'D') {
      return absl::InvalidArgumentError("not a GeoTIFF: bad magic");
    }
    progress(3, 0.5, "ground");
    if (auto st = cancel.Check(); !st.ok()) return st;
    FlightData d;
    d.record = {0, site.site.id, flight.capture_time, flight.content_hash, flight.format,
                FlightState::kReady, 0, 0, ""};
    d.layers = LayeredRaster(site.site.grid);
    Layer& e = d.layers.Add("elevation");
    for (std::size_t i = 0; i < static_cast<std::size_t>(e.size()); ++i) {
      e.data()[i] = flight.bytes[i % flight.bytes.size()];
    }
    d.layers.Add(flight_layers::kGround, 0.0f);
    for (std::size_t i = 0; i < flight.bytes.size() / 1000; ++i) {
      Detection det;
      det.id = static_cast<std::int64_t>(i + 1);
      det.footprint.cells = {{1, static_cast<int>(i)}};
      d.detections.push_back(det);
    }
    return d;
  }
};

class FlightServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/digmap_flight_svc_XXXXXX";
    dir_ = mkdtemp(tmpl);
    store_ = *OpenSqliteStore(dir_ + "/digmap.db");
    SiteRecord site;
    site.name = "s";
    site.grid = {"EPSG:6691", 381000.0, 3951000.0, 0.25, 64, 96};
    site_ = *store_->CreateSite(site);
    ASSERT_TRUE(registry_.LoadAll(*store_).ok());
    ASSERT_TRUE(models_.LoadAll(*store_, registry_).ok());
    service_ = std::make_unique<FlightService>(*store_, registry_, models_, processor_, queue_,
                                               hub_, FlightLimits{1 << 20});
    grpc::ServerBuilder b;
    int port = 0;
    b.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    b.RegisterService(service_.get());
    server_ = b.BuildAndStart();
    channel_ = grpc::CreateChannel("127.0.0.1:" + std::to_string(port),
                                   grpc::InsecureChannelCredentials());
    stub_ = v1::FlightService::NewStub(channel_);
  }
  void TearDown() override {
    server_->Shutdown(std::chrono::system_clock::now());
    queue_.Stop();
    std::filesystem::remove_all(dir_);
  }

  // Sends a header claiming `claimed` bytes (default: the real size) and `bytes` in chunks.
  grpc::Status Upload(const std::string& bytes, v1::UploadFlightResponse* resp,
                      std::int64_t claimed = -1, std::int64_t site_id = -1, bool header = true) {
    grpc::ClientContext ctx;
    auto writer = stub_->UploadFlight(&ctx, resp);
    v1::UploadFlightRequest msg;
    if (header) {
      auto* h = msg.mutable_header();
      h->set_site_id(site_id < 0 ? site_.id : site_id);
      h->set_capture_time("2026-04-01T10:00:00Z");
      h->set_format(v1::FLIGHT_FORMAT_GEOTIFF);
      h->set_total_bytes(claimed < 0 ? static_cast<std::int64_t>(bytes.size()) : claimed);
      writer->Write(msg);
    }
    for (std::size_t off = 0; off < bytes.size(); off += 1000) {
      msg.set_chunk(bytes.substr(off, 1000));
      if (!writer->Write(msg)) break;
    }
    writer->WritesDone();
    return writer->Finish();
  }

  std::size_t NumFlights() { return store_->ListFlights(site_.id).value().size(); }

  std::string dir_;
  std::unique_ptr<Store> store_;
  SiteRecord site_;
  SiteRegistry registry_;
  SiteModels models_;
  BytesProcessor processor_;
  IngestQueue queue_{2};
  ProgressHub hub_;
  std::unique_ptr<FlightService> service_;
  std::unique_ptr<grpc::Server> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::FlightService::Stub> stub_;
};

TEST_F(FlightServiceTest, UploadStoresAndPublishes) {
  const std::string bytes(5500, 'x');
  v1::UploadFlightResponse resp;
  auto st = Upload(bytes, &resp);
  ASSERT_TRUE(st.ok()) << st.error_message();
  EXPECT_FALSE(resp.duplicate());
  EXPECT_EQ(resp.flight().num_detections(), 5);
  EXPECT_EQ(resp.flight().content_hash().size(), 64u);
  EXPECT_EQ(registry_.Get(site_.id)->flights.size(), 1u);
  ASSERT_NE(registry_.Get(site_.id)->latest, nullptr);
  EXPECT_EQ(registry_.Get(site_.id)->latest->flight_id, resp.flight().id());
  ASSERT_NE(registry_.Get(site_.id)->semantic, nullptr);
  EXPECT_EQ(registry_.Get(site_.id)->semantic->num_days, 1);
  auto layers = store_->LoadLayers(resp.flight().id());
  ASSERT_TRUE(layers.ok());
  EXPECT_FLOAT_EQ(layers->at("elevation").at(0, 0), 'x');

  grpc::ClientContext ctx;
  v1::ListFlightsRequest list_req;
  list_req.set_site_id(site_.id);
  v1::ListFlightsResponse list;
  ASSERT_TRUE(stub_->ListFlights(&ctx, list_req, &list).ok());
  ASSERT_EQ(list.flights_size(), 1);
  EXPECT_EQ(list.flights(0).capture_time(), "2026-04-01T10:00:00Z");
}

TEST_F(FlightServiceTest, RepeatedUploadIsIdempotent) {
  const std::string bytes(3000, 'y');
  v1::UploadFlightResponse a, b;
  ASSERT_TRUE(Upload(bytes, &a).ok());
  ASSERT_TRUE(Upload(bytes, &b).ok());
  EXPECT_TRUE(b.duplicate());
  EXPECT_EQ(a.flight().id(), b.flight().id());
  EXPECT_EQ(NumFlights(), 1u);
}

TEST_F(FlightServiceTest, ConcurrentUploadsOfTheSameBytesStoreOneFlight) {
  const std::string bytes(4000, 'z');
  std::vector<std::thread> threads;
  std::vector<v1::UploadFlightResponse> resps(4);
  std::vector<grpc::Status> sts(4);
  for (int i = 0; i < 4; ++i) threads.emplace_back([&, i] { sts[i] = Upload(bytes, &resps[i]); });
  for (auto& t : threads) t.join();
  for (int i = 0; i < 4; ++i) {
    EXPECT_TRUE(sts[i].ok()) << sts[i].error_message();
    EXPECT_EQ(resps[i].flight().id(), resps[0].flight().id());
  }
  EXPECT_EQ(NumFlights(), 1u);
}

TEST_F(FlightServiceTest, BadUploadsGetPreciseCodesAndStoreNothing) {
  v1::UploadFlightResponse resp;
  EXPECT_EQ(Upload("abc", &resp, -1, -1, /*header=*/false).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(Upload("abc", &resp, -1, 999).error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(Upload(std::string(100, 'a'), &resp, 200).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);  // truncated
  EXPECT_EQ(Upload(std::string(300, 'a'), &resp, 200).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);  // more than announced
  EXPECT_EQ(Upload("abc", &resp, 2 << 20).error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  auto st = Upload("BAD file", &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("bad magic"), std::string::npos);
  EXPECT_EQ(NumFlights(), 0u);
}

TEST_F(FlightServiceTest, DeleteFlightRefreshesSnapshot) {
  v1::UploadFlightResponse resp;
  ASSERT_TRUE(Upload(std::string(2000, 'q'), &resp).ok());
  grpc::ClientContext ctx;
  v1::DeleteFlightRequest del;
  del.set_flight_id(resp.flight().id());
  v1::DeleteFlightResponse out;
  ASSERT_TRUE(stub_->DeleteFlight(&ctx, del, &out).ok());
  EXPECT_TRUE(registry_.Get(site_.id)->flights.empty());
  EXPECT_EQ(registry_.Get(site_.id)->latest, nullptr);
  // The day left the fusion too (it was fused under a provisional id before its commit).
  EXPECT_EQ(registry_.Get(site_.id)->semantic, nullptr);
  grpc::ClientContext ctx2;
  EXPECT_EQ(stub_->DeleteFlight(&ctx2, del, &out).error_code(), grpc::StatusCode::NOT_FOUND);
}

// Fusion runs alongside the commit under provisional day ids; deleting one of two flights
// takes exactly its day out, and a restart (day ids = flight ids) rebuilds the same days.
TEST_F(FlightServiceTest, DeleteOneOfTwoFusedFlights) {
  v1::UploadFlightResponse first, second;
  ASSERT_TRUE(Upload(std::string(3000, 'a'), &first).ok());
  ASSERT_TRUE(Upload(std::string(4000, 'b'), &second).ok());
  ASSERT_NE(registry_.Get(site_.id)->semantic, nullptr);
  EXPECT_EQ(registry_.Get(site_.id)->semantic->num_days, 2);
  EXPECT_EQ(registry_.Get(site_.id)->latest->flight_id, second.flight().id());
  grpc::ClientContext ctx;
  v1::DeleteFlightRequest del;
  del.set_flight_id(first.flight().id());
  v1::DeleteFlightResponse out;
  ASSERT_TRUE(stub_->DeleteFlight(&ctx, del, &out).ok());
  ASSERT_NE(registry_.Get(site_.id)->semantic, nullptr);
  EXPECT_EQ(registry_.Get(site_.id)->semantic->num_days, 1);
  EXPECT_EQ(registry_.Get(site_.id)->latest->flight_id, second.flight().id());

  SiteRegistry registry;
  SiteModels models;
  ASSERT_TRUE(registry.LoadAll(*store_).ok());
  ASSERT_TRUE(models.LoadAll(*store_, registry).ok());
  ASSERT_NE(registry.Get(site_.id)->semantic, nullptr);
  EXPECT_EQ(registry.Get(site_.id)->semantic->num_days, 1);
  EXPECT_EQ(registry.Get(site_.id)->latest->flight_id, second.flight().id());
}

TEST_F(FlightServiceTest, WatchUploadsSeesStagesOfAnUpload) {
  grpc::ClientContext watch_ctx;
  v1::WatchUploadsRequest req;
  req.set_site_id(site_.id);
  auto reader = stub_->WatchUploads(&watch_ctx, req);
  // Give the watcher time to subscribe, then upload.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  v1::UploadFlightResponse resp;
  ASSERT_TRUE(Upload(std::string(2000, 'w'), &resp).ok());
  std::vector<v1::Stage> stages;
  v1::UploadProgress p;
  while (reader->Read(&p)) {
    stages.push_back(p.stage());
    if (p.stage() == v1::STAGE_DONE) break;
  }
  watch_ctx.TryCancel();
  ASSERT_FALSE(stages.empty());
  EXPECT_EQ(stages.back(), v1::STAGE_DONE);
  EXPECT_NE(std::find(stages.begin(), stages.end(), v1::STAGE_GROUND), stages.end());
  EXPECT_NE(std::find(stages.begin(), stages.end(), v1::STAGE_STORING), stages.end());
}

}  // namespace
}  // namespace digmap::server
