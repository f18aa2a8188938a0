// GIS vector exports (OGR): detections, semantic regions, parking suggestions, paths and
// sparse-map nodes as GeoPackage or GeoJSON.
//
// CRS. A GeoPackage keeps the site CRS (grid.crs, EPSG code or WKT) and the site
// coordinates unchanged, one table per layer. A GeoJSON file follows RFC 7946: coordinates
// are reprojected to WGS 84 longitude/latitude (EPSG:4326, OGR's RFC7946=YES), written with
// `geojson_decimals` decimals (7: ~1 cm), with no "crs" member. The alternative, site
// coordinates plus a GeoJSON-2008 "crs" member, is not standard any more and is read as
// lon/lat (and placed in the ocean) by web tools such as Leaflet, Mapbox and geojson.io; a
// user who needs the site CRS takes the GeoPackage. GeoJSON holds one layer per file.
//
// Geometry. Every written geometry is valid (OGR IsValid / GEOS) or null:
//  - detection footprints and regions: the union of their cells' squares (CellUnionPolygons),
//    a MultiPolygon with holes whose area is exactly cells x cell_size^2. Regions are traced
//    from SemanticRegion::cells, not from its contour `outline` (which runs through cell
//    centres and can self-intersect); a region without cells falls back to outline + holes,
//    repaired with GEOS MakeValid when invalid.
//  - oriented boxes (detection boxes, parking footprints): 4-corner Polygons; null when
//    degenerate (length or width <= 0).
//  - paths: LineStrings of the smoothed waypoints (the A* cell centres when there are none);
//    null with fewer than 2 distinct points.
//  - parking poses, map nodes and road nodes: Points.
// A feature whose geometry would be null is still written (its attributes stand), so feature
// counts always equal input counts.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/common/object_class.h"
#include "core/fuse/semantic_regions.h"
#include "core/grid/site_grid.h"
#include "core/objects/detection.h"
#include "core/plan/parking.h"
#include "core/plan/path_planner.h"
#include "core/reloc/semantic_map.h"

namespace digmap::exporting {

// The layers (GeoPackage tables, GeoJSON files) and their attributes. Angles [rad]
// counter-clockwise from east, lengths [m], areas [m^2]; class names are ObjectClassName().
enum class FeatureLayer : std::uint8_t {
  // MultiPolygon: id, class, class_id, confidence, area_m2, cells, max_height_m.
  kDetections,
  // Polygon (the oriented box): id, class, class_id, confidence, length_m, width_m, yaw_rad.
  kDetectionBoxes,
  // MultiPolygon with holes: id (1-based input order), class, class_id, area_m2, cells,
  // mean_potential, max_potential, days_observed, main_axis_yaw_rad.
  kRegions,
  // Point: rank (1 = best), class, yaw_rad, score, mean_potential, clearance_m,
  // distance_to_target_m, distance_to_start_m, region_index, reasons.
  kParkingPoses,
  // Polygon (vehicle + margin box): rank, class, length_m, width_m, yaw_rad, score.
  kParkingFootprints,
  // LineString: id, name, length_m (A*), cost, smoothed_length_m, occupied_share,
  // smoothed_occupied_share, road_share, cells.
  kPaths,
  // Point: id (index into NodeMap::nodes()), category.
  kMapNodes,
  // Point: id, yaw_rad, pose_index, left_node, right_node (-1 = none).
  kRoadNodes,
};

inline constexpr std::array<FeatureLayer, 8> kAllFeatureLayers = {
    FeatureLayer::kDetections,   FeatureLayer::kDetectionBoxes,    FeatureLayer::kRegions,
    FeatureLayer::kParkingPoses, FeatureLayer::kParkingFootprints, FeatureLayer::kPaths,
    FeatureLayer::kMapNodes,     FeatureLayer::kRoadNodes};

// Stable layer name ("detections", "detection_boxes", "regions", "parking_poses",
// "parking_footprints", "paths", "map_nodes", "road_nodes"); part of the file format.
[[nodiscard]] std::string_view FeatureLayerName(FeatureLayer layer);
[[nodiscard]] std::optional<FeatureLayer> FeatureLayerFromName(std::string_view name);

// What to export: views of core results (nothing is copied; the data must outlive the
// call). Empty views give empty layers.
struct FeatureSet {
  SiteGrid grid;  // the CRS and the cells that footprints and regions index
  absl::Span<const Detection> detections;
  absl::Span<const fuse::SemanticRegion> regions;
  absl::Span<const plan::ParkingPose> parking;  // best first
  std::optional<ObjectClass> parking_class;     // the vehicle class they are for
  absl::Span<const plan::PlannedPath> paths;
  std::vector<std::string> path_names;    // parallel to paths; missing: "path_<i>"
  const reloc::NodeMap* nodes = nullptr;  // null: no map nodes
  absl::Span<const reloc::RoadNode> road_nodes;
};

enum class VectorFormat { kGeoPackage, kGeoJson };

struct VectorOptions {
  VectorFormat format = VectorFormat::kGeoPackage;
  // Layers to write, each once; empty = all (GeoPackage only). GeoJSON needs exactly one.
  std::vector<FeatureLayer> layers;
  int geojson_decimals = 7;  // [1, 15] decimals of degrees (7 = ~1.1 cm)

  [[nodiscard]] absl::Status Validate() const;
};

// Writes the layers into a new file at `path` (an existing file is replaced). GeoPackage
// tables carry the site CRS and a spatial index; GeoJSON is RFC 7946 (see above).
// INVALID_ARGUMENT for bad options, a bad grid or an unknown CRS; INTERNAL when GDAL fails
// (with its message).
[[nodiscard]] absl::Status WriteFeatures(const FeatureSet& features, const std::string& path,
                                         const VectorOptions& options = {});

// WriteFeatures into memory (GDAL /vsimem/): the file's bytes, e.g. for an export RPC.
[[nodiscard]] absl::StatusOr<std::vector<std::uint8_t>> EncodeFeatures(
    const FeatureSet& features, const VectorOptions& options = {});

}  // namespace digmap::exporting
