// Protobuf <-> core conversions.
#include "server/convert.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace digmap::server {

v1::ObjectClass ToProto(ObjectClass c) { return static_cast<v1::ObjectClass>(ToIndex(c) + 1); }

absl::StatusOr<ObjectClass> FromProto(v1::ObjectClass c, const char* field) {
  auto core = ObjectClassFromInt(static_cast<int>(c) - 1);
  if (!core) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": object class ", static_cast<int>(c),
                                                   " is not one of the 7 classes"));
  }
  return *core;
}

v1::WorldPoint ToProto(WorldPoint p) {
  v1::WorldPoint out;
  out.set_x(p.x);
  out.set_y(p.y);
  return out;
}

absl::StatusOr<WorldPoint> FromProto(const v1::WorldPoint& p, const char* field) {
  if (!std::isfinite(p.x()) || !std::isfinite(p.y())) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": coordinates must be finite"));
  }
  return WorldPoint{p.x(), p.y()};
}

v1::SiteGrid ToProto(const SiteGrid& g) {
  v1::SiteGrid out;
  out.set_crs(g.crs);
  out.set_origin_x(g.origin_x);
  out.set_origin_y(g.origin_y);
  out.set_cell_size(g.cell_size);
  out.set_rows(g.rows);
  out.set_cols(g.cols);
  return out;
}

absl::StatusOr<SiteGrid> FromProto(const v1::SiteGrid& g) {
  SiteGrid out{g.crs(), g.origin_x(), g.origin_y(), g.cell_size(), g.rows(), g.cols()};
  if (auto st = out.Validate(); !st.ok()) return st;
  return out;
}

v1::Polygon ToProto(const Polygon& polygon) {
  v1::Polygon out;
  for (const auto& p : polygon) *out.add_vertices() = ToProto(p);
  return out;
}

absl::StatusOr<Polygon> FromProto(const v1::Polygon& polygon, const char* field) {
  Polygon out;
  out.reserve(polygon.vertices_size());
  for (const auto& v : polygon.vertices()) {
    auto p = FromProto(v, field);
    if (!p.ok()) return p.status();
    out.push_back(*p);
  }
  if (!out.empty() && out.size() < 3) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": a polygon needs at least 3 vertices"));
  }
  return out;
}

v1::OrientedBox ToProto(const OrientedBox& box) {
  v1::OrientedBox out;
  *out.mutable_center() = ToProto(box.center);
  out.set_length(box.length);
  out.set_width(box.width);
  out.set_yaw(box.yaw);
  return out;
}

v1::VehicleProfile ToProto(const VehicleProfile& v) {
  v1::VehicleProfile out;
  out.set_name(v.name);
  out.set_object_class(ToProto(v.object_class));
  out.set_length_m(v.length_m);
  out.set_width_m(v.width_m);
  out.set_margin_m(v.margin_m);
  out.set_max_slope_deg(v.max_slope_deg);
  return out;
}

absl::StatusOr<VehicleProfile> FromProto(const v1::VehicleProfile& v) {
  if (v.name().empty() || v.name().size() > 64) {
    return absl::InvalidArgumentError("vehicle profile: name must have 1-64 characters");
  }
  auto cls = FromProto(v.object_class(), "vehicle profile object_class");
  if (!cls.ok()) return cls.status();
  auto in_range = [](double x, double lo, double hi) {
    return std::isfinite(x) && x > lo && x <= hi;
  };
  if (!in_range(v.length_m(), 0, 50) || !in_range(v.width_m(), 0, 50)) {
    return absl::InvalidArgumentError(
        absl::StrCat("vehicle profile '", v.name(), "': length and width must be in (0, 50] m"));
  }
  if (!std::isfinite(v.margin_m()) || v.margin_m() < 0 || v.margin_m() > 10) {
    return absl::InvalidArgumentError(
        absl::StrCat("vehicle profile '", v.name(), "': margin must be in [0, 10] m"));
  }
  const double slope = v.max_slope_deg() == 0 ? 15.0 : v.max_slope_deg();
  if (!in_range(slope, 0, 60)) {
    return absl::InvalidArgumentError(
        absl::StrCat("vehicle profile '", v.name(), "': max_slope_deg must be in (0, 60]"));
  }
  return VehicleProfile{v.name(), *cls, v.length_m(), v.width_m(), v.margin_m(), slope};
}

v1::Site ToProto(const SiteRecord& site, int num_flights) {
  v1::Site out;
  out.set_id(site.id);
  out.set_name(site.name);
  *out.mutable_grid() = ToProto(site.grid);
  out.mutable_entrance()->set_x(site.entrance.x);
  out.mutable_entrance()->set_y(site.entrance.y);
  out.mutable_entrance()->set_yaw(site.entrance_yaw);
  for (const auto& v : site.vehicles) *out.add_vehicles() = ToProto(v);
  out.set_created_unix(site.created_unix);
  out.set_num_flights(num_flights);
  return out;
}

v1::FlightFormat ToProto(InputFormat format) {
  switch (format) {
    case InputFormat::kGeoTiff:
      return v1::FLIGHT_FORMAT_GEOTIFF;
    case InputFormat::kPcd:
      return v1::FLIGHT_FORMAT_PCD;
    case InputFormat::kPly:
      return v1::FLIGHT_FORMAT_PLY;
    case InputFormat::kLas:
      return v1::FLIGHT_FORMAT_LAS;
  }
  return v1::FLIGHT_FORMAT_UNSPECIFIED;
}

absl::StatusOr<InputFormat> FromProto(v1::FlightFormat f) {
  switch (f) {
    case v1::FLIGHT_FORMAT_GEOTIFF:
      return InputFormat::kGeoTiff;
    case v1::FLIGHT_FORMAT_PCD:
      return InputFormat::kPcd;
    case v1::FLIGHT_FORMAT_PLY:
      return InputFormat::kPly;
    case v1::FLIGHT_FORMAT_LAS:
      return InputFormat::kLas;
    default:
      return absl::InvalidArgumentError(
          absl::StrCat("format: ", static_cast<int>(f), " is not a supported flight format"));
  }
}

absl::StatusOr<sitemap::SurfaceRegion> FromProto(const v1::SurfaceLabelRegion& r,
                                                 const std::string& field) {
  const std::optional<SurfaceClass> cls = SurfaceClassFromName(r.surface_class());
  if (!cls) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ".surface_class '", r.surface_class(), "' is not one of: ",
                     absl::StrJoin(SurfaceClassNames(), ", ",
                                   [](std::string* out, std::string_view name) {
                                     out->append(name.data(), name.size());
                                   })));
  }
  const std::string polygon_field = absl::StrCat(field, ".polygon");
  auto polygon = FromProto(r.polygon(), polygon_field.c_str());
  if (!polygon.ok()) return polygon.status();
  if (polygon->empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(polygon_field, ": a polygon needs at least 3 vertices"));
  }
  return sitemap::SurfaceRegion{*cls, std::move(*polygon)};
}

v1::Flight ToProto(const FlightRecord& flight) {
  v1::Flight out;
  out.set_id(flight.id);
  out.set_site_id(flight.site_id);
  out.set_capture_time(flight.capture_time);
  out.set_content_hash(flight.content_hash);
  out.set_format(ToProto(flight.format));
  switch (flight.state) {
    case FlightState::kProcessing:
      out.set_state(v1::FLIGHT_STATE_PROCESSING);
      break;
    case FlightState::kReady:
      out.set_state(v1::FLIGHT_STATE_READY);
      break;
    case FlightState::kFailed:
      out.set_state(v1::FLIGHT_STATE_FAILED);
      break;
  }
  out.set_num_detections(flight.num_detections);
  out.set_created_unix(flight.created_unix);
  out.set_error(flight.error);
  return out;
}

v1::Detection ToProto(const Detection& d, const SiteGrid& grid, std::int64_t flight_id) {
  v1::Detection out;
  out.set_id(d.id);
  out.set_flight_id(flight_id);
  out.set_object_class(ToProto(d.object_class));
  out.set_confidence(d.confidence);
  for (float p : d.probabilities) out.add_probabilities(p);
  std::vector<WorldPoint> corners;
  corners.reserve(d.footprint.cells.size() * 4);
  const double h = 0.5 * grid.cell_size;
  for (const auto& c : d.footprint.cells) {
    const WorldPoint p = grid.CellCenter(c);
    corners.push_back({p.x - h, p.y - h});
    corners.push_back({p.x + h, p.y - h});
    corners.push_back({p.x + h, p.y + h});
    corners.push_back({p.x - h, p.y + h});
  }
  *out.mutable_footprint() = ToProto(ConvexHull(std::move(corners)));
  *out.mutable_box() = ToProto(d.box);
  out.set_max_height(d.max_height);
  out.set_num_cells(static_cast<int>(d.footprint.cells.size()));
  return out;
}

std::vector<VehicleProfile> DefaultVehicleProfiles() {
  return {{"dump_truck", ObjectClass::kDumpTruck, 8.0, 2.5, 0.5, 15.0},
          {"backhoe", ObjectClass::kBackhoe, 7.5, 3.0, 0.5, 20.0},
          {"car", ObjectClass::kPersonalVehicle, 4.7, 1.8, 0.4, 15.0}};
}

}  // namespace digmap::server
