// Admission by memory, against the real daemon: with max_rss_mb = 1 (far below any real
// resident set) every expensive call is refused with RESOURCE_EXHAUSTED naming max_rss_mb
// and nothing is stored, while health and the cheap queries answer and the metrics count the
// refusals; restarted without the cap the same calls are served.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "digmap/v1/detection.grpc.pb.h"
#include "digmap/v1/export.grpc.pb.h"
#include "digmap/v1/flight.grpc.pb.h"
#include "digmap/v1/query.grpc.pb.h"
#include "digmap/v1/reloc.grpc.pb.h"
#include "digmap/v1/semantic_map.grpc.pb.h"
#include "digmap/v1/surface.grpc.pb.h"
#include "tests/reliability/reliability_util.h"
#include "tests/server/daemon_process.h"

namespace digmap::server {
namespace {

namespace v1 = digmap::v1;

struct Fixture {
  std::shared_ptr<grpc::Channel> channel;
  std::int64_t site = 0, flight = 0;
  v1::Pose2D goal;  // a parking suggestion: a PlanPath goal that has a path
};

// The expensive calls, each served without the cap.
struct Expensive {
  std::string name;
  FixtureCall<Fixture> call;
};
std::vector<Expensive> ExpensiveCalls(const SimSite& sim) {
  return {
      {"UploadFlight",
       [&sim](Fixture& f, grpc::ClientContext*) {
         v1::UploadFlightResponse up;
         return UploadGeoTiff(f.channel, f.site, DistinctTiff(sim, 5), "2024-06-01T08:00:00Z",
                              &up);
       }},
      {"Export",
       [](Fixture& f, grpc::ClientContext*) {
         return ExportFlightDem(f.channel, f.site, f.flight).status;
       }},
      {"PlanPath (a new costmap)",
       Unary<Fixture>(&v1::QueryService::NewStub, &v1::QueryService::Stub::PlanPath,
                      std::function<v1::PlanPathRequest(Fixture&)>([](Fixture& f) {
                        auto r = WithSite<v1::PlanPathRequest>(f.site);
                        r.set_vehicle("dump_truck");
                        *r.mutable_goal() = f.goal;
                        r.set_semantic_weight(2.5);
                        return r;
                      }))},
      {"SuggestParking (a new costmap)",
       Unary<Fixture>(&v1::QueryService::NewStub, &v1::QueryService::Stub::SuggestParking,
                      std::function<v1::SuggestParkingRequest(Fixture&)>([](Fixture& f) {
                        auto r = WithSite<v1::SuggestParkingRequest>(f.site);
                        r.set_vehicle("backhoe");
                        return r;
                      }))},
  };
}

TEST(MemoryCapTest, AboveMaxRssExpensiveCallsAreRefusedCheapOnesAnswer) {
  const ScratchDir root("digmap_memcap");
  const std::string data_dir = root.path() + "/data";
  const SimSite& sim = SmallSimSite();
  Fixture f;
  {
    DaemonProcess d(DIGMAPD_PATH, {}, data_dir);
    ASSERT_TRUE(d.Start()) << d.log();
    f.channel = grpc::CreateChannel(d.address(), grpc::InsecureChannelCredentials());
    f.site = CreateSimSite(f.channel, "capped", sim);
    v1::UploadFlightResponse up;
    auto st = UploadGeoTiff(f.channel, f.site, sim.tiff, sim.capture_time, &up);
    ASSERT_TRUE(st.ok()) << st.error_message();
    f.flight = up.flight().id();
    auto parking = WithSite<v1::SuggestParkingRequest>(f.site);
    parking.set_vehicle("dump_truck");
    v1::SuggestParkingResponse suggested;
    st = v1::QueryService::NewStub(f.channel)->SuggestParking(DeadlineContext().get(), parking,
                                                              &suggested);
    ASSERT_TRUE(st.ok()) << st.error_message();
    ASSERT_GT(suggested.suggestions_size(), 0) << suggested.reason();
    f.goal = suggested.suggestions(0).pose();
    EXPECT_EQ(d.Stop(SIGTERM), 0) << d.log();
  }
  const int metrics_port = FreePort();
  std::string before;
  {
    DaemonProcess d(DIGMAPD_PATH,
                    {"--max-rss-mb", "1", "--metrics-address",
                     absl::StrCat("127.0.0.1:", metrics_port)},
                    data_dir);
    ASSERT_TRUE(d.Start()) << d.log();
    f.channel = grpc::CreateChannel(d.address(), grpc::InsecureChannelCredentials());
    before = StateFingerprint(f.channel);
    int refused = 0;
    for (const Expensive& e : ExpensiveCalls(sim)) {
      auto ctx = DeadlineContext(30);
      const grpc::Status st = e.call(f, ctx.get());
      EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED)
          << e.name << ": " << st.error_message();
      EXPECT_NE(st.error_message().find("server memory above max_rss_mb"), std::string::npos)
          << e.name << ": " << st.error_message();
      refused += st.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED ? 1 : 0;
    }
    EXPECT_EQ(StateFingerprint(f.channel), before) << "a refused call stored something";
    // Cheap ones answer: health, listing, the map, detections, a relocalization step.
    EXPECT_EQ(HealthCheck(f.channel, ""), "SERVING");
    v1::GetSemanticMapResponse map;
    auto st = v1::SemanticMapService::NewStub(f.channel)->GetSemanticMap(
        DeadlineContext().get(), WithSite<v1::GetSemanticMapRequest>(f.site), &map);
    EXPECT_TRUE(st.ok()) << st.error_message();
    v1::ListDetectionsResponse dets;
    st = v1::DetectionService::NewStub(f.channel)->ListDetections(
        DeadlineContext().get(), WithFlight<v1::ListDetectionsRequest>(f.flight), &dets);
    EXPECT_TRUE(st.ok()) << st.error_message();
    EXPECT_GT(dets.detections_size(), 0);
    v1::StartRelocalizationResponse session;
    st = v1::RelocalizationService::NewStub(f.channel)->StartRelocalization(
        DeadlineContext().get(), WithSite<v1::StartRelocalizationRequest>(f.site), &session);
    EXPECT_TRUE(st.ok()) << st.error_message();
    // The metrics say why.
    const std::string metrics = HttpGet(metrics_port, "/metrics");
    EXPECT_NE(metrics.find("digmap_max_rss_bytes 1048576"), std::string::npos) << metrics;
    EXPECT_NE(metrics.find(absl::StrCat("digmap_memory_refusals_total ", refused)),
              std::string::npos)
        << metrics;
    EXPECT_EQ(d.Stop(SIGTERM), 0) << d.log();
  }
  // Without the cap the same calls are served.
  DaemonProcess d(DIGMAPD_PATH, {}, data_dir);
  ASSERT_TRUE(d.Start()) << d.log();
  f.channel = grpc::CreateChannel(d.address(), grpc::InsecureChannelCredentials());
  EXPECT_EQ(StateFingerprint(f.channel), before);
  for (const Expensive& e : ExpensiveCalls(sim)) {
    auto ctx = DeadlineContext(60);
    const grpc::Status st = e.call(f, ctx.get());
    EXPECT_TRUE(st.ok()) << e.name << ": " << st.error_code() << " " << st.error_message();
  }
  EXPECT_EQ(d.Stop(SIGTERM), 0) << d.log();
}

}  // namespace
}  // namespace digmap::server
