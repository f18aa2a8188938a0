// The access matrix against the real daemon: {no token, bad token, vehicle of site A,
// operator of site B, operator of site A, admin} x every RPC digmapd serves. Each cell
// asserts the code class (UNAUTHENTICATED / PERMISSION_DENIED / anything but those), and a
// denied mutating call is followed by a check, as admin, that nothing changed. The list of
// RPCs is checked against the DescriptorPool, so a new RPC fails here until it is added.
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <functional>
#include <set>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "digmap/v1/detection.grpc.pb.h"
#include "digmap/v1/export.grpc.pb.h"
#include "digmap/v1/flight.grpc.pb.h"
#include "digmap/v1/operations.grpc.pb.h"
#include "digmap/v1/query.grpc.pb.h"
#include "digmap/v1/reloc.grpc.pb.h"
#include "digmap/v1/semantic_map.grpc.pb.h"
#include "digmap/v1/server.grpc.pb.h"
#include "digmap/v1/site.grpc.pb.h"
#include "digmap/v1/surface.grpc.pb.h"
#include "tests/server/daemon_process.h"
#include "tests/server/digmap_methods.h"
#include "tests/reliability/reliability_util.h"
#include "tests/server/sim_site.h"

namespace digmap::server {
namespace {

namespace v1 = digmap::v1;

enum class Caller { kNone, kBad, kVehicleA, kOperatorB, kOperatorA, kAdmin };
constexpr Caller kCallers[] = {Caller::kNone,      Caller::kBad,       Caller::kVehicleA,
                               Caller::kOperatorB, Caller::kOperatorA, Caller::kAdmin};
const char* CallerName(Caller c) {
  switch (c) {
    case Caller::kNone:
      return "no token";
    case Caller::kBad:
      return "bad token";
    case Caller::kVehicleA:
      return "vehicle of A";
    case Caller::kOperatorB:
      return "operator of B";
    case Caller::kOperatorA:
      return "operator of A";
    case Caller::kAdmin:
      return "admin";
  }
  return "?";
}

// The spec, written out here independently of server/access.cc: who may call what.
enum class Needs { kPublic, kVehicle, kOperator, kAdmin };

struct Fixture {
  std::shared_ptr<grpc::Channel> channel;
  std::int64_t site_a = 0, site_b = 0, flight_a = 0, detection_a = 0;
  std::string tiff;
  std::string session_a;  // a session id of site A (need not be open: the prefix decides)
  int created = 0;        // CreateSite names
};

using Call = FixtureCall<Fixture>;
struct Rpc {
  std::string method;  // full name
  Needs needs;
  bool mutating;
  Call call;
};

grpc::Status Upload(Fixture& f, grpc::ClientContext* ctx) {
  v1::UploadFlightResponse resp;
  auto writer = v1::FlightService::NewStub(f.channel)->UploadFlight(ctx, &resp);
  v1::UploadFlightRequest msg;
  msg.mutable_header()->set_site_id(f.site_a);
  msg.mutable_header()->set_capture_time("2024-05-02T08:00:00Z");
  msg.mutable_header()->set_format(v1::FLIGHT_FORMAT_GEOTIFF);
  msg.mutable_header()->set_total_bytes(static_cast<std::int64_t>(f.tiff.size()));
  writer->Write(msg);
  msg.set_chunk(f.tiff);
  writer->Write(msg);
  writer->WritesDone();
  return writer->Finish();
}

grpc::Status Watch(Fixture& f, grpc::ClientContext* ctx) {
  ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(300));
  auto reader = v1::FlightService::NewStub(f.channel)->WatchUploads(
      ctx, WithSite<v1::WatchUploadsRequest>(f.site_a));
  v1::UploadProgress p;
  while (reader->Read(&p)) {
  }
  return reader->Finish();
}

grpc::Status ObserveStream(Fixture& f, grpc::ClientContext* ctx) {
  auto stream = v1::RelocalizationService::NewStub(f.channel)->ObserveStream(ctx);
  v1::ObserveRequest req;
  req.set_session_id(f.session_a);
  stream->Write(req);
  stream->WritesDone();
  v1::ObserveResponse resp;
  while (stream->Read(&resp)) {
  }
  return stream->Finish();
}

// Server reflection through the generic stub (Debian ships no reflection stubs): one
// list_services request. `response` gets the bytes answered.
grpc::Status Reflect(const std::shared_ptr<grpc::Channel>& channel, grpc::ClientContext* ctx,
                     std::string* response) {
  grpc::GenericStub stub(channel);
  grpc::CompletionQueue cq;
  void* tag = nullptr;
  bool ok = false;
  auto call =
      stub.PrepareCall(ctx, "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo", &cq);
  call->StartCall(reinterpret_cast<void*>(1));
  cq.Next(&tag, &ok);
  const char list_services[] = {0x3a, 0x00};  // field 7 (list_services) = ""
  grpc::Slice slice(list_services, sizeof(list_services));
  grpc::ByteBuffer request(&slice, 1);
  call->Write(request, reinterpret_cast<void*>(2));
  cq.Next(&tag, &ok);
  call->WritesDone(reinterpret_cast<void*>(3));
  cq.Next(&tag, &ok);
  grpc::ByteBuffer answer;
  call->Read(&answer, reinterpret_cast<void*>(4));
  cq.Next(&tag, &ok);
  if (ok) {
    std::vector<grpc::Slice> slices;
    (void)answer.Dump(&slices);
    for (const auto& s : slices)
      response->append(reinterpret_cast<const char*>(s.begin()), s.size());
  }
  grpc::Status status;
  call->Finish(&status, reinterpret_cast<void*>(5));
  while (cq.Next(&tag, &ok) && tag != reinterpret_cast<void*>(5)) {
  }
  cq.Shutdown();
  while (cq.Next(&tag, &ok)) {
  }
  return status;
}

std::vector<Rpc> AllRpcs() {
  using v1::DetectionService, v1::FlightService, v1::QueryService, v1::RelocalizationService,
      v1::SemanticMapService, v1::ServerInfo, v1::SiteService, v1::SurfaceService;
  std::vector<Rpc> rpcs = {
      {"/digmap.v1.ServerInfo/GetServerInfo", Needs::kAdmin, false,
       Unary(&ServerInfo::NewStub, &ServerInfo::Stub::GetServerInfo,
             std::function<v1::GetServerInfoRequest(Fixture&)>(
                 [](Fixture&) { return v1::GetServerInfoRequest(); }))},
      {"/digmap.v1.SiteService/CreateSite", Needs::kAdmin, true,
       Unary(&SiteService::NewStub, &SiteService::Stub::CreateSite,
             std::function<v1::CreateSiteRequest(Fixture&)>([](Fixture& f) {
               return SiteRequest(absl::StrCat("created-", ++f.created),
                                  {"EPSG:6691", 381000.0, 3951000.0, 0.25, 40, 40},
                                  {381005.0, 3951005.0}, 0.0);
             }))},
      {"/digmap.v1.SiteService/GetSite", Needs::kVehicle, false,
       Unary(&SiteService::NewStub, &SiteService::Stub::GetSite,
             std::function<v1::GetSiteRequest(Fixture&)>(
                 [](Fixture& f) { return WithSite<v1::GetSiteRequest>(f.site_a); }))},
      {"/digmap.v1.SiteService/ListSites", Needs::kVehicle, false,
       Unary(&SiteService::NewStub, &SiteService::Stub::ListSites,
             std::function<v1::ListSitesRequest(Fixture&)>(
                 [](Fixture&) { return v1::ListSitesRequest(); }))},
      {"/digmap.v1.FlightService/UploadFlight", Needs::kOperator, true, Upload},
      {"/digmap.v1.FlightService/GetFlight", Needs::kOperator, false,
       Unary(&FlightService::NewStub, &FlightService::Stub::GetFlight,
             std::function<v1::GetFlightRequest(Fixture&)>(
                 [](Fixture& f) { return WithFlight<v1::GetFlightRequest>(f.flight_a); }))},
      {"/digmap.v1.FlightService/ListFlights", Needs::kOperator, false,
       Unary(&FlightService::NewStub, &FlightService::Stub::ListFlights,
             std::function<v1::ListFlightsRequest(Fixture&)>(
                 [](Fixture& f) { return WithSite<v1::ListFlightsRequest>(f.site_a); }))},
      {"/digmap.v1.FlightService/WatchUploads", Needs::kOperator, false, Watch},
      {"/digmap.v1.DetectionService/ListDetections", Needs::kOperator, false,
       Unary(&DetectionService::NewStub, &DetectionService::Stub::ListDetections,
             std::function<v1::ListDetectionsRequest(Fixture&)>(
                 [](Fixture& f) { return WithFlight<v1::ListDetectionsRequest>(f.flight_a); }))},
      {"/digmap.v1.DetectionService/LabelDetections", Needs::kOperator, true,
       Unary(&DetectionService::NewStub, &DetectionService::Stub::LabelDetections,
             std::function<v1::LabelDetectionsRequest(Fixture&)>([](Fixture& f) {
               auto r = WithFlight<v1::LabelDetectionsRequest>(f.flight_a);
               auto* l = r.add_labels();
               l->set_detection_id(f.detection_a);
               l->set_object_class(v1::OBJECT_CLASS_NOISE);
               return r;
             }))},
      {"/digmap.v1.DetectionService/LabelArea", Needs::kOperator, true,
       Unary(&DetectionService::NewStub, &DetectionService::Stub::LabelArea,
             std::function<v1::LabelAreaRequest(Fixture&)>([](Fixture& f) {
               auto r = WithFlight<v1::LabelAreaRequest>(f.flight_a);
               r.set_object_class(v1::OBJECT_CLASS_DUMP_TRUCK);
               // Inside the site; whether it holds an object decides only the call's answer
               // once it is let through (INVALID_ARGUMENT is no denial).
               for (auto [x, y] : {std::pair{381001.0, 3951001.0}, {381009.0, 3951001.0},
                                   {381009.0, 3951009.0}, {381001.0, 3951009.0}}) {
                 auto* v = r.mutable_area()->add_vertices();
                 v->set_x(x);
                 v->set_y(y);
               }
               return r;
             }))},
      {"/digmap.v1.DetectionService/RankForLabelling", Needs::kOperator, false,
       Unary(&DetectionService::NewStub, &DetectionService::Stub::RankForLabelling,
             std::function<v1::RankForLabellingRequest(Fixture&)>([](Fixture& f) {
               return WithFlight<v1::RankForLabellingRequest>(f.flight_a);
             }))},
      {"/digmap.v1.DetectionService/TrainClassifier", Needs::kOperator, true,
       Unary(&DetectionService::NewStub, &DetectionService::Stub::TrainClassifier,
             std::function<v1::TrainClassifierRequest(Fixture&)>(
                 [](Fixture& f) { return WithSite<v1::TrainClassifierRequest>(f.site_a); }))},
      {"/digmap.v1.DetectionService/GetModelInfo", Needs::kOperator, false,
       Unary(&DetectionService::NewStub, &DetectionService::Stub::GetModelInfo,
             std::function<v1::GetModelInfoRequest(Fixture&)>(
                 [](Fixture& f) { return WithSite<v1::GetModelInfoRequest>(f.site_a); }))},
      {"/digmap.v1.SemanticMapService/GetSemanticMap", Needs::kVehicle, false,
       Unary(&SemanticMapService::NewStub, &SemanticMapService::Stub::GetSemanticMap,
             std::function<v1::GetSemanticMapRequest(Fixture&)>(
                 [](Fixture& f) { return WithSite<v1::GetSemanticMapRequest>(f.site_a); }))},
      {"/digmap.v1.SemanticMapService/RenderMap", Needs::kVehicle, false,
       Unary(&SemanticMapService::NewStub, &SemanticMapService::Stub::RenderMap,
             std::function<v1::RenderMapRequest(Fixture&)>(
                 [](Fixture& f) { return WithSite<v1::RenderMapRequest>(f.site_a); }))},
      {"/digmap.v1.QueryService/SuggestParking", Needs::kVehicle, false,
       Unary(&QueryService::NewStub, &QueryService::Stub::SuggestParking,
             std::function<v1::SuggestParkingRequest(Fixture&)>([](Fixture& f) {
               auto r = WithSite<v1::SuggestParkingRequest>(f.site_a);
               r.set_vehicle("dump_truck");
               return r;
             }))},
      {"/digmap.v1.QueryService/PlanPath", Needs::kVehicle, false,
       Unary(&QueryService::NewStub, &QueryService::Stub::PlanPath,
             std::function<v1::PlanPathRequest(Fixture&)>([](Fixture& f) {
               auto r = WithSite<v1::PlanPathRequest>(f.site_a);
               r.set_vehicle("dump_truck");
               return r;
             }))},
      {"/digmap.v1.RelocalizationService/GetSparseMap", Needs::kVehicle, false,
       Unary(&RelocalizationService::NewStub, &RelocalizationService::Stub::GetSparseMap,
             std::function<v1::GetSparseMapRequest(Fixture&)>(
                 [](Fixture& f) { return WithSite<v1::GetSparseMapRequest>(f.site_a); }))},
      {"/digmap.v1.RelocalizationService/ExportSparseMap", Needs::kVehicle, false,
       Unary(&RelocalizationService::NewStub, &RelocalizationService::Stub::ExportSparseMap,
             std::function<v1::GetSparseMapRequest(Fixture&)>(
                 [](Fixture& f) { return WithSite<v1::GetSparseMapRequest>(f.site_a); }))},
      {"/digmap.v1.RelocalizationService/ImportSparseMap", Needs::kOperator, true,
       Unary(&RelocalizationService::NewStub, &RelocalizationService::Stub::ImportSparseMap,
             std::function<v1::ImportSparseMapRequest(Fixture&)>([](Fixture& f) {
               auto r = WithSite<v1::ImportSparseMapRequest>(f.site_a);
               r.set_map_file("# digmap sparse map\n");
               return r;
             }))},
      {"/digmap.v1.RelocalizationService/StartRelocalization", Needs::kVehicle, true,
       Unary(&RelocalizationService::NewStub, &RelocalizationService::Stub::StartRelocalization,
             std::function<v1::StartRelocalizationRequest(Fixture&)>(
                 [](Fixture& f) { return WithSite<v1::StartRelocalizationRequest>(f.site_a); }))},
      {"/digmap.v1.RelocalizationService/Observe", Needs::kVehicle, false,
       Unary(&RelocalizationService::NewStub, &RelocalizationService::Stub::Observe,
             std::function<v1::ObserveRequest(Fixture&)>([](Fixture& f) {
               v1::ObserveRequest r;
               r.set_session_id(f.session_a);
               return r;
             }))},
      {"/digmap.v1.RelocalizationService/ObserveStream", Needs::kVehicle, false, ObserveStream},
      {"/digmap.v1.RelocalizationService/EndRelocalization", Needs::kVehicle, true,
       Unary(&RelocalizationService::NewStub, &RelocalizationService::Stub::EndRelocalization,
             std::function<v1::EndRelocalizationRequest(Fixture&)>([](Fixture& f) {
               v1::EndRelocalizationRequest r;
               r.set_session_id(f.session_a);
               return r;
             }))},
      {"/digmap.v1.SurfaceService/LabelSurface", Needs::kOperator, true,
       Unary(&SurfaceService::NewStub, &SurfaceService::Stub::LabelSurface,
             std::function<v1::LabelSurfaceRequest(Fixture&)>([](Fixture& f) {
               auto r = WithFlight<v1::LabelSurfaceRequest>(f.flight_a);
               auto* region = r.add_regions();
               region->set_surface_class("road");
               for (auto [x, y] : {std::pair{381001.0, 3951001.0},
                                   {381010.0, 3951001.0},
                                   {381010.0, 3951010.0}}) {
                 auto* p = region->mutable_polygon()->add_vertices();
                 p->set_x(x);
                 p->set_y(y);
               }
               return r;
             }))},
      {"/digmap.v1.SurfaceService/TrainSurfaceClassifier", Needs::kOperator, true,
       Unary(&SurfaceService::NewStub, &SurfaceService::Stub::TrainSurfaceClassifier,
             std::function<v1::TrainSurfaceClassifierRequest(Fixture&)>([](Fixture& f) {
               return WithSite<v1::TrainSurfaceClassifierRequest>(f.site_a);
             }))},
      {"/digmap.v1.SurfaceService/GetSurfaceModelInfo", Needs::kOperator, false,
       Unary(&SurfaceService::NewStub, &SurfaceService::Stub::GetSurfaceModelInfo,
             std::function<v1::GetSurfaceModelInfoRequest(Fixture&)>(
                 [](Fixture& f) { return WithSite<v1::GetSurfaceModelInfoRequest>(f.site_a); }))},
      {"/digmap.v1.DetectionService/ListModels", Needs::kOperator, false,
       Unary(&DetectionService::NewStub, &DetectionService::Stub::ListModels,
             std::function<v1::ListModelsRequest(Fixture&)>(
                 [](Fixture& f) { return WithSite<v1::ListModelsRequest>(f.site_a); }))},
      {"/digmap.v1.DetectionService/ActivateModel", Needs::kOperator, true,
       Unary(&DetectionService::NewStub, &DetectionService::Stub::ActivateModel,
             std::function<v1::ActivateModelRequest(Fixture&)>([](Fixture& f) {
               auto r = WithSite<v1::ActivateModelRequest>(f.site_a);
               r.set_model_id(999999);  // unknown: served as NOT_FOUND, nothing activated
               return r;
             }))},
      {"/digmap.v1.DetectionService/ExportModel", Needs::kAdmin, false,
       Unary(&DetectionService::NewStub, &DetectionService::Stub::ExportModel,
             std::function<v1::ExportModelRequest(Fixture&)>([](Fixture&) {
               v1::ExportModelRequest r;
               r.set_model_id(999999);
               return r;
             }))},
      {"/digmap.v1.DetectionService/ImportModel", Needs::kOperator, true,
       Unary(&DetectionService::NewStub, &DetectionService::Stub::ImportModel,
             std::function<v1::ImportModelRequest(Fixture&)>([](Fixture& f) {
               auto r = WithSite<v1::ImportModelRequest>(f.site_a);
               r.set_model("not a model");  // served as INVALID_ARGUMENT, nothing stored
               return r;
             }))},
      {"/digmap.v1.DetectionService/GetReclassification", Needs::kOperator, false,
       Unary(&DetectionService::NewStub, &DetectionService::Stub::GetReclassification,
             std::function<v1::GetReclassificationRequest(Fixture&)>([](Fixture& f) {
               return WithSite<v1::GetReclassificationRequest>(f.site_a);
             }))},
      {"/digmap.v1.ExportService/Export", Needs::kVehicle, false,
       [](Fixture& f, grpc::ClientContext* ctx) {
         v1::ExportRequest req;
         req.set_site_id(f.site_a);
         req.mutable_nav2()->set_layer(v1::NAV2_LAYER_OCCUPANCY);
         auto reader = v1::ExportService::NewStub(f.channel)->Export(ctx, req);
         v1::ExportChunk chunk;
         std::size_t bytes = 0;
         while (reader->Read(&chunk)) bytes += chunk.data().size();
         grpc::Status st = reader->Finish();
         // Whoever is refused gets no file.
         if (!st.ok()) {
           EXPECT_EQ(bytes, 0u);
         }
         return st;
       }},
      {"/digmap.v1.OperationsService/Backup", Needs::kAdmin, false,
       Unary(&v1::OperationsService::NewStub, &v1::OperationsService::Stub::Backup,
             std::function<v1::BackupRequest(Fixture&)>(
                 [](Fixture&) { return v1::BackupRequest(); }))},
      {"/grpc.health.v1.Health/Check", Needs::kPublic, false,
       [](Fixture& f, grpc::ClientContext* ctx) {
         grpc::health::v1::HealthCheckResponse resp;
         return grpc::health::v1::Health::NewStub(f.channel)->Check(ctx, {}, &resp);
       }},
      {"/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo", Needs::kAdmin, false,
       [](Fixture& f, grpc::ClientContext* ctx) {
         std::string answer;
         grpc::Status st = Reflect(f.channel, ctx, &answer);
         // Whoever is refused must not learn the service list.
         if (st.ok()) {
           EXPECT_NE(answer.find("digmap.v1.SiteService"), std::string::npos);
         } else {
           EXPECT_EQ(answer.find("digmap.v1"), std::string::npos);
         }
         return st;
       }},
      // Destructive ones last: the fixture's flight, then its site.
      {"/digmap.v1.FlightService/DeleteFlight", Needs::kOperator, true,
       Unary(&FlightService::NewStub, &FlightService::Stub::DeleteFlight,
             std::function<v1::DeleteFlightRequest(Fixture&)>(
                 [](Fixture& f) { return WithFlight<v1::DeleteFlightRequest>(f.flight_a); }))},
      {"/digmap.v1.SiteService/DeleteSite", Needs::kAdmin, true,
       Unary(&SiteService::NewStub, &SiteService::Stub::DeleteSite,
             std::function<v1::DeleteSiteRequest(Fixture&)>(
                 [](Fixture& f) { return WithSite<v1::DeleteSiteRequest>(f.site_a); }))},
  };
  return rpcs;
}

// What a caller must get for an RPC on site A.
enum class Outcome { kUnauthenticated, kDenied, kServed };
Outcome Expected(Caller c, const Rpc& rpc) {
  if (rpc.needs == Needs::kPublic) return Outcome::kServed;
  if (c == Caller::kNone || c == Caller::kBad) return Outcome::kUnauthenticated;
  if (c == Caller::kAdmin) return Outcome::kServed;
  const Needs role = c == Caller::kVehicleA ? Needs::kVehicle : Needs::kOperator;
  if (static_cast<int>(role) < static_cast<int>(rpc.needs)) return Outcome::kDenied;
  // Of site B, only ListSites (which lists B's sites alone) is served.
  if (c == Caller::kOperatorB) {
    return rpc.method == "/digmap.v1.SiteService/ListSites" ? Outcome::kServed : Outcome::kDenied;
  }
  return Outcome::kServed;
}

class AccessMatrixTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/digmap_access_XXXXXX";
    work_ = mkdtemp(tmpl);
    data_dir_ = work_ + "/data";
    const SimSite sim = MakeSimSite(60.0);
    f_.tiff = sim.tiff;
    // Phase 1, auth off (no token yet): two sites and a flight on A.
    {
      DaemonProcess d(DIGMAPD_PATH, {}, data_dir_);
      ASSERT_TRUE(d.Start()) << d.log();
      auto ch = grpc::CreateChannel(d.address(), grpc::InsecureChannelCredentials());
      auto sites = v1::SiteService::NewStub(ch);
      for (auto [name, id] : {std::pair{"A", &f_.site_a}, {"B", &f_.site_b}}) {
        v1::Site site;
        auto st = sites->CreateSite(
            DeadlineContext().get(),
            SiteRequest(name, sim.grid, sim.entrance.position, sim.entrance.yaw), &site);
        ASSERT_TRUE(st.ok()) << st.error_message();
        *id = site.id();
      }
      v1::UploadFlightResponse up;
      auto st = UploadGeoTiff(ch, f_.site_a, f_.tiff, "2024-05-01T08:00:00Z", &up);
      ASSERT_TRUE(st.ok()) << st.error_message();
      f_.flight_a = up.flight().id();
      v1::ListDetectionsResponse dets;
      ASSERT_TRUE(v1::DetectionService::NewStub(ch)
                      ->ListDetections(DeadlineContext().get(),
                                       WithFlight<v1::ListDetectionsRequest>(f_.flight_a), &dets)
                      .ok());
      if (dets.detections_size() > 0) f_.detection_a = dets.detections(0).id();
      ASSERT_EQ(d.Stop(SIGTERM), 0) << d.log();
    }
    f_.session_a = absl::StrCat("s", f_.site_a, "-1-0123abcd");
    // Phase 2: tokens, offline; then auth is on (auto: a token exists).
    const std::string a = std::to_string(f_.site_a), b = std::to_string(f_.site_b);
    tokens_[Caller::kAdmin] =
        CreateTokenOffline(DIGMAPD_PATH, data_dir_, "--role admin --name root");
    tokens_[Caller::kOperatorA] =
        CreateTokenOffline(DIGMAPD_PATH, data_dir_, "--role operator --site " + a);
    tokens_[Caller::kOperatorB] =
        CreateTokenOffline(DIGMAPD_PATH, data_dir_, "--role operator --site " + b);
    tokens_[Caller::kVehicleA] =
        CreateTokenOffline(DIGMAPD_PATH, data_dir_, "--role vehicle --site " + a);
    for (const auto& [c, t] : tokens_)
      ASSERT_EQ(t.size(), 68u) << CallerName(c) << ": '" << t << "'";
    // Right length and prefix, never issued.
    tokens_[Caller::kBad] = "dgm_" + std::string(64, '7');
    daemon_ = std::make_unique<DaemonProcess>(DIGMAPD_PATH, std::vector<std::string>{}, data_dir_);
    ASSERT_TRUE(daemon_->Start()) << daemon_->log();
    f_.channel = grpc::CreateChannel(daemon_->address(), grpc::InsecureChannelCredentials());
  }
  void TearDown() override {
    daemon_.reset();
    std::error_code ec;
    std::filesystem::remove_all(work_, ec);
  }

  std::unique_ptr<grpc::ClientContext> Ctx(Caller c) {
    auto ctx = DeadlineContext(60);
    if (c != Caller::kNone) ctx->AddMetadata("authorization", "Bearer " + tokens_[c]);
    return ctx;
  }

  // What admin sees of everything a mutating call could change.
  std::string Fingerprint() {
    return StateFingerprint(f_.channel, [&] { return Ctx(Caller::kAdmin); });
  }

  std::string work_, data_dir_;
  Fixture f_;
  std::map<Caller, std::string> tokens_;
  std::unique_ptr<DaemonProcess> daemon_;
};

// Every method of every digmap.v1 service is in the matrix, and only those plus health
// and reflection.
TEST(AccessMatrixCoverage, EveryDigmapRpcIsInTheMatrix) {
  std::set<std::string> in_matrix;
  for (const Rpc& r : AllRpcs()) EXPECT_TRUE(in_matrix.insert(r.method).second) << r.method;
  const std::set<std::string> methods = DigmapV1Methods();
  EXPECT_GE(methods.size(), 28u);
  for (const std::string& m : methods)
    EXPECT_TRUE(in_matrix.count(m)) << m << " is not in the matrix";
  EXPECT_EQ(in_matrix.size(), methods.size() + 2);  // + health, reflection
}

TEST_F(AccessMatrixTest, EveryCallerTimesEveryRpc) {
  int cells = 0, denied_mutations = 0;
  for (const Rpc& rpc : AllRpcs()) {
    for (Caller c : kCallers) {
      const Outcome want = Expected(c, rpc);
      const std::string before = want != Outcome::kServed && rpc.mutating ? Fingerprint() : "";
      auto ctx = Ctx(c);
      const grpc::Status st = rpc.call(f_, ctx.get());
      const std::string cell = absl::StrCat(rpc.method, " by ", CallerName(c), ": ",
                                            st.error_code(), " ", st.error_message());
      ++cells;
      switch (want) {
        case Outcome::kUnauthenticated:
          EXPECT_EQ(st.error_code(), grpc::StatusCode::UNAUTHENTICATED) << cell;
          break;
        case Outcome::kDenied:
          EXPECT_EQ(st.error_code(), grpc::StatusCode::PERMISSION_DENIED) << cell;
          break;
        case Outcome::kServed:
          EXPECT_NE(st.error_code(), grpc::StatusCode::UNAUTHENTICATED) << cell;
          EXPECT_NE(st.error_code(), grpc::StatusCode::PERMISSION_DENIED) << cell;
          break;
      }
      // No answer echoes a token.
      for (const auto& [who, token] : tokens_) {
        EXPECT_EQ(st.error_message().find(token), std::string::npos) << cell;
      }
      if (!before.empty()) {
        ++denied_mutations;
        EXPECT_EQ(Fingerprint(), before) << "a denied call changed the server: " << cell;
      }
    }
  }
  EXPECT_EQ(cells, static_cast<int>(AllRpcs().size()) * 6);
  EXPECT_GT(denied_mutations, 40);
  // Tokens never reach the log.
  const std::string log = daemon_->log();
  for (const auto& [who, token] : tokens_)
    EXPECT_EQ(log.find(token), std::string::npos) << CallerName(who);
  EXPECT_EQ(log.find("did not check access"), std::string::npos) << log;
}

TEST_F(AccessMatrixTest, ListSitesShowsAScopedTokenItsSitesOnly) {
  auto names = [&](Caller c) {
    v1::ListSitesResponse resp;
    EXPECT_TRUE(v1::SiteService::NewStub(f_.channel)->ListSites(Ctx(c).get(), {}, &resp).ok());
    std::vector<std::int64_t> ids;
    for (const auto& s : resp.sites()) ids.push_back(s.id());
    return ids;
  };
  EXPECT_EQ(names(Caller::kVehicleA), std::vector<std::int64_t>{f_.site_a});
  EXPECT_EQ(names(Caller::kOperatorB), std::vector<std::int64_t>{f_.site_b});
  EXPECT_EQ(names(Caller::kAdmin), (std::vector<std::int64_t>{f_.site_a, f_.site_b}));
}

// Multi-site training: an operator of site A may not pull site B's labels into A's model
// (other_site_ids names B), nor B's operator A's; the site trained is the table's check.
TEST_F(AccessMatrixTest, TrainingWithAnotherSiteNeedsThatSiteToo) {
  auto train = [&](Caller c, std::int64_t site, std::int64_t other) {
    v1::TrainClassifierRequest req;
    req.set_site_id(site);
    req.add_other_site_ids(other);
    v1::ModelInfo resp;
    return v1::DetectionService::NewStub(f_.channel)->TrainClassifier(Ctx(c).get(), req, &resp);
  };
  grpc::Status st = train(Caller::kOperatorA, f_.site_a, f_.site_b);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::PERMISSION_DENIED) << st.error_message();
  EXPECT_NE(st.error_message().find("other_site_ids"), std::string::npos) << st.error_message();
  st = train(Caller::kOperatorB, f_.site_b, f_.site_a);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::PERMISSION_DENIED) << st.error_message();
  // An admin gets past access (the sites have too few labelled flights to train).
  st = train(Caller::kAdmin, f_.site_a, f_.site_b);
  EXPECT_NE(st.error_code(), grpc::StatusCode::PERMISSION_DENIED) << st.error_message();
  EXPECT_NE(st.error_code(), grpc::StatusCode::UNAUTHENTICATED) << st.error_message();
}

// ObserveStream checks every message: a session of site A first, then one of site B.
TEST_F(AccessMatrixTest, AStreamCannotSwitchToAnotherSitesSession) {
  auto ctx = Ctx(Caller::kVehicleA);
  auto stream = v1::RelocalizationService::NewStub(f_.channel)->ObserveStream(ctx.get());
  v1::ObserveRequest req;
  req.set_session_id(absl::StrCat("s", f_.site_b, "-1-0123abcd"));
  stream->Write(req);
  stream->WritesDone();
  v1::ObserveResponse resp;
  while (stream->Read(&resp)) {
  }
  const grpc::Status st = stream->Finish();
  EXPECT_EQ(st.error_code(), grpc::StatusCode::PERMISSION_DENIED) << st.error_message();
}

// The denial says why, naming the token by id, never by value.
TEST_F(AccessMatrixTest, DenialsSayWhy) {
  v1::Site site;
  grpc::Status st =
      v1::SiteService::NewStub(f_.channel)
          ->GetSite(Ctx(Caller::kOperatorB).get(), WithSite<v1::GetSiteRequest>(f_.site_a), &site);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_NE(st.error_message().find(absl::StrCat("may not use site ", f_.site_a)),
            std::string::npos)
      << st.error_message();
  st = v1::SiteService::NewStub(f_.channel)
           ->GetSite(Ctx(Caller::kNone).get(), WithSite<v1::GetSiteRequest>(f_.site_a), &site);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_NE(st.error_message().find("authorization: Bearer"), std::string::npos)
      << st.error_message();
  v1::DeleteSiteResponse deleted;
  st = v1::SiteService::NewStub(f_.channel)
           ->DeleteSite(Ctx(Caller::kOperatorA).get(), WithSite<v1::DeleteSiteRequest>(f_.site_a),
                        &deleted);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_NE(st.error_message().find("has role operator"), std::string::npos) << st.error_message();
  EXPECT_NE(st.error_message().find("needs admin"), std::string::npos) << st.error_message();
}

}  // namespace
}  // namespace digmap::server
