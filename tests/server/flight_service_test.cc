// FlightService's upload protocol through a real gRPC channel to an in-process server on a
// SiteState over an in-memory store. The processor is a test double (it makes layers from
// the bytes) so this test covers the protocol, idempotency, limits, cancellation and
// atomicity; the end-to-end tests run the real one.
#include "server/flight_service.h"

#include <filesystem>
#include <thread>

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "tests/server/test_sites.h"

namespace digmap::server {
namespace {

class FlightServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    site_ = (*sites_.state->CreateSite(testing::SmallSite("s")))->site;
    service_ = std::make_unique<FlightService>(*sites_.state, hub_, calls_, FlightLimits{1 << 20});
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
    sites_.processor.Release();
    server_->Shutdown(std::chrono::system_clock::now());
  }

  // Sends a header claiming `claimed` bytes (default: the real size) and `bytes` in chunks.
  grpc::Status Upload(const std::string& bytes, v1::UploadFlightResponse* resp,
                      std::int64_t claimed = -1, std::int64_t site_id = -1, bool header = true,
                      grpc::ClientContext* context = nullptr) {
    grpc::ClientContext own;
    grpc::ClientContext& ctx = context != nullptr ? *context : own;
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

  std::size_t NumFlights() { return sites_.store->ListFlights(site_.id).value().size(); }
  std::shared_ptr<const SiteSnapshot> Snapshot() { return sites_.state->Get(site_.id).value(); }

  testing::TestSites sites_;
  SiteRecord site_;
  ProgressHub hub_;
  ManualClock clock_;  // the time the calls' deadlines are measured against
  CallWatcher calls_{clock_, std::chrono::milliseconds(20)};
  std::unique_ptr<FlightService> service_;
  std::unique_ptr<grpc::Server> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::FlightService::Stub> stub_;
};

// A client that stops sending mid-upload: after the idle timeout (60 s by the watcher's
// clock) the server cancels the call and frees its bytes; nothing is stored.
TEST_F(FlightServiceTest, AStalledUploadIsCancelledAfterTheIdleTimeout) {
  grpc::ClientContext ctx;
  v1::UploadFlightResponse resp;
  auto writer = stub_->UploadFlight(&ctx, &resp);
  v1::UploadFlightRequest msg;
  auto* h = msg.mutable_header();
  h->set_site_id(site_.id);
  h->set_capture_time("2026-04-01T10:00:00Z");
  h->set_format(v1::FLIGHT_FORMAT_GEOTIFF);
  h->set_total_bytes(10000);
  ASSERT_TRUE(writer->Write(msg));
  msg.set_chunk(std::string(1000, 'x'));
  ASSERT_TRUE(writer->Write(msg));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  clock_.Advance(std::chrono::seconds(30));  // not yet idle for 60 s
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  msg.set_chunk(std::string(1000, 'y'));
  ASSERT_TRUE(writer->Write(msg)) << "30 s of silence is within the timeout";
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  clock_.Advance(std::chrono::seconds(61));  // then silent past it
  const auto t0 = std::chrono::steady_clock::now();
  const grpc::Status st = writer->Finish();  // no WritesDone: the client stalls
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_FALSE(st.ok());
  EXPECT_TRUE(st.error_code() == grpc::StatusCode::CANCELLED ||
              st.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED)
      << st.error_code() << " " << st.error_message();
  EXPECT_LT(waited, 5.0);
  EXPECT_EQ(NumFlights(), 0u);
}

TEST_F(FlightServiceTest, UploadStoresAndPublishes) {
  const std::string bytes(5500, 'x');
  v1::UploadFlightResponse resp;
  auto st = Upload(bytes, &resp);
  ASSERT_TRUE(st.ok()) << st.error_message();
  EXPECT_FALSE(resp.duplicate());
  EXPECT_EQ(resp.flight().num_detections(), 5);
  EXPECT_EQ(resp.flight().content_hash().size(), 64u);
  EXPECT_EQ(Snapshot()->flights.size(), 1u);
  ASSERT_NE(Snapshot()->latest, nullptr);
  EXPECT_EQ(Snapshot()->latest->flight_id, resp.flight().id());
  ASSERT_NE(Snapshot()->semantic, nullptr);
  EXPECT_EQ(Snapshot()->semantic->num_days, 1);
  auto layers = sites_.store->LoadLayers(resp.flight().id());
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
  EXPECT_TRUE(Snapshot()->flights.empty());
  EXPECT_EQ(Snapshot()->latest, nullptr);
  EXPECT_EQ(Snapshot()->semantic, nullptr);
  grpc::ClientContext ctx2;
  EXPECT_EQ(stub_->DeleteFlight(&ctx2, del, &out).error_code(), grpc::StatusCode::NOT_FOUND);
}

// A client that gives up (cancels, or its connection drops) stops the upload's pipeline:
// the processor sees the call's token cancelled within the watcher's poll, and nothing is
// stored.
TEST_F(FlightServiceTest, CancelledCallStopsItsPipeline) {
  sites_.processor.Hold();
  grpc::ClientContext ctx;
  v1::UploadFlightResponse resp;
  grpc::Status st;
  std::thread upload([&] { st = Upload(std::string(3000, 'k'), &resp, -1, -1, true, &ctx); });
  ASSERT_TRUE(sites_.processor.WaitEntered(1));
  const auto t0 = std::chrono::steady_clock::now();
  ctx.TryCancel();
  upload.join();
  EXPECT_EQ(st.error_code(), grpc::StatusCode::CANCELLED);
  // The held processor gives up once the call's token is cancelled: with the processor
  // still held, the next upload passes it only if the first one left.
  std::thread second([&] {
    v1::UploadFlightResponse next;
    EXPECT_TRUE(Upload(std::string(2000, 'n'), &next).ok());
  });
  ASSERT_TRUE(sites_.processor.WaitEntered(2));
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(1));
  sites_.processor.Release();
  second.join();
  EXPECT_EQ(NumFlights(), 1u) << "the cancelled upload stored nothing";
}

// Call deadlines are measured against the injected clock: moved past a call's deadline, the
// upload's work is refused as expired.
TEST_F(FlightServiceTest, ADeadlinePassedOnTheClockStopsTheUpload) {
  clock_.Advance(std::chrono::hours(1));
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  v1::UploadFlightResponse resp;
  EXPECT_EQ(Upload(std::string(2000, 'd'), &resp, -1, -1, true, &ctx).error_code(),
            grpc::StatusCode::DEADLINE_EXCEEDED);
  EXPECT_EQ(NumFlights(), 0u);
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
