// SurfaceService: request conversion, core label rasterization, SiteState calls.
#include "server/surface_service.h"

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/common/surface_class.h"
#include "core/sitemap/surface_labels.h"
#include "server/convert.h"
#include "server/status_util.h"

namespace digmap::server {
namespace {

constexpr std::int64_t kMaxLabelVertices = 100000;

void FillInfo(std::int64_t site_id, const ActiveSurfaceModel& m, v1::SurfaceModelInfo* out) {
  out->set_site_id(site_id);
  out->set_site_model(m.site_model);
  out->set_description(m.description);
  for (const auto& n : m.model->class_names()) out->add_class_names(n);
  out->set_trained_cells(m.model->trained_cells());
}

}  // namespace

grpc::Status SurfaceService::LabelSurface(grpc::ServerContext* context,
                                          const v1::LabelSurfaceRequest* request,
                                          v1::LabelSurfaceResponse* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  auto run = [&]() -> absl::Status {
    DIGMAP_ASSIGN_OR_RETURN(const FlightRecord flight, sites_.GetFlight(request->flight_id()));
    if (request->regions().empty() && request->raster().empty()) {
      DIGMAP_RETURN_IF_ERROR(sites_.LabelSurface(flight.id, nullptr));
      response->mutable_cells_per_class()->Resize(kNumSurfaceClasses, 0);
      return absl::OkStatus();
    }
    std::int64_t vertices = 0;
    for (const auto& r : request->regions()) vertices += r.polygon().vertices_size();
    if (vertices > kMaxLabelVertices) {
      return absl::InvalidArgumentError(
          absl::StrCat("regions have ", vertices, " vertices in all; at most ", kMaxLabelVertices));
    }
    std::vector<sitemap::SurfaceRegion> regions;
    for (int k = 0; k < request->regions_size(); ++k) {
      DIGMAP_ASSIGN_OR_RETURN(auto region,
                              FromProto(request->regions(k), absl::StrCat("regions[", k, "]")));
      regions.push_back(std::move(region));
    }
    DIGMAP_ASSIGN_OR_RETURN(auto site, sites_.Get(flight.site_id));
    DIGMAP_ASSIGN_OR_RETURN(
        const sitemap::SurfaceLabels labels,
        sitemap::RasterizeSurfaceLabels(site->site.grid, regions, request->raster()));
    DIGMAP_RETURN_IF_ERROR(sites_.LabelSurface(flight.id, &labels.labels));
    response->set_labelled_cells(labels.total);
    for (const std::int64_t n : labels.per_class) response->add_cells_per_class(n);
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

grpc::Status SurfaceService::TrainSurfaceClassifier(
    grpc::ServerContext* context, const v1::TrainSurfaceClassifierRequest* request,
    v1::SurfaceModelInfo* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  if (auto st = Admit(memory_, "training a surface model"); !st.ok()) return ToGrpc(st);
  const CallWatcher::Watch call = calls_.Begin(context);
  auto trained = sites_.TrainSurfaceModel(request->site_id(), call.token());
  if (!trained.ok()) return ToGrpc(trained.status());
  FillInfo(request->site_id(), trained->model, response);
  const surface::SurfaceConfusion& held_out = trained->training.held_out;
  response->set_labelled_flights(trained->training.flights);
  response->set_held_out_accuracy(held_out.accuracy());
  response->set_held_out_mean_iou(held_out.mean_iou());
  for (int c = 0; c < held_out.num_classes(); ++c) {
    auto* s = response->add_classes();
    s->set_surface_class(std::string(SurfaceClassName(static_cast<SurfaceClass>(c))));
    s->set_labelled_cells(held_out.label_cells(c));
    s->set_iou(held_out.iou(c));
  }
  response->set_reclassified_flight_id(trained->reclassified_flight_id);
  return grpc::Status::OK;
}

grpc::Status SurfaceService::GetSurfaceModelInfo(grpc::ServerContext* context,
                                                 const v1::GetSurfaceModelInfoRequest* request,
                                                 v1::SurfaceModelInfo* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  auto active = sites_.SurfaceModel(request->site_id());
  if (!active.ok()) return ToGrpc(active.status());
  FillInfo(request->site_id(), *active, response);
  return grpc::Status::OK;
}

}  // namespace digmap::server
