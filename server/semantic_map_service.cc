// SemanticMapService.
#include "server/semantic_map_service.h"

#include <cmath>
#include <opencv2/core.hpp>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/common/surface_class.h"
#include "core/render/site_image.h"
#include "core/sitemap/views.h"
#include "server/convert.h"
#include "server/status_util.h"

namespace digmap::server {
namespace {

std::vector<render::ClassRegion> RegionsOf(const fuse::SemanticMap& map) {
  std::vector<render::ClassRegion> out;
  for (const auto& r : map.regions) out.push_back({r.object_class, r.outline});
  return out;
}

}  // namespace

absl::StatusOr<FusionOverrides> FusionOverridesOf(const v1::FusionOptions& o) {
  if (o.window_days() < 0) return absl::InvalidArgumentError("window_days must be >= 0");
  if (!std::isfinite(o.half_life_days()) || o.half_life_days() < 0) {
    return absl::InvalidArgumentError("half_life_days must be finite and >= 0");
  }
  if (!std::isfinite(o.region_threshold()) || o.region_threshold() < 0 ||
      o.region_threshold() > 1) {
    return absl::InvalidArgumentError("region_threshold must be in [0, 1] (0 = default)");
  }
  return FusionOverrides{o.window_days(), o.half_life_days(), o.region_threshold()};
}

absl::StatusOr<std::pair<std::shared_ptr<const SiteSnapshot>,
                         std::shared_ptr<const fuse::SemanticMap>>>
MapFor(const SiteState& sites, std::int64_t site_id, const v1::FusionOptions& options,
       const CancelToken& cancel) {
  DIGMAP_ASSIGN_OR_RETURN(const FusionOverrides overrides, FusionOverridesOf(options));
  return sites.SemanticMap(site_id, overrides, cancel);
}

grpc::Status SemanticMapService::GetSemanticMap(grpc::ServerContext* context,
                                                const v1::GetSemanticMapRequest* request,
                                                v1::GetSemanticMapResponse* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  const CallWatcher::Watch call = calls_.Begin(context);
  auto run = [&]() -> absl::Status {
    if (request->max_field_pixels() < 0) {
      return absl::InvalidArgumentError("max_field_pixels must be >= 0 (0 = 4M)");
    }
    std::vector<bool> wanted(kNumObjectClasses, request->classes().empty());
    for (int c : request->classes()) {
      DIGMAP_ASSIGN_OR_RETURN(const ObjectClass cls,
                              FromProto(static_cast<v1::ObjectClass>(c), "classes"));
      wanted[ToIndex(cls)] = true;
    }
    DIGMAP_ASSIGN_OR_RETURN(auto found,
                            MapFor(sites_, request->site_id(), request->options(), call.token()));
    const auto& [snap, map] = found;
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
    const sitemap::ViewSize view = sitemap::ViewFor(snap->site.grid, request->max_field_pixels());
    if (request->with_surface() && snap->latest && !snap->latest->surface.empty()) {
      auto* out = response->mutable_surface();
      out->set_flight_id(snap->latest->flight_id);
      for (const auto name : SurfaceClassNames()) out->add_class_names(std::string(name));
      out->set_rows(view.rows);
      out->set_cols(view.cols);
      out->set_scale(view.scale);
      const std::vector<std::uint8_t> classes = sitemap::ClassView(snap->latest->surface, view);
      out->set_classes(std::string(classes.begin(), classes.end()));
    }
    if (request->field_format() == v1::GetSemanticMapRequest::FIELD_FORMAT_NONE) {
      return absl::OkStatus();
    }
    for (ObjectClass c : kAllObjectClasses) {
      if (!wanted[ToIndex(c)]) continue;
      std::vector<std::uint8_t> u8 = sitemap::FieldView(map->field(c), view);
      auto* f = response->add_fields();
      f->set_object_class(ToProto(c));
      f->set_rows(view.rows);
      f->set_cols(view.cols);
      f->set_scale(view.scale);
      if (request->field_format() == v1::GetSemanticMapRequest::FIELD_FORMAT_PNG) {
        DIGMAP_ASSIGN_OR_RETURN(auto png,
                                render::EncodePng(cv::Mat(view.rows, view.cols, CV_8UC1, u8.data())));
        f->set_png(std::string(png.begin(), png.end()));
      } else {
        f->set_values_u8(std::string(u8.begin(), u8.end()));
      }
    }
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

grpc::Status SemanticMapService::RenderMap(grpc::ServerContext* context,
                                           const v1::RenderMapRequest* request,
                                           v1::RenderMapResponse* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  const CallWatcher::Watch call = calls_.Begin(context);
  auto run = [&]() -> absl::Status {
    DIGMAP_ASSIGN_OR_RETURN(auto found,
                            MapFor(sites_, request->site_id(), request->options(), call.token()));
    const auto& [snap, map] = found;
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
      image.road_class = static_cast<float>(ToIndex(SurfaceClass::kRoad));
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
