// Helpers shared by the reliability tests and the load bench (tests/reliability): typed
// unary calls built from a stub's method, requests naming a site or flight, a simulated
// site, a fingerprint of everything a client can observe of the store, and a flight's DEM
// as exported.
#pragma once

#include <grpcpp/grpcpp.h>

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "digmap/v1/detection.grpc.pb.h"
#include "digmap/v1/export.grpc.pb.h"
#include "digmap/v1/flight.grpc.pb.h"
#include "digmap/v1/reloc.grpc.pb.h"
#include "digmap/v1/semantic_map.grpc.pb.h"
#include "digmap/v1/site.grpc.pb.h"
#include "digmap/v1/surface.grpc.pb.h"
#include "tests/server/daemon_process.h"
#include "tests/server/sim_site.h"

namespace digmap::server {

template <class Req>
Req WithSite(std::int64_t id) {
  Req r;
  r.set_site_id(id);
  return r;
}
template <class Req>
Req WithFlight(std::int64_t id) {
  Req r;
  r.set_flight_id(id);
  return r;
}

// A call on a fixture `F` (which has a `channel`): one unary RPC whose request `make` builds.
template <class F>
using FixtureCall = std::function<grpc::Status(F&, grpc::ClientContext*)>;

template <class F, class Stub, class Req, class Resp>
FixtureCall<F> Unary(std::unique_ptr<Stub> (*new_stub)(
                         const std::shared_ptr<grpc::ChannelInterface>&, const grpc::StubOptions&),
                     grpc::Status (Stub::*rpc)(grpc::ClientContext*, const Req&, Resp*),
                     std::function<Req(F&)> make) {
  return [=](F& f, grpc::ClientContext* ctx) {
    auto stub = new_stub(f.channel, grpc::StubOptions());
    Resp resp;
    return ((*stub).*rpc)(ctx, make(f), &resp);
  };
}

// A fresh directory under /tmp (named from `prefix`), removed with everything in it when
// this goes out of scope, failed assertions included.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& prefix) {
    std::string tmpl = "/tmp/" + prefix + "_XXXXXX";
    path_ = mkdtemp(tmpl.data());
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  [[nodiscard]] const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// The 60 m simulated site and its first day (made once per process).
inline const SimSite& SmallSimSite() {
  static const SimSite* site = new SimSite(MakeSimSite(60.0));
  return *site;
}

// A context factory: each call's context (deadline, credentials).
using ContextFn = std::function<std::unique_ptr<grpc::ClientContext>()>;
inline std::unique_ptr<grpc::ClientContext> DefaultContext() { return DeadlineContext(60); }

// CreateSite for `sim`'s grid and entrance; the new site's id (0 and a test failure if refused).
inline std::int64_t CreateSimSite(const std::shared_ptr<grpc::Channel>& channel,
                                  const std::string& name, const SimSite& sim,
                                  const ContextFn& ctx = DefaultContext) {
  digmap::v1::Site site;
  auto st = digmap::v1::SiteService::NewStub(channel)->CreateSite(
      ctx().get(), SiteRequest(name, sim.grid, sim.entrance.position, sim.entrance.yaw), &site);
  EXPECT_TRUE(st.ok()) << st.error_message();
  return site.id();
}

// Everything a client sees of what a mutating call could change, as text: the sites; per
// site its flights, models, surface model and sparse map file; per flight its detections
// with labels and classes. Equal fingerprints: nothing observable changed.
inline std::string StateFingerprint(const std::shared_ptr<grpc::Channel>& channel,
                                    const ContextFn& ctx = DefaultContext) {
  namespace v1 = digmap::v1;
  std::string out;
  v1::ListSitesResponse sites;
  absl::StrAppend(
      &out, "sites ",
      v1::SiteService::NewStub(channel)->ListSites(ctx().get(), {}, &sites).error_code(), "|");
  auto flights_stub = v1::FlightService::NewStub(channel);
  auto detections_stub = v1::DetectionService::NewStub(channel);
  for (const auto& s : sites.sites()) {
    absl::StrAppend(&out, "\nsite ", s.ShortDebugString());
    v1::ListFlightsResponse flights;
    absl::StrAppend(
        &out, "\n flights ",
        flights_stub->ListFlights(ctx().get(), WithSite<v1::ListFlightsRequest>(s.id()), &flights)
            .error_code());
    for (const auto& fl : flights.flights()) {
      absl::StrAppend(&out, "\n  flight ", fl.id(), " ", fl.capture_time(), " ", fl.content_hash(),
                      " state ", fl.state(), " dets ", fl.num_detections(), " ", fl.error(), " |");
      v1::ListDetectionsResponse dets;
      (void)detections_stub->ListDetections(ctx().get(),
                                            WithFlight<v1::ListDetectionsRequest>(fl.id()), &dets);
      for (const auto& d : dets.detections())
        absl::StrAppend(&out, d.id(), "=", d.label(), "/", d.object_class(), ",");
    }
    v1::ListModelsResponse models;
    (void)detections_stub->ListModels(ctx().get(), WithSite<v1::ListModelsRequest>(s.id()),
                                      &models);
    absl::StrAppend(&out, "\n models ", models.active_model_id(), ":", models.models_size());
    v1::SurfaceModelInfo surface;
    (void)v1::SurfaceService::NewStub(channel)->GetSurfaceModelInfo(
        ctx().get(), WithSite<v1::GetSurfaceModelInfoRequest>(s.id()), &surface);
    absl::StrAppend(&out, "\n surface ", surface.ShortDebugString());
    v1::ExportSparseMapResponse map;
    const auto map_st = v1::RelocalizationService::NewStub(channel)->ExportSparseMap(
        ctx().get(), WithSite<v1::GetSparseMapRequest>(s.id()), &map);
    absl::StrAppend(&out, "\n map ", map_st.error_code(), " ", map.map_file().size(), " ",
                    std::hash<std::string>()(map.map_file()));
  }
  return out;
}

// Flight `flight`'s DEM as an uncompressed GeoTIFF export (all chunks), or the error.
struct ExportedFile {
  grpc::Status status;
  std::string bytes;
};
inline ExportedFile ExportFlightDem(const std::shared_ptr<grpc::Channel>& channel,
                                    std::int64_t site, std::int64_t flight,
                                    const ContextFn& ctx = DefaultContext) {
  digmap::v1::ExportRequest req;
  req.set_site_id(site);
  req.set_flight_id(flight);
  req.mutable_raster()->set_layer(digmap::v1::RASTER_LAYER_DEM);
  req.mutable_raster()->set_compress("NONE");
  auto c = ctx();
  auto reader = digmap::v1::ExportService::NewStub(channel)->Export(c.get(), req);
  ExportedFile out;
  digmap::v1::ExportChunk chunk;
  while (reader->Read(&chunk)) out.bytes += chunk.data();
  out.status = reader->Finish();
  return out;
}

// `sim`'s day made a distinct upload by `k` trailing zero bytes (GeoTIFF readers ignore
// them; the content hash differs, so it is a new flight, not a duplicate).
inline std::string DistinctTiff(const SimSite& sim, int k) {
  std::string tiff = sim.tiff;
  tiff.append(static_cast<std::size_t>(k), '\0');
  return tiff;
}

}  // namespace digmap::server
