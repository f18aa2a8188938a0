// SemanticMapService.
#include "server/semantic_map_service.h"

#include <cmath>
#include <opencv2/core.hpp>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/pipeline/surface_training.h"
#include "core/render/site_image.h"
#include "server/call_context.h"
#include "server/convert.h"
#include "server/status_util.h"

namespace digmap::server {
namespace {

absl::Status CheckOptions(const v1::FusionOptions& o) {
  if (o.window_days() < 0) return absl::InvalidArgumentError("window_days must be >= 0");
  if (!std::isfinite(o.half_life_days()) || o.half_life_days() < 0) {
    return absl::InvalidArgumentError("half_life_days must be finite and >= 0");
  }
  if (!std::isfinite(o.region_threshold()) || o.region_threshold() < 0 ||
      o.region_threshold() > 1) {
    return absl::InvalidArgumentError("region_threshold must be in [0, 1] (0 = default)");
  }
  return absl::OkStatus();
}

std::vector<render::ClassRegion> RegionsOf(const fuse::SemanticMap& map) {
  std::vector<render::ClassRegion> out;
  for (const auto& r : map.regions) out.push_back({r.object_class, r.outline});
  return out;
}

}  // namespace

absl::StatusOr<std::shared_ptr<const fuse::SemanticMap>> SemanticMapService::MapFor(
    const SiteSnapshot& snap, const v1::FusionOptions& options, const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(CheckOptions(options));
  if (!snap.semantic) {
    return absl::FailedPreconditionError(
        absl::StrCat("site ", snap.site.id, " has no processed flight yet"));
  }
  if (options.window_days() == 0 && options.half_life_days() == 0 &&
      options.region_threshold() == 0) {
    return snap.semantic;
  }
  fuse::FusionParams fusion = params_.fusion;
  fusion.window_days = options.window_days();
  fusion.half_life_days = options.half_life_days();
  fuse::RegionParams regions = params_.regions;
  if (options.region_threshold() > 0) regions.threshold = options.region_threshold();
  DIGMAP_ASSIGN_OR_RETURN(auto fused, fuse::FusedMap::Create(snap.site.grid, fusion));
  for (const auto& f : snap.flights) {
    DIGMAP_ASSIGN_OR_RETURN(const double days, CaptureTimeDays(f.capture_time));
    DIGMAP_ASSIGN_OR_RETURN(auto detections, store_.LoadDetections(f.id));
    DIGMAP_RETURN_IF_ERROR(fused.AddDay(static_cast<int>(f.id), days, detections, cancel));
  }
  DIGMAP_ASSIGN_OR_RETURN(auto map, fuse::BuildSemanticMap(fused, regions, cancel));
  return std::make_shared<const fuse::SemanticMap>(std::move(map));
}

grpc::Status SemanticMapService::GetSemanticMap(grpc::ServerContext* context,
                                                const v1::GetSemanticMapRequest* request,
                                                v1::GetSemanticMapResponse* response) {
  auto run = [&]() -> absl::Status {
    DIGMAP_ASSIGN_OR_RETURN(auto snap, FindSite(registry_, request->site_id()));
    DIGMAP_ASSIGN_OR_RETURN(auto map, MapFor(*snap, request->options(), TokenFor(context)));
    std::vector<bool> wanted(kNumObjectClasses, request->classes().empty());
    for (int c : request->classes()) {
      DIGMAP_ASSIGN_OR_RETURN(const ObjectClass cls,
                              FromProto(static_cast<v1::ObjectClass>(c), "classes"));
      wanted[ToIndex(cls)] = true;
    }
    response->set_days_used(map->num_days);
    for (const auto& r : map->regions) {
      if (!wanted[ToIndex(r.object_class)]) continue;
      auto* out = response->add_regions();
      out->set_object_class(ToProto(r.object_class));
      *out->mutable_polygon() = ToProto(r.outline);
      out->set_area_m2(r.area_m2);
      out->set_mean_potential(r.mean_potential);
      out->set_max_potential(r.max_potential);
      out->set_days_observed(r.days_observed);
    }
    const std::int64_t budget =
        request->max_field_pixels() > 0 ? request->max_field_pixels() : 4 << 20;
    const SiteGrid& g = snap->site.grid;
    int scale = 1;
    while (static_cast<std::int64_t>((g.rows + scale - 1) / scale) *
               ((g.cols + scale - 1) / scale) >
           budget) {
      ++scale;
    }
    const int rows = (g.rows + scale - 1) / scale, cols = (g.cols + scale - 1) / scale;
    if (request->with_surface() && snap->latest && !snap->latest->surface.empty()) {
      const Layer& surface = snap->latest->surface;
      auto* out = response->mutable_surface();
      out->set_flight_id(snap->latest->flight_id);
      for (const auto& name : pipeline::SurfaceClassNames()) out->add_class_names(name);
      out->set_rows(rows);
      out->set_cols(cols);
      out->set_scale(scale);
      std::string bytes(static_cast<std::size_t>(rows) * cols, '\xff');
      for (int r = 0; r < rows; ++r) {
        for (int c = 0; c < cols; ++c) {
          const float v = surface.at(r * scale, c * scale);
          if (!std::isnan(v)) bytes[static_cast<std::size_t>(r) * cols + c] = static_cast<char>(v);
        }
      }
      out->set_classes(std::move(bytes));
    }
    if (request->field_format() == v1::GetSemanticMapRequest::FIELD_FORMAT_NONE) {
      return absl::OkStatus();
    }
    for (ObjectClass c : kAllObjectClasses) {
      if (!wanted[ToIndex(c)]) continue;
      const fuse::FusedField& field = map->field(c);
      // Max over each scale x scale block: a small area stays visible when downsampled.
      cv::Mat u8(rows, cols, CV_8UC1, cv::Scalar(0));
      for (int r = 0; r < g.rows; ++r) {
        auto* out = u8.ptr<std::uint8_t>(r / scale);
        for (int col = 0; col < g.cols; ++col) {
          const auto v = static_cast<std::uint8_t>(
              std::lround(255.0f * std::clamp(field.At(r, col), 0.0f, 1.0f)));
          std::uint8_t& o = out[col / scale];
          if (v > o) o = v;
        }
      }
      auto* f = response->add_fields();
      f->set_object_class(ToProto(c));
      f->set_rows(rows);
      f->set_cols(cols);
      f->set_scale(scale);
      if (request->field_format() == v1::GetSemanticMapRequest::FIELD_FORMAT_PNG) {
        DIGMAP_ASSIGN_OR_RETURN(auto png, render::EncodePng(u8));
        f->set_png(std::string(png.begin(), png.end()));
      } else {
        f->set_values_u8(std::string(reinterpret_cast<const char*>(u8.data), u8.total()));
      }
    }
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

grpc::Status SemanticMapService::RenderMap(grpc::ServerContext* context,
                                           const v1::RenderMapRequest* request,
                                           v1::RenderMapResponse* response) {
  auto run = [&]() -> absl::Status {
    DIGMAP_ASSIGN_OR_RETURN(auto snap, FindSite(registry_, request->site_id()));
    DIGMAP_ASSIGN_OR_RETURN(auto map, MapFor(*snap, request->options(), TokenFor(context)));
    if (!snap->latest || snap->latest->elevation.empty()) {
      return absl::FailedPreconditionError("the latest flight has no elevation layer");
    }
    if (request->max_pixels() < 0) return absl::InvalidArgumentError("max_pixels must be >= 0");
    render::SiteImage image;
    image.grid = &snap->site.grid;
    image.elevation = &snap->latest->elevation;
    image.regions = RegionsOf(*map);
    if (request->with_detections()) image.detections = &snap->latest->detections;
    if (!snap->latest->surface.empty()) {
      image.surface = &snap->latest->surface;
      image.road_class = static_cast<float>(pipeline::kRoadSurface);
    }
    if (request->poses_size() > 100 || request->paths_size() > 10) {
      return absl::InvalidArgumentError("at most 100 poses and 10 paths can be drawn");
    }
    for (const auto& p : request->poses()) {
      DIGMAP_ASSIGN_OR_RETURN(const WorldPoint c, FromProto(p.center(), "poses.center"));
      if (!std::isfinite(p.length()) || !std::isfinite(p.width()) || !std::isfinite(p.yaw())) {
        return absl::InvalidArgumentError("poses: length, width and yaw must be finite");
      }
      image.poses.push_back({c, p.length(), p.width(), p.yaw()});
    }
    for (const auto& path : request->paths()) {
      render::DrawnPath drawn;
      for (const auto& pt : path.points()) {
        DIGMAP_ASSIGN_OR_RETURN(const WorldPoint w, FromProto(pt, "paths.points"));
        drawn.points.push_back(w);
      }
      drawn.label = path.label();
      drawn.color = path.semantic() ? render::Rgb{0, 230, 80} : render::Rgb{255, 255, 255};
      image.paths.push_back(std::move(drawn));
    }
    const cv::Mat img = render::RenderSiteImage(
        image, request->max_pixels() > 0 ? request->max_pixels() : std::int64_t{16} << 20);
    DIGMAP_ASSIGN_OR_RETURN(auto png, render::EncodePng(img));
    response->set_png(std::string(png.begin(), png.end()));
    response->set_width(img.cols);
    response->set_height(img.rows);
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

}  // namespace digmap::server
