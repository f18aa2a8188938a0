// Bad input over every RPC, against the real daemon: for each digmap.v1 method at least one
// hostile or malformed request (unknown ids, NaN / inf / off-site coordinates, negative and
// huge sizes, empty required fields, 100 KB strings, garbage and truncated upload streams,
// a message over max_message_bytes). Each case asserts the exact gRPC code, a message of at
// most 1 KiB, and that nothing a client can observe of the store changed; at the end the
// daemon still runs, answers health, and the fixture's flight exports the same DEM. The list
// of methods comes from the DescriptorPool, so a new RPC without a case fails here.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <tuple>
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
#include "tests/reliability/reliability_util.h"
#include "tests/server/daemon_process.h"
#include "tests/server/digmap_methods.h"

namespace digmap::server {
namespace {

namespace v1 = digmap::v1;
using grpc::StatusCode;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::int64_t kUnknownId = 987654321;
constexpr std::int64_t kMaxId = std::numeric_limits<std::int64_t>::max();
const std::string& Huge() {  // a 100 KB string
  static const std::string* s = new std::string(100'000, 'x');
  return *s;
}

struct Fixture {
  std::shared_ptr<grpc::Channel> channel;
  SimSite sim;
  std::int64_t site = 0, flight = 0, detection = 0;
  std::string session;  // an open relocalization session of `site`
  // A point on the site, and one 1 km west of it.
  [[nodiscard]] double in_x() const { return sim.entrance.position.x; }
  [[nodiscard]] double in_y() const { return sim.entrance.position.y + 5.0; }
  [[nodiscard]] double out_x() const { return sim.grid.origin_x - 1000.0; }
};

struct Case {
  std::string method;  // full name
  std::string name;
  StatusCode want;
  FixtureCall<Fixture> call;
};

// A unary call of `Service` whose request `make(f)` builds.
template <class Service, class Stub, class Req, class Resp, class Make>
FixtureCall<Fixture> U(grpc::Status (Stub::*rpc)(grpc::ClientContext*, const Req&, Resp*),
                       Make make) {
  return Unary<Fixture>(&Service::NewStub, rpc, std::function<Req(Fixture&)>(make));
}

// `req` with a 100 KB unknown field (field 9999): ignored by the server.
template <class Req>
Req WithUnknownField(Req req) {
  req.GetReflection()->MutableUnknownFields(&req)->AddLengthDelimited(9999, Huge());
  return req;
}

// An upload stream of `messages` as given (no header added), then WritesDone.
grpc::Status UploadMessages(Fixture& f, grpc::ClientContext* ctx,
                            const std::vector<v1::UploadFlightRequest>& messages) {
  v1::UploadFlightResponse resp;
  auto writer = v1::FlightService::NewStub(f.channel)->UploadFlight(ctx, &resp);
  for (const auto& m : messages) {
    if (!writer->Write(m)) break;
  }
  writer->WritesDone();
  return writer->Finish();
}
v1::UploadFlightRequest Header(const Fixture& f, std::int64_t total_bytes,
                               v1::FlightFormat format = v1::FLIGHT_FORMAT_GEOTIFF) {
  v1::UploadFlightRequest m;
  m.mutable_header()->set_site_id(f.site);
  m.mutable_header()->set_capture_time("2024-06-01T08:00:00Z");
  m.mutable_header()->set_format(format);
  m.mutable_header()->set_total_bytes(total_bytes);
  return m;
}
v1::UploadFlightRequest Chunk(std::string bytes) {
  v1::UploadFlightRequest m;
  m.set_chunk(std::move(bytes));
  return m;
}
v1::UploadFlightRequest OrthoChunk(std::string bytes) {
  v1::UploadFlightRequest m;
  m.set_ortho_chunk(std::move(bytes));
  return m;
}
// The fixture's DEM (a new flight: a distinct capture time and trailing bytes) with the
// header changed by `edit`.
template <class Edit>
FixtureCall<Fixture> UploadWithHeader(Edit edit) {
  return [=](Fixture& f, grpc::ClientContext* ctx) {
    const std::string tiff = DistinctTiff(f.sim, 7);
    auto h = Header(f, static_cast<std::int64_t>(tiff.size()));
    edit(f, *h.mutable_header());
    return UploadMessages(f, ctx, {h, Chunk(tiff)});
  };
}

v1::CreateSiteRequest GoodSite(const Fixture& f, const std::string& name = "new-site") {
  return SiteRequest(name, f.sim.grid, f.sim.entrance.position, f.sim.entrance.yaw);
}
v1::SuggestParkingRequest Parking(const Fixture& f) {
  auto r = WithSite<v1::SuggestParkingRequest>(f.site);
  r.set_vehicle("dump_truck");
  return r;
}
v1::PlanPathRequest Path(const Fixture& f) {
  auto r = WithSite<v1::PlanPathRequest>(f.site);
  r.set_vehicle("dump_truck");
  r.mutable_start()->set_x(f.in_x());
  r.mutable_start()->set_y(f.in_y());
  r.mutable_goal()->set_x(f.in_x() + 10.0);
  r.mutable_goal()->set_y(f.in_y() + 10.0);
  return r;
}
v1::ObserveRequest Observation(const Fixture& f) {
  v1::ObserveRequest r;
  r.set_session_id(f.session);
  r.mutable_left()->set_category("dump_truck");
  r.mutable_left()->set_distance_m(5.0);
  r.set_odom_forward_m(1.0);
  return r;
}
v1::ExportRequest DemExport(const Fixture& f) {
  v1::ExportRequest r;
  r.set_site_id(f.site);
  r.mutable_raster()->set_layer(v1::RASTER_LAYER_DEM);
  return r;
}
void AddVertex(v1::Polygon* p, double x, double y) {
  auto* v = p->add_vertices();
  v->set_x(x);
  v->set_y(y);
}

grpc::Status ObserveStreamOf(Fixture& f, grpc::ClientContext* ctx, const v1::ObserveRequest& req) {
  auto stream = v1::RelocalizationService::NewStub(f.channel)->ObserveStream(ctx);
  stream->Write(req);
  stream->WritesDone();
  v1::ObserveResponse resp;
  while (stream->Read(&resp)) {
  }
  return stream->Finish();
}
grpc::Status ExportOf(Fixture& f, grpc::ClientContext* ctx, const v1::ExportRequest& req) {
  auto reader = v1::ExportService::NewStub(f.channel)->Export(ctx, req);
  v1::ExportChunk chunk;
  while (reader->Read(&chunk)) {
  }
  return reader->Finish();
}
grpc::Status WatchOf(Fixture& f, grpc::ClientContext* ctx, std::int64_t site) {
  auto reader = v1::FlightService::NewStub(f.channel)->WatchUploads(
      ctx, WithSite<v1::WatchUploadsRequest>(site));
  v1::UploadProgress p;
  while (reader->Read(&p)) {
  }
  return reader->Finish();
}

std::vector<Case> AllCases() {
  using v1::DetectionService, v1::FlightService, v1::QueryService, v1::RelocalizationService,
      v1::SemanticMapService, v1::ServerInfo, v1::SiteService, v1::SurfaceService,
      v1::OperationsService;
  const StatusCode kInvalid = StatusCode::INVALID_ARGUMENT, kNotFound = StatusCode::NOT_FOUND,
                   kExhausted = StatusCode::RESOURCE_EXHAUSTED,
                   kPrecondition = StatusCode::FAILED_PRECONDITION, kOk = StatusCode::OK;
  const std::string server = "/digmap.v1.ServerInfo/", sites = "/digmap.v1.SiteService/",
                    flights = "/digmap.v1.FlightService/", dets = "/digmap.v1.DetectionService/",
                    maps = "/digmap.v1.SemanticMapService/", query = "/digmap.v1.QueryService/",
                    reloc = "/digmap.v1.RelocalizationService/",
                    surface = "/digmap.v1.SurfaceService/";
  auto site_edit = [](auto edit) {
    return U<SiteService>(&SiteService::Stub::CreateSite, [=](Fixture& f) {
      auto r = GoodSite(f);
      edit(r);
      return r;
    });
  };
  auto parking = [](auto edit) {
    return U<QueryService>(&QueryService::Stub::SuggestParking, [=](Fixture& f) {
      auto r = Parking(f);
      edit(f, r);
      return r;
    });
  };
  auto path = [](auto edit) {
    return U<QueryService>(&QueryService::Stub::PlanPath, [=](Fixture& f) {
      auto r = Path(f);
      edit(f, r);
      return r;
    });
  };
  auto observe = [](auto edit) {
    return U<RelocalizationService>(&RelocalizationService::Stub::Observe, [=](Fixture& f) {
      auto r = Observation(f);
      edit(r);
      return r;
    });
  };
  auto export_edit = [](auto edit) {
    return FixtureCall<Fixture>([=](Fixture& f, grpc::ClientContext* ctx) {
      auto r = DemExport(f);
      edit(f, r);
      return ExportOf(f, ctx, r);
    });
  };
  auto semantic = [](auto edit) {
    return U<SemanticMapService>(&SemanticMapService::Stub::GetSemanticMap, [=](Fixture& f) {
      auto r = WithSite<v1::GetSemanticMapRequest>(f.site);
      edit(r);
      return r;
    });
  };
  auto render = [](auto edit) {
    return U<SemanticMapService>(&SemanticMapService::Stub::RenderMap, [=](Fixture& f) {
      auto r = WithSite<v1::RenderMapRequest>(f.site);
      edit(f, r);
      return r;
    });
  };
  auto label_surface = [](auto edit) {
    return U<SurfaceService>(&SurfaceService::Stub::LabelSurface, [=](Fixture& f) {
      auto r = WithFlight<v1::LabelSurfaceRequest>(f.flight);
      auto* region = r.add_regions();
      region->set_surface_class("road");
      AddVertex(region->mutable_polygon(), f.in_x(), f.in_y());
      AddVertex(region->mutable_polygon(), f.in_x() + 5, f.in_y());
      AddVertex(region->mutable_polygon(), f.in_x() + 5, f.in_y() + 5);
      edit(r);
      return r;
    });
  };

  // LabelDetections of one label: (flight, detection, class) from the fixture.
  auto label = [](auto ids) {
    return U<DetectionService>(&DetectionService::Stub::LabelDetections, [=](Fixture& f) {
      const auto [flight, detection, object_class] = ids(f);
      auto r = WithFlight<v1::LabelDetectionsRequest>(flight);
      auto* l = r.add_labels();
      l->set_detection_id(detection);
      l->set_object_class(object_class);
      return r;
    });
  };
  // ImportSparseMap of the text `text(f)` to the fixture's site (or `site`).
  auto import_map = [](auto text, std::int64_t site = 0) {
    return U<RelocalizationService>(&RelocalizationService::Stub::ImportSparseMap, [=](Fixture& f) {
      auto r = WithSite<v1::ImportSparseMapRequest>(site != 0 ? site : f.site);
      r.set_map_file(text(f));
      return r;
    });
  };

  std::vector<Case> cases =
      {
          {server + "GetServerInfo", "100 KB unknown field is ignored", kOk,
           U<ServerInfo>(&ServerInfo::Stub::GetServerInfo,
                         [](Fixture&) { return WithUnknownField(v1::GetServerInfoRequest()); })},

          {sites + "CreateSite", "empty name", kInvalid,
           site_edit([](v1::CreateSiteRequest& r) { r.set_name(""); })},
          {sites + "CreateSite", "100 KB name", kInvalid,
           site_edit([](v1::CreateSiteRequest& r) { r.set_name(Huge()); })},
          {sites + "CreateSite", "name taken", StatusCode::ALREADY_EXISTS,
           site_edit([](v1::CreateSiteRequest& r) { r.set_name("fixture"); })},
          {sites + "CreateSite", "NaN origin", kInvalid,
           site_edit([](v1::CreateSiteRequest& r) { r.mutable_grid()->set_origin_x(kNaN); })},
          {sites + "CreateSite", "inf cell size", kInvalid,
           site_edit([](v1::CreateSiteRequest& r) { r.mutable_grid()->set_cell_size(kInf); })},
          {sites + "CreateSite", "negative cell size", kInvalid,
           site_edit([](v1::CreateSiteRequest& r) { r.mutable_grid()->set_cell_size(-0.25); })},
          {sites + "CreateSite", "negative rows", kInvalid,
           site_edit([](v1::CreateSiteRequest& r) { r.mutable_grid()->set_rows(-5); })},
          {sites + "CreateSite", "INT32_MAX x INT32_MAX cells", kInvalid,
           site_edit([](v1::CreateSiteRequest& r) {
             r.mutable_grid()->set_rows(std::numeric_limits<std::int32_t>::max());
             r.mutable_grid()->set_cols(std::numeric_limits<std::int32_t>::max());
           })},
          {sites + "CreateSite", "garbage CRS", kInvalid, site_edit([](v1::CreateSiteRequest& r) {
             r.mutable_grid()->set_crs("EPSG:not-a-code");
           })},
          {sites + "CreateSite", "100 KB CRS", kInvalid,
           site_edit([](v1::CreateSiteRequest& r) { r.mutable_grid()->set_crs(Huge()); })},
          {sites + "CreateSite", "entrance outside the site", StatusCode::OUT_OF_RANGE,
           site_edit([](v1::CreateSiteRequest& r) { r.mutable_entrance()->set_x(-1e9); })},
          {sites + "CreateSite", "NaN entrance yaw", kInvalid,
           site_edit([](v1::CreateSiteRequest& r) { r.mutable_entrance()->set_yaw(kNaN); })},
          {sites + "CreateSite", "vehicle of NaN length", kInvalid,
           site_edit([](v1::CreateSiteRequest& r) {
             auto* v = r.add_vehicles();
             v->set_name("nan-truck");
             v->set_object_class(v1::OBJECT_CLASS_DUMP_TRUCK);
             v->set_length_m(kNaN);
             v->set_width_m(2.0);
           })},
          {sites + "GetSite", "unknown site", kNotFound,
           U<SiteService>(&SiteService::Stub::GetSite,
                          [](Fixture&) { return WithSite<v1::GetSiteRequest>(kUnknownId); })},
          {sites + "GetSite", "INT64_MAX site", kNotFound,
           U<SiteService>(&SiteService::Stub::GetSite,
                          [](Fixture&) { return WithSite<v1::GetSiteRequest>(kMaxId); })},
          {sites + "GetSite", "negative site", kNotFound,
           U<SiteService>(&SiteService::Stub::GetSite,
                          [](Fixture&) { return WithSite<v1::GetSiteRequest>(-1); })},
          {sites + "ListSites", "100 KB unknown field is ignored", kOk,
           U<SiteService>(&SiteService::Stub::ListSites,
                          [](Fixture&) { return WithUnknownField(v1::ListSitesRequest()); })},
          {sites + "DeleteSite", "unknown site", kNotFound,
           U<SiteService>(&SiteService::Stub::DeleteSite,
                          [](Fixture&) { return WithSite<v1::DeleteSiteRequest>(kUnknownId); })},

          {flights + "UploadFlight", "unknown site", kNotFound,
           UploadWithHeader([](Fixture&, v1::UploadHeader& h) { h.set_site_id(kUnknownId); })},
          {flights + "UploadFlight", "format unspecified", kInvalid,
           UploadWithHeader(
               [](Fixture&, v1::UploadHeader& h) { h.set_format(v1::FLIGHT_FORMAT_UNSPECIFIED); })},
          {flights + "UploadFlight", "format 99", kInvalid,
           UploadWithHeader([](Fixture&, v1::UploadHeader& h) {
             h.set_format(static_cast<v1::FlightFormat>(99));
           })},
          {flights + "UploadFlight", "empty capture time", kInvalid,
           UploadWithHeader([](Fixture&, v1::UploadHeader& h) { h.set_capture_time(""); })},
          {flights + "UploadFlight", "capture time not a date", kInvalid,
           UploadWithHeader(
               [](Fixture&, v1::UploadHeader& h) { h.set_capture_time("yesterday"); })},
          {flights + "UploadFlight", "100 KB capture time", kInvalid,
           UploadWithHeader([](Fixture&, v1::UploadHeader& h) { h.set_capture_time(Huge()); })},
          {flights + "UploadFlight", "garbage CRS", kInvalid,
           UploadWithHeader([](Fixture&, v1::UploadHeader& h) { h.set_crs("garbage+proj=what"); })},
          {flights + "UploadFlight", "negative total_bytes", kInvalid,
           UploadWithHeader([](Fixture&, v1::UploadHeader& h) { h.set_total_bytes(-1); })},
          {flights + "UploadFlight", "INT64_MAX total_bytes", kExhausted,
           UploadWithHeader([](Fixture&, v1::UploadHeader& h) { h.set_total_bytes(kMaxId); })},
          {flights + "UploadFlight", "total_bytes below what is sent", kInvalid,
           UploadWithHeader([](Fixture&, v1::UploadHeader& h) { h.set_total_bytes(1000); })},
          {flights + "UploadFlight", "negative ortho_bytes", kInvalid,
           UploadWithHeader([](Fixture&, v1::UploadHeader& h) { h.set_ortho_bytes(-5); })},
          {flights + "UploadFlight", "INT64_MAX ortho_bytes", kExhausted,
           UploadWithHeader([](Fixture&, v1::UploadHeader& h) { h.set_ortho_bytes(kMaxId); })},
          {flights + "UploadFlight", "chunk before the header", kInvalid,
           [](Fixture& f, grpc::ClientContext* ctx) {
             return UploadMessages(f, ctx, {Chunk(f.sim.tiff), Header(f, 10)});
           }},
          {flights + "UploadFlight", "header declares bytes, none sent", kInvalid,
           [](Fixture& f, grpc::ClientContext* ctx) {
             return UploadMessages(f, ctx, {Header(f, 100000)});
           }},
          {flights + "UploadFlight", "total_bytes 0", kInvalid,
           [](Fixture& f, grpc::ClientContext* ctx) {
             return UploadMessages(f, ctx, {Header(f, 0)});
           }},
          {flights + "UploadFlight", "empty stream", kInvalid,
           [](Fixture& f, grpc::ClientContext* ctx) { return UploadMessages(f, ctx, {}); }},
          {flights + "UploadFlight", "second header mid-stream", kInvalid,
           [](Fixture& f, grpc::ClientContext* ctx) {
             const std::string tiff = DistinctTiff(f.sim, 8);
             const auto h = Header(f, static_cast<std::int64_t>(tiff.size()));
             return UploadMessages(f, ctx,
                                   {h, Chunk(tiff.substr(0, 1000)), h, Chunk(tiff.substr(1000))});
           }},
          {flights + "UploadFlight", "64 KiB of garbage bytes", kInvalid,
           [](Fixture& f, grpc::ClientContext* ctx) {
             std::string garbage(65536, '\0');
             for (std::size_t i = 0; i < garbage.size(); ++i)
               garbage[i] = static_cast<char>((i * 2654435761u) >> 13);
             return UploadMessages(f, ctx, {Header(f, 65536), Chunk(garbage)});
           }},
          {flights + "UploadFlight", "a TIFF cut in half (header says the whole)", kInvalid,
           [](Fixture& f, grpc::ClientContext* ctx) {
             const std::string tiff = DistinctTiff(f.sim, 9);
             return UploadMessages(f, ctx,
                                   {Header(f, static_cast<std::int64_t>(tiff.size())),
                                    Chunk(tiff.substr(0, tiff.size() / 2))});
           }},
          {flights + "UploadFlight", "a TIFF cut in half (header says the half)", kInvalid,
           [](Fixture& f, grpc::ClientContext* ctx) {
             const std::string half = f.sim.tiff.substr(0, f.sim.tiff.size() / 2);
             return UploadMessages(
                 f, ctx, {Header(f, static_cast<std::int64_t>(half.size())), Chunk(half)});
           }},
          {flights + "UploadFlight", "good DEM, garbage orthophoto", kInvalid,
           [](Fixture& f, grpc::ClientContext* ctx) {
             const std::string tiff = DistinctTiff(f.sim, 10);
             auto h = Header(f, static_cast<std::int64_t>(tiff.size()));
             h.mutable_header()->set_ortho_bytes(4096);
             return UploadMessages(f, ctx, {h, Chunk(tiff), OrthoChunk(std::string(4096, 'Z'))});
           }},
          {flights + "UploadFlight", "PCD header claiming 10^8 points, 2 bytes of data", kInvalid,
           [](Fixture& f, grpc::ClientContext* ctx) {
             const std::string pcd =
                 "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
                 "WIDTH 100000000\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 100000000\n"
                 "DATA binary\n\x01\x02";
             return UploadMessages(
                 f, ctx,
                 {Header(f, static_cast<std::int64_t>(pcd.size()), v1::FLIGHT_FORMAT_PCD),
                  Chunk(pcd)});
           }},
          {flights + "UploadFlight", "client disconnects mid-stream", StatusCode::CANCELLED,
           [](Fixture& f, grpc::ClientContext* ctx) {
             const std::string tiff = DistinctTiff(f.sim, 11);
             v1::UploadFlightResponse resp;
             auto writer = v1::FlightService::NewStub(f.channel)->UploadFlight(ctx, &resp);
             writer->Write(Header(f, static_cast<std::int64_t>(tiff.size())));
             writer->Write(Chunk(tiff.substr(0, tiff.size() / 2)));
             ctx->TryCancel();
             return writer->Finish();
           }},
          {flights + "GetFlight", "unknown flight", kNotFound,
           U<FlightService>(&FlightService::Stub::GetFlight,
                            [](Fixture&) { return WithFlight<v1::GetFlightRequest>(kUnknownId); })},
          {flights + "GetFlight", "INT64_MAX flight", kNotFound,
           U<FlightService>(&FlightService::Stub::GetFlight,
                            [](Fixture&) { return WithFlight<v1::GetFlightRequest>(kMaxId); })},
          {flights + "ListFlights", "unknown site", kNotFound,
           U<FlightService>(&FlightService::Stub::ListFlights,
                            [](Fixture&) { return WithSite<v1::ListFlightsRequest>(kUnknownId); })},
          {flights + "DeleteFlight", "unknown flight", kNotFound,
           U<FlightService>(
               &FlightService::Stub::DeleteFlight,
               [](Fixture&) { return WithFlight<v1::DeleteFlightRequest>(kUnknownId); })},
          {flights + "DeleteFlight", "negative flight", kNotFound,
           U<FlightService>(&FlightService::Stub::DeleteFlight,
                            [](Fixture&) { return WithFlight<v1::DeleteFlightRequest>(-7); })},
          {flights + "WatchUploads", "unknown site", kNotFound,
           [](Fixture& f, grpc::ClientContext* ctx) { return WatchOf(f, ctx, kUnknownId); }},

          {dets + "ListDetections", "unknown flight", kNotFound,
           U<DetectionService>(
               &DetectionService::Stub::ListDetections,
               [](Fixture&) { return WithFlight<v1::ListDetectionsRequest>(kUnknownId); })},
          {dets + "ListDetections", "area with NaN vertices", kInvalid,
           U<DetectionService>(&DetectionService::Stub::ListDetections,
                               [](Fixture& f) {
                                 auto r = WithFlight<v1::ListDetectionsRequest>(f.flight);
                                 for (int i = 0; i < 3; ++i)
                                   AddVertex(r.mutable_area(), kNaN, f.in_y());
                                 return r;
                               })},
          {dets + "ListDetections", "class 99", kInvalid,
           U<DetectionService>(&DetectionService::Stub::ListDetections,
                               [](Fixture& f) {
                                 auto r = WithFlight<v1::ListDetectionsRequest>(f.flight);
                                 r.add_classes(static_cast<v1::ObjectClass>(99));
                                 return r;
                               })},
          {dets + "ListDetections", "NaN min_confidence", kInvalid,
           U<DetectionService>(&DetectionService::Stub::ListDetections,
                               [](Fixture& f) {
                                 auto r = WithFlight<v1::ListDetectionsRequest>(f.flight);
                                 r.set_min_confidence(std::numeric_limits<float>::quiet_NaN());
                                 return r;
                               })},
          {dets + "LabelDetections", "unknown flight", kNotFound, label([](Fixture& f) {
             return std::tuple{kUnknownId, f.detection, v1::OBJECT_CLASS_NOISE};
           })},
          {dets + "LabelDetections", "unknown detection", kNotFound, label([](Fixture& f) {
             return std::tuple{f.flight, kUnknownId, v1::OBJECT_CLASS_NOISE};
           })},
          {dets + "LabelDetections", "class 99", kInvalid, label([](Fixture& f) {
             return std::tuple{f.flight, f.detection, static_cast<v1::ObjectClass>(99)};
           })},
          {dets + "LabelArea", "unknown flight", kNotFound,
           U<DetectionService>(&DetectionService::Stub::LabelArea,
                               [](Fixture& f) {
                                 auto r = WithFlight<v1::LabelAreaRequest>(kUnknownId);
                                 r.set_object_class(v1::OBJECT_CLASS_DUMP_TRUCK);
                                 for (auto [dx, dy] : {std::pair{0.0, 0.0}, {4.0, 0.0}, {4.0, 3.0}}) {
                                   auto* v = r.mutable_area()->add_vertices();
                                   v->set_x(f.in_x() + dx);
                                   v->set_y(f.in_y() + dy);
                                 }
                                 return r;
                               })},
          {dets + "LabelArea", "NaN vertex", kInvalid,
           U<DetectionService>(&DetectionService::Stub::LabelArea,
                               [](Fixture& f) {
                                 auto r = WithFlight<v1::LabelAreaRequest>(f.flight);
                                 r.set_object_class(v1::OBJECT_CLASS_DUMP_TRUCK);
                                 for (double dx : {0.0, 4.0, std::nan("")}) {
                                   auto* v = r.mutable_area()->add_vertices();
                                   v->set_x(f.in_x() + dx);
                                   v->set_y(f.in_y() + 2.0);
                                 }
                                 return r;
                               })},
          {dets + "LabelArea", "polygon 1 km off the site", kInvalid,
           U<DetectionService>(&DetectionService::Stub::LabelArea,
                               [](Fixture& f) {
                                 auto r = WithFlight<v1::LabelAreaRequest>(f.flight);
                                 r.set_object_class(v1::OBJECT_CLASS_DUMP_TRUCK);
                                 for (auto [dx, dy] : {std::pair{0.0, 0.0}, {4.0, 0.0}, {4.0, 3.0}}) {
                                   auto* v = r.mutable_area()->add_vertices();
                                   v->set_x(f.out_x() + dx);
                                   v->set_y(f.in_y() + dy);
                                 }
                                 return r;
                               })},
          {dets + "LabelArea", "100,000 vertices", kInvalid,
           U<DetectionService>(&DetectionService::Stub::LabelArea,
                               [](Fixture& f) {
                                 auto r = WithFlight<v1::LabelAreaRequest>(f.flight);
                                 r.set_object_class(v1::OBJECT_CLASS_DUMP_TRUCK);
                                 for (int k = 0; k < 100000; ++k) {
                                   auto* v = r.mutable_area()->add_vertices();
                                   v->set_x(f.in_x() + std::cos(k * 6.283185307 / 100000));
                                   v->set_y(f.in_y() + std::sin(k * 6.283185307 / 100000));
                                 }
                                 return r;
                               })},
          {dets + "RankForLabelling", "unknown flight", kNotFound,
           U<DetectionService>(
               &DetectionService::Stub::RankForLabelling,
               [](Fixture&) { return WithFlight<v1::RankForLabellingRequest>(kUnknownId); })},
          {dets + "RankForLabelling", "unknown site", kNotFound,
           U<DetectionService>(
               &DetectionService::Stub::RankForLabelling,
               [](Fixture&) { return WithSite<v1::RankForLabellingRequest>(kUnknownId); })},
          {dets + "RankForLabelling", "limit -5", kInvalid,
           U<DetectionService>(&DetectionService::Stub::RankForLabelling,
                               [](Fixture& f) {
                                 auto r = WithFlight<v1::RankForLabellingRequest>(f.flight);
                                 r.set_limit(-5);
                                 return r;
                               })},
          {dets + "TrainClassifier", "unknown site", kNotFound,
           U<DetectionService>(
               &DetectionService::Stub::TrainClassifier,
               [](Fixture&) { return WithSite<v1::TrainClassifierRequest>(kUnknownId); })},
          {dets + "TrainClassifier", "unknown flight in the list (no labels: checked first)",
           kPrecondition,
           U<DetectionService>(&DetectionService::Stub::TrainClassifier,
                               [](Fixture& f) {
                                 auto r = WithSite<v1::TrainClassifierRequest>(f.site);
                                 r.add_flight_ids(kUnknownId);
                                 return r;
                               })},
          {dets + "TrainClassifier", "no labels yet", kPrecondition,
           U<DetectionService>(
               &DetectionService::Stub::TrainClassifier,
               [](Fixture& f) { return WithSite<v1::TrainClassifierRequest>(f.site); })},
          {dets + "GetModelInfo", "unknown site", kNotFound,
           U<DetectionService>(
               &DetectionService::Stub::GetModelInfo,
               [](Fixture&) { return WithSite<v1::GetModelInfoRequest>(kUnknownId); })},
          {dets + "ListModels", "unknown site", kNotFound,
           U<DetectionService>(
               &DetectionService::Stub::ListModels,
               [](Fixture&) { return WithSite<v1::ListModelsRequest>(kUnknownId); })},
          {dets + "ActivateModel", "unknown model", kNotFound,
           U<DetectionService>(&DetectionService::Stub::ActivateModel,
                               [](Fixture& f) {
                                 auto r = WithSite<v1::ActivateModelRequest>(f.site);
                                 r.set_model_id(kUnknownId);
                                 return r;
                               })},
          {dets + "ActivateModel", "unknown site", kNotFound,
           U<DetectionService>(&DetectionService::Stub::ActivateModel,
                               [](Fixture&) {
                                 auto r = WithSite<v1::ActivateModelRequest>(kUnknownId);
                                 r.set_model_id(1);
                                 return r;
                               })},
          {dets + "ExportModel", "unknown model", kNotFound,
           U<DetectionService>(&DetectionService::Stub::ExportModel,
                               [](Fixture&) {
                                 v1::ExportModelRequest r;
                                 r.set_model_id(kUnknownId);
                                 return r;
                               })},
          {dets + "ImportModel", "garbage model", kInvalid,
           U<DetectionService>(&DetectionService::Stub::ImportModel,
                               [](Fixture& f) {
                                 auto r = WithSite<v1::ImportModelRequest>(f.site);
                                 r.set_model(std::string(5000, '\x7f'));
                                 return r;
                               })},
          {dets + "ImportModel", "empty model", kInvalid,
           U<DetectionService>(
               &DetectionService::Stub::ImportModel,
               [](Fixture& f) { return WithSite<v1::ImportModelRequest>(f.site); })},
          {dets + "ImportModel", "65 MiB: over max_message_bytes", kExhausted,
           U<DetectionService>(&DetectionService::Stub::ImportModel,
                               [](Fixture& f) {
                                 auto r = WithSite<v1::ImportModelRequest>(f.site);
                                 r.set_model(std::string(65 << 20, 'm'));
                                 return r;
                               })},
          {dets + "GetReclassification", "unknown site", kNotFound,
           U<DetectionService>(
               &DetectionService::Stub::GetReclassification,
               [](Fixture&) { return WithSite<v1::GetReclassificationRequest>(kUnknownId); })},

          {maps + "GetSemanticMap", "unknown site", kNotFound,
           semantic([](v1::GetSemanticMapRequest& r) { r.set_site_id(kUnknownId); })},
          {maps + "GetSemanticMap", "NaN half life", kInvalid,
           semantic([](v1::GetSemanticMapRequest& r) {
             r.mutable_options()->set_half_life_days(kNaN);
           })},
          {maps + "GetSemanticMap", "negative window", kInvalid,
           semantic(
               [](v1::GetSemanticMapRequest& r) { r.mutable_options()->set_window_days(-3); })},
          {maps + "GetSemanticMap", "negative max_field_pixels", kInvalid,
           semantic([](v1::GetSemanticMapRequest& r) {
             r.set_field_format(v1::GetSemanticMapRequest::FIELD_FORMAT_RASTER);
             r.set_max_field_pixels(-1);
           })},
          {maps + "GetSemanticMap", "class 99", kInvalid,
           semantic([](v1::GetSemanticMapRequest& r) {
             r.add_classes(static_cast<v1::ObjectClass>(99));
           })},
          {maps + "RenderMap", "unknown site", kNotFound,
           render([](Fixture&, v1::RenderMapRequest& r) { r.set_site_id(kUnknownId); })},
          {maps + "RenderMap", "negative max_pixels", kInvalid,
           render([](Fixture&, v1::RenderMapRequest& r) { r.set_max_pixels(-100); })},
          {maps + "RenderMap", "pose with NaN centre", kInvalid,
           render([](Fixture&, v1::RenderMapRequest& r) {
             auto* p = r.add_poses();
             p->mutable_center()->set_x(kNaN);
             p->set_length(5);
             p->set_width(2);
           })},
          {maps + "RenderMap", "path with inf points", kInvalid,
           render([](Fixture& f, v1::RenderMapRequest& r) {
             auto* p = r.add_paths();
             auto* a = p->add_points();
             a->set_x(f.in_x());
             a->set_y(f.in_y());
             auto* b = p->add_points();
             b->set_x(kInf);
             b->set_y(-kInf);
           })},

          {query + "SuggestParking", "unknown site", kNotFound,
           parking([](Fixture&, v1::SuggestParkingRequest& r) { r.set_site_id(kUnknownId); })},
          {query + "SuggestParking", "unknown vehicle", kNotFound,
           parking([](Fixture&, v1::SuggestParkingRequest& r) { r.set_vehicle("spaceship"); })},
          {query + "SuggestParking", "100 KB vehicle name", kNotFound,
           parking([](Fixture&, v1::SuggestParkingRequest& r) { r.set_vehicle(Huge()); })},
          {query + "SuggestParking", "NaN start", kInvalid,
           parking([](Fixture&, v1::SuggestParkingRequest& r) {
             r.mutable_start()->set_x(kNaN);
             r.mutable_start()->set_y(kNaN);
           })},
          {query + "SuggestParking", "start off the site", StatusCode::OUT_OF_RANGE,
           parking([](Fixture& f, v1::SuggestParkingRequest& r) {
             r.mutable_start()->set_x(f.out_x());
             r.mutable_start()->set_y(f.in_y());
           })},
          {query + "SuggestParking", "k = -1", kInvalid,
           parking([](Fixture&, v1::SuggestParkingRequest& r) { r.set_k(-1); })},
          {query + "SuggestParking", "k = INT32_MAX", kInvalid,
           parking([](Fixture&, v1::SuggestParkingRequest& r) {
             r.set_k(std::numeric_limits<std::int32_t>::max());
           })},
          {query + "SuggestParking", "profile of inf length", kInvalid,
           parking([](Fixture&, v1::SuggestParkingRequest& r) {
             r.clear_vehicle();
             r.mutable_profile()->set_name("inf");
             r.mutable_profile()->set_object_class(v1::OBJECT_CLASS_DUMP_TRUCK);
             r.mutable_profile()->set_length_m(kInf);
             r.mutable_profile()->set_width_m(2);
           })},
          {query + "SuggestParking", "NaN target", kInvalid,
           parking([](Fixture&, v1::SuggestParkingRequest& r) {
             r.mutable_target()->set_x(kNaN);
             r.mutable_target()->set_y(1);
           })},
          {query + "PlanPath", "unknown site", kNotFound,
           path([](Fixture&, v1::PlanPathRequest& r) { r.set_site_id(kUnknownId); })},
          {query + "PlanPath", "NaN goal", kInvalid,
           path([](Fixture&, v1::PlanPathRequest& r) { r.mutable_goal()->set_x(kNaN); })},
          {query + "PlanPath", "inf start", kInvalid,
           path([](Fixture&, v1::PlanPathRequest& r) { r.mutable_start()->set_y(kInf); })},
          {query + "PlanPath", "goal off the site", StatusCode::OUT_OF_RANGE,
           path([](Fixture& f, v1::PlanPathRequest& r) { r.mutable_goal()->set_x(f.out_x()); })},
          {query + "PlanPath", "NaN yaw", kInvalid,
           path([](Fixture&, v1::PlanPathRequest& r) { r.mutable_start()->set_yaw(kNaN); })},
          {query + "PlanPath", "NaN semantic weight", kInvalid,
           path([](Fixture&, v1::PlanPathRequest& r) { r.set_semantic_weight(kNaN); })},
          {query + "PlanPath", "unknown vehicle", kNotFound,
           path([](Fixture&, v1::PlanPathRequest& r) { r.set_vehicle("spaceship"); })},

          {reloc + "GetSparseMap", "unknown site", kNotFound,
           U<RelocalizationService>(
               &RelocalizationService::Stub::GetSparseMap,
               [](Fixture&) { return WithSite<v1::GetSparseMapRequest>(kUnknownId); })},
          {reloc + "ExportSparseMap", "unknown site", kNotFound,
           U<RelocalizationService>(
               &RelocalizationService::Stub::ExportSparseMap,
               [](Fixture&) { return WithSite<v1::GetSparseMapRequest>(kUnknownId); })},
          {reloc + "ImportSparseMap", "unknown site", kNotFound,
           import_map(
               [](Fixture& f) {
                 return absl::StrCat("dump_truck, ", f.in_x(), ", ", f.in_y(), ": 0\n");
               },
               kUnknownId)},
          {reloc + "ImportSparseMap", "garbage lines", kInvalid,
           import_map([](Fixture&) { return std::string("this is, not: a map\n\x01\x02\x03\n"); })},
          {reloc + "ImportSparseMap", "NaN coordinates", kInvalid,
           import_map([](Fixture&) { return std::string("dump_truck, nan, nan: 0\n"); })},
          {reloc + "ImportSparseMap", "a node off the site", kInvalid, import_map([](Fixture& f) {
             return absl::StrCat("dump_truck, ", f.out_x(), ", ", f.in_y(), ": 0\n");
           })},
          {reloc + "StartRelocalization", "unknown site", kNotFound,
           U<RelocalizationService>(
               &RelocalizationService::Stub::StartRelocalization,
               [](Fixture&) { return WithSite<v1::StartRelocalizationRequest>(kUnknownId); })},
          {reloc + "Observe", "unknown session", kNotFound,
           observe([](v1::ObserveRequest& r) { r.set_session_id("s1-1-00000000"); })},
          {reloc + "Observe", "empty session id", kNotFound,
           observe([](v1::ObserveRequest& r) { r.set_session_id(""); })},
          {reloc + "Observe", "NaN odometry", kInvalid,
           observe([](v1::ObserveRequest& r) { r.set_odom_yaw_rad(kNaN); })},
          {reloc + "Observe", "inf distance", kInvalid,
           observe([](v1::ObserveRequest& r) { r.mutable_left()->set_distance_m(kInf); })},
          {reloc + "Observe", "100 KB category", kInvalid,
           observe([](v1::ObserveRequest& r) { r.mutable_right()->set_category(Huge()); })},
          {reloc + "ObserveStream", "unknown session", kNotFound,
           [](Fixture& f, grpc::ClientContext* ctx) {
             auto r = Observation(f);
             r.set_session_id("s1-1-00000000");
             return ObserveStreamOf(f, ctx, r);
           }},
          {reloc + "ObserveStream", "NaN odometry", kInvalid,
           [](Fixture& f, grpc::ClientContext* ctx) {
             auto r = Observation(f);
             r.set_odom_forward_m(kNaN);
             return ObserveStreamOf(f, ctx, r);
           }},
          {reloc + "EndRelocalization", "unknown session", kNotFound,
           U<RelocalizationService>(&RelocalizationService::Stub::EndRelocalization,
                                    [](Fixture&) {
                                      v1::EndRelocalizationRequest r;
                                      r.set_session_id("s1-1-00000000");
                                      return r;
                                    })},

          {surface + "LabelSurface", "unknown flight", kNotFound,
           label_surface([](v1::LabelSurfaceRequest& r) { r.set_flight_id(kUnknownId); })},
          {surface + "LabelSurface", "unknown class", kInvalid,
           label_surface([](v1::LabelSurfaceRequest& r) {
             r.mutable_regions(0)->set_surface_class("lava");
           })},
          {surface + "LabelSurface", "NaN vertex", kInvalid,
           label_surface([](v1::LabelSurfaceRequest& r) {
             r.mutable_regions(0)->mutable_polygon()->mutable_vertices(1)->set_x(kNaN);
           })},
          {surface + "LabelSurface", "two vertices", kInvalid,
           label_surface([](v1::LabelSurfaceRequest& r) {
             r.mutable_regions(0)->mutable_polygon()->mutable_vertices()->RemoveLast();
           })},
          {surface + "LabelSurface", "garbage raster", kInvalid,
           U<SurfaceService>(&SurfaceService::Stub::LabelSurface,
                             [](Fixture& f) {
                               auto r = WithFlight<v1::LabelSurfaceRequest>(f.flight);
                               r.set_raster(std::string(3000, 'q'));
                               return r;
                             })},
          {surface + "TrainSurfaceClassifier", "unknown site", kNotFound,
           U<SurfaceService>(
               &SurfaceService::Stub::TrainSurfaceClassifier,
               [](Fixture&) { return WithSite<v1::TrainSurfaceClassifierRequest>(kUnknownId); })},
          {surface + "TrainSurfaceClassifier", "no surface labels", kPrecondition,
           U<SurfaceService>(
               &SurfaceService::Stub::TrainSurfaceClassifier,
               [](Fixture& f) { return WithSite<v1::TrainSurfaceClassifierRequest>(f.site); })},
          {surface + "GetSurfaceModelInfo", "unknown site", kNotFound,
           U<SurfaceService>(
               &SurfaceService::Stub::GetSurfaceModelInfo,
               [](Fixture&) { return WithSite<v1::GetSurfaceModelInfoRequest>(kUnknownId); })},

          {"/digmap.v1.ExportService/Export", "unknown site", kNotFound,
           export_edit([](Fixture&, v1::ExportRequest& r) { r.set_site_id(kUnknownId); })},
          {"/digmap.v1.ExportService/Export", "unknown flight", kNotFound,
           export_edit([](Fixture&, v1::ExportRequest& r) { r.set_flight_id(kUnknownId); })},
          {"/digmap.v1.ExportService/Export", "no kind", kInvalid,
           export_edit([](Fixture&, v1::ExportRequest& r) { r.clear_raster(); })},
          {"/digmap.v1.ExportService/Export", "layer 99", kInvalid,
           export_edit([](Fixture&, v1::ExportRequest& r) {
             r.mutable_raster()->set_layer(static_cast<v1::RasterLayer>(99));
           })},
          {"/digmap.v1.ExportService/Export", "name with a path", kInvalid,
           export_edit([](Fixture&, v1::ExportRequest& r) { r.set_name("../../etc/passwd"); })},
          {"/digmap.v1.ExportService/Export", "100 KB name", kInvalid,
           export_edit([](Fixture&, v1::ExportRequest& r) { r.set_name(Huge()); })},
          {"/digmap.v1.ExportService/Export", "unknown compression", kInvalid,
           export_edit(
               [](Fixture&, v1::ExportRequest& r) { r.mutable_raster()->set_compress("RAR"); })},
          {"/digmap.v1.ExportService/Export", "negative window", kInvalid,
           export_edit([](Fixture&, v1::ExportRequest& r) {
             auto* w = r.mutable_window()->mutable_cells();
             w->set_row(-10);
             w->set_rows(-10);
             w->set_cols(5);
           })},
          {"/digmap.v1.ExportService/Export", "window off the site", kInvalid,
           export_edit([](Fixture& f, v1::ExportRequest& r) {
             auto* b = r.mutable_window()->mutable_bounds();
             b->set_min_x(f.out_x());
             b->set_max_x(f.out_x() + 10);
             b->set_min_y(f.in_y());
             b->set_max_y(f.in_y() + 10);
           })},
          {"/digmap.v1.ExportService/Export", "NaN window", kInvalid,
           export_edit([](Fixture&, v1::ExportRequest& r) {
             auto* b = r.mutable_window()->mutable_bounds();
             b->set_min_x(kNaN);
             b->set_max_x(kNaN);
           })},
          {"/digmap.v1.OperationsService/Backup", "100 KB unknown field is ignored", kOk,
           U<OperationsService>(&OperationsService::Stub::Backup,
                                [](Fixture&) { return WithUnknownField(v1::BackupRequest()); })},
      };
  return cases;
}

class BadInputTest : public ::testing::Test {
 protected:
  void SetUp() override {
    daemon_ = std::make_unique<DaemonProcess>(DIGMAPD_PATH);
    ASSERT_TRUE(daemon_->Start()) << daemon_->log();
    f_.channel = grpc::CreateChannel(daemon_->address(), grpc::InsecureChannelCredentials());
    f_.sim = SmallSimSite();
    f_.site = CreateSimSite(f_.channel, "fixture", f_.sim);
    v1::UploadFlightResponse up;
    auto st = UploadGeoTiff(f_.channel, f_.site, f_.sim.tiff, f_.sim.capture_time, &up);
    ASSERT_TRUE(st.ok()) << st.error_message();
    f_.flight = up.flight().id();
    v1::ListDetectionsResponse dets;
    ASSERT_TRUE(v1::DetectionService::NewStub(f_.channel)
                    ->ListDetections(DeadlineContext().get(),
                                     WithFlight<v1::ListDetectionsRequest>(f_.flight), &dets)
                    .ok());
    ASSERT_GT(dets.detections_size(), 0);
    f_.detection = dets.detections(0).id();
    v1::StartRelocalizationResponse session;
    st = v1::RelocalizationService::NewStub(f_.channel)
             ->StartRelocalization(DeadlineContext().get(),
                                   WithSite<v1::StartRelocalizationRequest>(f_.site), &session);
    ASSERT_TRUE(st.ok()) << st.error_message();
    f_.session = session.session_id();
  }

  std::unique_ptr<DaemonProcess> daemon_;
  Fixture f_;
};

TEST(BadInputCoverage, EveryDigmapRpcHasABadInputCase) {
  std::set<std::string> covered;
  for (const Case& c : AllCases()) covered.insert(c.method);
  const std::set<std::string> methods = DigmapV1Methods();
  EXPECT_GE(methods.size(), 35u);
  for (const std::string& m : methods) EXPECT_TRUE(covered.count(m)) << m << " has no case";
  for (const std::string& m : covered) EXPECT_TRUE(methods.count(m)) << m << " is no RPC";
}

TEST_F(BadInputTest, EveryCaseGetsItsCodeAShortMessageAndChangesNothing) {
  const std::string before = StateFingerprint(f_.channel);
  const ExportedFile dem_before = ExportFlightDem(f_.channel, f_.site, f_.flight);
  ASSERT_TRUE(dem_before.status.ok()) << dem_before.status.error_message();
  ASSERT_GT(dem_before.bytes.size(), 1000u);
  std::map<StatusCode, int> by_code;
  std::vector<std::pair<double, std::string>> slowest;
  const auto t0 = std::chrono::steady_clock::now();
  for (const Case& c : AllCases()) {
    auto ctx = DeadlineContext(30);
    const auto c0 = std::chrono::steady_clock::now();
    const grpc::Status st = c.call(f_, ctx.get());
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - c0).count();
    const std::string what = absl::StrCat(c.method, " (", c.name, "): got ", st.error_code(), " '",
                                          st.error_message().substr(0, 300), "'");
    slowest.emplace_back(seconds,
                         absl::StrCat(c.method.substr(c.method.rfind('/') + 1), " (", c.name, ")"));
    ++by_code[st.error_code()];
    if (std::getenv("DIGMAP_BAD_INPUT_VERBOSE") != nullptr) std::printf("%s\n", what.c_str());
    EXPECT_EQ(st.error_code(), c.want) << what;
    EXPECT_NE(st.error_code(), StatusCode::UNKNOWN) << what;
    EXPECT_NE(st.error_code(), StatusCode::INTERNAL) << what;
    if (!st.ok()) {
      EXPECT_FALSE(st.error_message().empty()) << what;
    }
    EXPECT_LE(st.error_message().size(), 1024u) << what;
    EXPECT_LT(seconds, 10.0) << what;
    ASSERT_TRUE(daemon_->Running()) << what << "\n" << daemon_->log();
    EXPECT_EQ(StateFingerprint(f_.channel), before) << "changed the store: " << what;
  }
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("bad_input: %zu cases in %.2f s:", AllCases().size(), total);
  for (const auto& [code, n] : by_code) std::printf(" code %d x %d", static_cast<int>(code), n);
  std::sort(slowest.rbegin(), slowest.rend());
  std::printf("; slowest:");
  for (std::size_t i = 0; i < std::min<std::size_t>(3, slowest.size()); ++i)
    std::printf(" %s %.2f s,", slowest[i].second.c_str(), slowest[i].first);
  std::printf("\n");
  EXPECT_EQ(HealthCheck(f_.channel, ""), "SERVING");
  const ExportedFile dem_after = ExportFlightDem(f_.channel, f_.site, f_.flight);
  ASSERT_TRUE(dem_after.status.ok()) << dem_after.status.error_message();
  EXPECT_TRUE(dem_after.bytes == dem_before.bytes) << "the fixture flight's DEM changed";
  // And it still takes a good upload.
  v1::UploadFlightResponse up;
  const grpc::Status st =
      UploadGeoTiff(f_.channel, f_.site, DistinctTiff(f_.sim, 3), "2024-07-01T08:00:00Z", &up);
  EXPECT_TRUE(st.ok()) << st.error_message();
  // The fingerprint does see a stored flight (so its equality above means something).
  EXPECT_NE(StateFingerprint(f_.channel), before);
  EXPECT_EQ(daemon_->log().find("INTERNAL"), std::string::npos);
  EXPECT_EQ(daemon_->Stop(SIGTERM), 0) << daemon_->log();
}

}  // namespace
}  // namespace digmap::server
