// The one place that sees both protobuf and core types: conversions in both directions.
// FromProto functions validate and return INVALID_ARGUMENT with the field's name.
#pragma once

#include "absl/status/statusor.h"
#include "core/common/input_format.h"
#include "core/common/object_class.h"
#include "core/grid/geometry.h"
#include "core/grid/site_grid.h"
#include "core/objects/detection.h"
#include "core/sitemap/surface_labels.h"
#include "digmap/v1/common.pb.h"
#include "digmap/v1/detection.pb.h"
#include "digmap/v1/flight.pb.h"
#include "digmap/v1/site.pb.h"
#include "digmap/v1/surface.pb.h"
#include "server/store/store.h"

namespace digmap::server {

// Proto enum values are the core values + 1 (0 is proto's "unspecified").
[[nodiscard]] v1::ObjectClass ToProto(ObjectClass c);
// INVALID_ARGUMENT for UNSPECIFIED or an unknown value; `field` names it in the message.
[[nodiscard]] absl::StatusOr<ObjectClass> FromProto(v1::ObjectClass c, const char* field);

[[nodiscard]] v1::WorldPoint ToProto(WorldPoint p);
// INVALID_ARGUMENT for non-finite coordinates.
[[nodiscard]] absl::StatusOr<WorldPoint> FromProto(const v1::WorldPoint& p, const char* field);

[[nodiscard]] v1::SiteGrid ToProto(const SiteGrid& g);
[[nodiscard]] absl::StatusOr<SiteGrid> FromProto(const v1::SiteGrid& g);

[[nodiscard]] v1::Polygon ToProto(const Polygon& polygon);
[[nodiscard]] absl::StatusOr<Polygon> FromProto(const v1::Polygon& polygon, const char* field);

[[nodiscard]] v1::OrientedBox ToProto(const OrientedBox& box);

[[nodiscard]] v1::VehicleProfile ToProto(const VehicleProfile& v);
// Checks name, class, positive dimensions (< 50 m) and slope in (0, 60] deg.
[[nodiscard]] absl::StatusOr<VehicleProfile> FromProto(const v1::VehicleProfile& v);

[[nodiscard]] v1::Site ToProto(const SiteRecord& site, int num_flights);
[[nodiscard]] v1::Flight ToProto(const FlightRecord& flight);
[[nodiscard]] v1::FlightFormat ToProto(InputFormat format);
// INVALID_ARGUMENT for UNSPECIFIED or an unknown value.
[[nodiscard]] absl::StatusOr<InputFormat> FromProto(v1::FlightFormat format);

// `field` names the region in errors ("regions[2]"): INVALID_ARGUMENT for a class name that
// is no SurfaceClass (listing them) or a polygon of fewer than 3 finite vertices.
[[nodiscard]] absl::StatusOr<sitemap::SurfaceRegion> FromProto(const v1::SurfaceLabelRegion& r,
                                                               const std::string& field);

// The footprint polygon is the convex hull of the footprint cells' corners.
[[nodiscard]] v1::Detection ToProto(const Detection& d, const SiteGrid& grid,
                                    std::int64_t flight_id);

// The default vehicle profiles of a new site.
[[nodiscard]] std::vector<VehicleProfile> DefaultVehicleProfiles();

}  // namespace digmap::server
