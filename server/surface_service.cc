// SurfaceService: operator surface labels and the site's colour+depth model.
#include "server/surface_service.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/common/status_macros.h"
#include "core/grid/geometry.h"
#include "core/io/dem_reader.h"
#include "core/pipeline/surface_training.h"
#include "core/surface/scores.h"
#include "server/call_context.h"
#include "server/convert.h"
#include "server/status_util.h"

namespace digmap::server {
namespace {

constexpr std::int64_t kMaxLabelVertices = 100000;

absl::Status NoOrthophotoError(std::int64_t flight_id) {
  return absl::FailedPreconditionError(absl::StrCat(
      "flight ", flight_id,
      " has no stored orthophoto (uploaded without one, or before digmapd kept them)"));
}

// A flight's orthophoto as uploaded, on the site grid. FAILED_PRECONDITION when it had none.
absl::StatusOr<io::OrthophotoRaster> StoredOrthophoto(Store& store, const SiteGrid& grid,
                                                      std::int64_t flight_id) {
  DIGMAP_ASSIGN_OR_RETURN(auto bytes, store.LoadOrthophoto(flight_id));
  if (!bytes) return NoOrthophotoError(flight_id);
  io::DemReadOptions opts;
  opts.max_site_cells = grid.num_cells();
  auto ortho = io::ReadOrthophotoFromBuffer(*bytes, grid, opts);
  if (!ortho.ok()) {
    return absl::DataLossError(
        absl::StrCat("stored orthophoto of flight ", flight_id, ": ", ortho.status().message()));
  }
  return ortho;
}

// What training reads of one labelled flight.
struct LabelledSurface {
  std::int64_t flight_id = 0;
  io::OrthophotoRaster ortho;
  Layer height;                      // above ground [m]
  std::vector<std::uint8_t> labels;  // class index, or surface::kUndefined
  [[nodiscard]] surface::ColourDepthImage Image() const {
    return {ortho.rows, ortho.cols, ortho.rgb, &height};
  }
};

absl::StatusOr<LabelledSurface> LoadLabelledSurface(Store& store, const SiteGrid& grid,
                                                    std::int64_t flight_id, const Layer& labels) {
  LabelledSurface out;
  out.flight_id = flight_id;
  DIGMAP_ASSIGN_OR_RETURN(out.ortho, StoredOrthophoto(store, grid, flight_id));
  DIGMAP_ASSIGN_OR_RETURN(auto layers, store.LoadLayers(flight_id));
  DIGMAP_ASSIGN_OR_RETURN(out.height, HeightAboveGround(layers));
  out.labels.assign(static_cast<std::size_t>(grid.num_cells()), surface::kUndefined);
  for (std::int64_t i = 0; i < grid.num_cells(); ++i) {
    const float v = labels.data()[i];
    if (std::isfinite(v) && out.ortho.covered[i]) out.labels[i] = static_cast<std::uint8_t>(v);
  }
  return out;
}

absl::StatusOr<surface::ColourDepthClassifier> TrainOn(
    const std::vector<const LabelledSurface*>& flights) {
  DIGMAP_ASSIGN_OR_RETURN(auto model,
                          surface::ColourDepthClassifier::Create(surface::ColourDepthParams{},
                                                                 pipeline::SurfaceClassNames()));
  for (const LabelledSurface* f : flights)
    DIGMAP_RETURN_IF_ERROR(model.Train(f->Image(), f->labels));
  return model;
}

void FillInfo(std::int64_t site_id, const ActiveSurfaceModel& m, v1::SurfaceModelInfo* out) {
  out->set_site_id(site_id);
  out->set_site_model(m.site_model);
  out->set_description(m.description);
  for (const auto& n : m.model->class_names()) out->add_class_names(n);
  out->set_trained_cells(m.model->trained_cells());
}

}  // namespace

grpc::Status SurfaceService::LabelSurface(grpc::ServerContext* /*context*/,
                                          const v1::LabelSurfaceRequest* request,
                                          v1::LabelSurfaceResponse* response) {
  auto run = [&]() -> absl::Status {
    DIGMAP_ASSIGN_OR_RETURN(const FlightRecord flight, store_.GetFlight(request->flight_id()));
    DIGMAP_ASSIGN_OR_RETURN(const SiteRecord site, store_.GetSite(flight.site_id));
    DIGMAP_ASSIGN_OR_RETURN(const bool has_ortho, store_.HasOrthophoto(flight.id));
    if (!has_ortho) return NoOrthophotoError(flight.id);
    const auto& names = pipeline::SurfaceClassNames();
    const int num_classes = static_cast<int>(names.size());
    if (request->regions().empty() && request->raster().empty()) {
      DIGMAP_RETURN_IF_ERROR(store_.SetSurfaceLabels(flight.id, nullptr));
      response->mutable_cells_per_class()->Resize(num_classes, 0);
      spdlog::info("flight {}: surface labels removed", flight.id);
      return absl::OkStatus();
    }
    std::int64_t vertices = 0;
    for (const auto& r : request->regions()) vertices += r.polygon().vertices_size();
    if (vertices > kMaxLabelVertices) {
      return absl::InvalidArgumentError(
          absl::StrCat("regions have ", vertices, " vertices in all; at most ", kMaxLabelVertices));
    }
    const SiteGrid& grid = site.grid;
    Layer labels(grid.rows, grid.cols);
    for (int k = 0; k < request->regions_size(); ++k) {
      const auto& r = request->regions(k);
      const auto it = std::find(names.begin(), names.end(), r.surface_class());
      if (it == names.end()) {
        return absl::InvalidArgumentError(
            absl::StrCat("regions[", k, "].surface_class '", r.surface_class(),
                         "' is not one of: ", absl::StrJoin(names, ", ")));
      }
      const std::string field = absl::StrCat("regions[", k, "].polygon");
      DIGMAP_ASSIGN_OR_RETURN(Polygon polygon, FromProto(r.polygon(), field.c_str()));
      if (polygon.empty()) {
        return absl::InvalidArgumentError(
            absl::StrCat(field, ": a polygon needs at least 3 vertices"));
      }
      const float value = static_cast<float>(it - names.begin());
      ForEachCellInPolygon(grid, polygon, [&](std::int64_t i) { labels.data()[i] = value; });
    }
    if (!request->raster().empty()) {
      const std::string& raster = request->raster();
      if (static_cast<std::int64_t>(raster.size()) != grid.num_cells()) {
        return absl::InvalidArgumentError(absl::StrCat("raster has ", raster.size(),
                                                       " bytes; the site grid has ", grid.rows,
                                                       " x ", grid.cols, " cells"));
      }
      for (std::int64_t i = 0; i < grid.num_cells(); ++i) {
        const auto v = static_cast<std::uint8_t>(raster[i]);
        if (v == surface::kUndefined) continue;
        if (v >= num_classes) {
          const CellIndex c = grid.FromLinear(i);
          return absl::InvalidArgumentError(
              absl::StrCat("raster cell (", c.row, ", ", c.col, ") holds ", v,
                           ": neither a class index (< ", num_classes, ") nor 255"));
        }
        labels.data()[i] = static_cast<float>(v);
      }
    }
    std::vector<std::int64_t> per_class(num_classes, 0);
    std::int64_t total = 0;
    for (std::int64_t i = 0; i < labels.size(); ++i) {
      const float v = labels.data()[i];
      if (std::isnan(v)) continue;
      ++per_class[static_cast<int>(v)];
      ++total;
    }
    if (total == 0) return absl::InvalidArgumentError("the labels cover no cell of the site");
    DIGMAP_RETURN_IF_ERROR(store_.SetSurfaceLabels(flight.id, &labels));
    response->set_labelled_cells(total);
    for (const std::int64_t n : per_class) response->add_cells_per_class(n);
    spdlog::info("flight {}: {} cells of surface labels", flight.id, total);
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

grpc::Status SurfaceService::TrainSurfaceClassifier(
    grpc::ServerContext* context, const v1::TrainSurfaceClassifierRequest* request,
    v1::SurfaceModelInfo* response) {
  auto run = [&]() -> absl::Status {
    const CancelToken cancel = TokenFor(context);
    DIGMAP_ASSIGN_OR_RETURN(auto snap, FindSite(registry_, request->site_id()));
    std::lock_guard lock(train_mu_);
    const auto t0 = std::chrono::steady_clock::now();
    const SiteGrid& grid = snap->site.grid;
    std::vector<LabelledSurface> flights;
    for (const FlightRecord& f : snap->flights) {
      DIGMAP_ASSIGN_OR_RETURN(auto labels, store_.LoadSurfaceLabels(f.id));
      if (!labels) continue;
      DIGMAP_RETURN_IF_ERROR(cancel.Check());
      DIGMAP_ASSIGN_OR_RETURN(auto loaded, LoadLabelledSurface(store_, grid, f.id, *labels));
      flights.push_back(std::move(loaded));
    }
    if (flights.size() < 2) {
      return absl::FailedPreconditionError(
          absl::StrCat("training needs surface labels on at least 2 flights; site ", snap->site.id,
                       " has ", flights.size()));
    }
    // Each labelled flight held out once: the model of the others classifies it.
    const auto& names = pipeline::SurfaceClassNames();
    surface::SurfaceConfusion confusion(static_cast<int>(names.size()));
    for (std::size_t test = 0; test < flights.size(); ++test) {
      DIGMAP_RETURN_IF_ERROR(cancel.Check());
      std::vector<const LabelledSurface*> train;
      for (std::size_t k = 0; k < flights.size(); ++k) {
        if (k != test) train.push_back(&flights[k]);
      }
      DIGMAP_ASSIGN_OR_RETURN(auto fold, TrainOn(train));
      DIGMAP_ASSIGN_OR_RETURN(auto predicted, fold.Classify(flights[test].Image()));
      DIGMAP_RETURN_IF_ERROR(confusion.Add(predicted, flights[test].labels));
    }
    std::vector<const LabelledSurface*> all;
    for (const auto& f : flights) all.push_back(&f);
    DIGMAP_ASSIGN_OR_RETURN(auto model, TrainOn(all));
    const std::string description =
        absl::StrCat("site: ", model.trained_cells(), " labelled cells of ", flights.size(),
                     " flights; held out one flight at a time: accuracy ",
                     absl::StrFormat("%.3f", confusion.accuracy()), ", mean IoU ",
                     absl::StrFormat("%.3f", confusion.mean_iou()));
    DIGMAP_ASSIGN_OR_RETURN(
        const ActiveSurfaceModel active,
        surface_models_.SetSiteModel(snap->site.id, std::move(model), description));
    FillInfo(snap->site.id, active, response);
    response->set_labelled_flights(static_cast<int>(flights.size()));
    response->set_held_out_accuracy(confusion.accuracy());
    response->set_held_out_mean_iou(confusion.mean_iou());
    for (int c = 0; c < confusion.num_classes(); ++c) {
      auto* s = response->add_classes();
      s->set_surface_class(names[c]);
      s->set_labelled_cells(confusion.label_cells(c));
      s->set_iou(confusion.iou(c));
    }
    // The latest flight's surface by the new model: stored, then published.
    std::lock_guard site_lock(site_mutex_(snap->site.id));
    auto current = registry_.Get(snap->site.id);
    if (!current) return absl::NotFoundError("site was deleted");
    if (current->latest) {
      const std::int64_t latest_id = current->latest->flight_id;
      auto ortho = StoredOrthophoto(store_, grid, latest_id);
      if (ortho.ok()) {
        DIGMAP_ASSIGN_OR_RETURN(auto layers, store_.LoadLayers(latest_id));
        DIGMAP_ASSIGN_OR_RETURN(const Layer height, HeightAboveGround(layers));
        DIGMAP_ASSIGN_OR_RETURN(Layer surface, pipeline::ClassifySurface(*active.model, ortho->rgb,
                                                                         ortho->covered, height));
        DIGMAP_RETURN_IF_ERROR(
            store_.ReplaceFlightLayer(latest_id, flight_layers::kSurface, surface));
        DIGMAP_ASSIGN_OR_RETURN(
            auto next, models_.LatestSurfaceReplaced(*current, latest_id, std::move(surface)));
        registry_.Publish(std::move(next));
        response->set_reclassified_flight_id(latest_id);
      } else if (!absl::IsFailedPrecondition(ortho.status())) {
        return ortho.status();
      }
    }
    spdlog::info("site {}: surface model trained in {:.2f} s ({})", snap->site.id,
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
                 description);
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

grpc::Status SurfaceService::GetSurfaceModelInfo(grpc::ServerContext* /*context*/,
                                                 const v1::GetSurfaceModelInfoRequest* request,
                                                 v1::SurfaceModelInfo* response) {
  auto run = [&]() -> absl::Status {
    DIGMAP_ASSIGN_OR_RETURN(auto snap, FindSite(registry_, request->site_id()));
    DIGMAP_ASSIGN_OR_RETURN(const ActiveSurfaceModel active, surface_models_.Get(snap->site.id));
    FillInfo(snap->site.id, active, response);
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

}  // namespace digmap::server
