// GeoPackage and GeoJSON writing through OGR.
#include "core/export/feature_writer.h"

#include <cmath>
#include <cstdlib>
#include <memory>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/export/cell_polygons.h"
#include "core/export/gdal_util.h"
#include "cpl_string.h"
#include "cpl_vsi.h"
#include "gdal_priv.h"
#include "ogr_geometry.h"
#include "ogrsf_frmts.h"

namespace digmap::exporting {
namespace {

using internal::DatasetPtr;
using internal::LastGdalError;
using internal::QuietGdal;

using GeometryPtr = std::unique_ptr<OGRGeometry>;

struct Field {
  const char* name;
  OGRFieldType type;
};

struct LayerSpec {
  FeatureLayer layer;
  const char* name;
  OGRwkbGeometryType geometry;
  std::vector<Field> fields;
};

const std::vector<LayerSpec>& Specs() {
  static const auto* specs = new std::vector<LayerSpec>{
      {FeatureLayer::kDetections,
       "detections",
       wkbMultiPolygon,
       {{"id", OFTInteger64},
        {"class", OFTString},
        {"class_id", OFTInteger},
        {"confidence", OFTReal},
        {"area_m2", OFTReal},
        {"cells", OFTInteger},
        {"max_height_m", OFTReal}}},
      {FeatureLayer::kDetectionBoxes,
       "detection_boxes",
       wkbPolygon,
       {{"id", OFTInteger64},
        {"class", OFTString},
        {"class_id", OFTInteger},
        {"confidence", OFTReal},
        {"length_m", OFTReal},
        {"width_m", OFTReal},
        {"yaw_rad", OFTReal}}},
      {FeatureLayer::kRegions,
       "regions",
       wkbMultiPolygon,
       {{"id", OFTInteger},
        {"class", OFTString},
        {"class_id", OFTInteger},
        {"area_m2", OFTReal},
        {"cells", OFTInteger},
        {"mean_potential", OFTReal},
        {"max_potential", OFTReal},
        {"days_observed", OFTInteger},
        {"main_axis_yaw_rad", OFTReal}}},
      {FeatureLayer::kParkingPoses,
       "parking_poses",
       wkbPoint,
       {{"rank", OFTInteger},
        {"class", OFTString},
        {"yaw_rad", OFTReal},
        {"score", OFTReal},
        {"mean_potential", OFTReal},
        {"clearance_m", OFTReal},
        {"distance_to_target_m", OFTReal},
        {"distance_to_start_m", OFTReal},
        {"region_index", OFTInteger},
        {"reasons", OFTString}}},
      {FeatureLayer::kParkingFootprints,
       "parking_footprints",
       wkbPolygon,
       {{"rank", OFTInteger},
        {"class", OFTString},
        {"length_m", OFTReal},
        {"width_m", OFTReal},
        {"yaw_rad", OFTReal},
        {"score", OFTReal}}},
      {FeatureLayer::kPaths,
       "paths",
       wkbLineString,
       {{"id", OFTInteger},
        {"name", OFTString},
        {"length_m", OFTReal},
        {"cost", OFTReal},
        {"smoothed_length_m", OFTReal},
        {"occupied_share", OFTReal},
        {"smoothed_occupied_share", OFTReal},
        {"road_share", OFTReal},
        {"cells", OFTInteger}}},
      {FeatureLayer::kMapNodes,
       "map_nodes",
       wkbPoint,
       {{"id", OFTInteger}, {"category", OFTString}}},
      {FeatureLayer::kRoadNodes,
       "road_nodes",
       wkbPoint,
       {{"id", OFTInteger},
        {"yaw_rad", OFTReal},
        {"pose_index", OFTInteger},
        {"left_node", OFTInteger},
        {"right_node", OFTInteger}}},
  };
  return *specs;
}

const LayerSpec& SpecOf(FeatureLayer layer) { return Specs()[static_cast<std::size_t>(layer)]; }

std::unique_ptr<OGRLinearRing> RingOf(const Polygon& points) {
  auto ring = std::make_unique<OGRLinearRing>();
  for (const WorldPoint& p : points) ring->addPoint(p.x, p.y);
  if (!points.empty()) ring->addPoint(points.front().x, points.front().y);
  return ring;
}

std::unique_ptr<OGRPolygon> PolygonOf(const Polygon& shell, const std::vector<Polygon>& holes) {
  auto poly = std::make_unique<OGRPolygon>();
  poly->addRingDirectly(RingOf(shell).release());
  for (const Polygon& h : holes) poly->addRingDirectly(RingOf(h).release());
  return poly;
}

GeometryPtr CellsGeometry(const SiteGrid& grid, const std::vector<CellIndex>& cells) {
  std::vector<CellPolygon> parts = CellUnionPolygons(grid, cells);
  if (parts.empty()) return nullptr;
  auto multi = std::make_unique<OGRMultiPolygon>();
  for (const CellPolygon& p : parts)
    multi->addGeometryDirectly(PolygonOf(p.shell, p.holes).release());
  return multi;
}

// A region without cells: its contour polygon, repaired when GEOS finds it invalid.
GeometryPtr ContourGeometry(const fuse::SemanticRegion& region) {
  if (region.outline.size() < 3) return nullptr;
  GeometryPtr g = PolygonOf(region.outline, region.holes);
  if (!g->IsValid()) {
    g.reset(g->MakeValid());
    if (g == nullptr) return nullptr;
  }
  g.reset(OGRGeometryFactory::forceToMultiPolygon(g.release()));
  if (g == nullptr || wkbFlatten(g->getGeometryType()) != wkbMultiPolygon || g->IsEmpty() ||
      !g->IsValid())
    return nullptr;
  return g;
}

GeometryPtr BoxGeometry(const OrientedBox& box) {
  if (!(box.length > 0.0) || !(box.width > 0.0) || !std::isfinite(box.length) ||
      !std::isfinite(box.width) || !std::isfinite(box.center.x) || !std::isfinite(box.center.y))
    return nullptr;
  const auto corners = box.Corners();
  return PolygonOf(Polygon(corners.begin(), corners.end()), {});
}

GeometryPtr LineGeometry(const SiteGrid& grid, const plan::PlannedPath& path) {
  std::vector<WorldPoint> pts = path.waypoints;
  if (pts.empty()) {
    for (const CellIndex& c : path.cells) pts.push_back(grid.CellCenter(c));
  }
  auto line = std::make_unique<OGRLineString>();
  bool distinct = false;
  for (const WorldPoint& p : pts) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) return nullptr;
    if (!(p == pts.front())) distinct = true;
    line->addPoint(p.x, p.y);
  }
  if (!distinct) return nullptr;
  return line;
}

GeometryPtr PointGeometry(WorldPoint p) {
  if (!std::isfinite(p.x) || !std::isfinite(p.y)) return nullptr;
  return std::make_unique<OGRPoint>(p.x, p.y);
}

// Writes one feature; INTERNAL naming the layer on failure.
class LayerWriter {
 public:
  LayerWriter(OGRLayer* layer, const std::string& name) : layer_(layer), name_(name) {}

  OGRFeature& Begin() {
    feature_ = std::make_unique<OGRFeature>(layer_->GetLayerDefn());
    return *feature_;
  }
  absl::Status Commit(GeometryPtr geometry) {
    if (geometry != nullptr) feature_->SetGeometryDirectly(geometry.release());
    if (layer_->CreateFeature(feature_.get()) != OGRERR_NONE)
      return absl::InternalError(
          absl::StrCat("cannot write a feature of layer ", name_, ": ", LastGdalError()));
    return absl::OkStatus();
  }

 private:
  OGRLayer* layer_;
  std::string name_;
  std::unique_ptr<OGRFeature> feature_;
};

std::string ClassName(ObjectClass c) { return std::string(ObjectClassName(c)); }

// A float attribute as the shortest decimal that reads back as the same float (0.9f is
// written 0.9, not 0.899999976158142).
double Decimal(float v) {
  if (!std::isfinite(v)) return v;
  for (int digits = 6; digits < 9; ++digits) {
    const double d = std::strtod(absl::StrFormat("%.*g", digits, v).c_str(), nullptr);
    if (static_cast<float>(d) == v) return d;
  }
  return v;
}

absl::Status WriteLayer(FeatureLayer which, const FeatureSet& in, LayerWriter& w) {
  const SiteGrid& grid = in.grid;
  const double cell_area = grid.cell_size * grid.cell_size;
  switch (which) {
    case FeatureLayer::kDetections:
    case FeatureLayer::kDetectionBoxes:
      for (const Detection& d : in.detections) {
        OGRFeature& f = w.Begin();
        f.SetField("id", static_cast<GIntBig>(d.id));
        f.SetField("class", ClassName(d.object_class).c_str());
        f.SetField("class_id", ToIndex(d.object_class));
        f.SetField("confidence", Decimal(d.confidence));
        GeometryPtr g;
        if (which == FeatureLayer::kDetections) {
          f.SetField("area_m2", d.footprint.AreaM2(grid));
          f.SetField("cells", static_cast<int>(d.footprint.size()));
          f.SetField("max_height_m", Decimal(d.max_height));
          g = CellsGeometry(grid, d.footprint.cells);
        } else {
          f.SetField("length_m", d.box.length);
          f.SetField("width_m", d.box.width);
          f.SetField("yaw_rad", d.box.yaw);
          g = BoxGeometry(d.box);
        }
        if (auto st = w.Commit(std::move(g)); !st.ok()) return st;
      }
      return absl::OkStatus();
    case FeatureLayer::kRegions:
      for (std::size_t i = 0; i < in.regions.size(); ++i) {
        const fuse::SemanticRegion& r = in.regions[i];
        OGRFeature& f = w.Begin();
        f.SetField("id", static_cast<int>(i) + 1);
        f.SetField("class", ClassName(r.object_class).c_str());
        f.SetField("class_id", ToIndex(r.object_class));
        f.SetField("area_m2",
                   r.cells.empty() ? r.area_m2 : static_cast<double>(r.cells.size()) * cell_area);
        f.SetField("cells", static_cast<int>(r.cells.size()));
        f.SetField("mean_potential", Decimal(r.mean_potential));
        f.SetField("max_potential", Decimal(r.max_potential));
        f.SetField("days_observed", r.days_observed);
        f.SetField("main_axis_yaw_rad", r.main_axis_yaw);
        GeometryPtr g = r.cells.empty() ? ContourGeometry(r) : CellsGeometry(grid, r.cells);
        if (auto st = w.Commit(std::move(g)); !st.ok()) return st;
      }
      return absl::OkStatus();
    case FeatureLayer::kParkingPoses:
    case FeatureLayer::kParkingFootprints: {
      const std::string cls = in.parking_class ? ClassName(*in.parking_class) : std::string();
      for (std::size_t i = 0; i < in.parking.size(); ++i) {
        const plan::ParkingPose& p = in.parking[i];
        OGRFeature& f = w.Begin();
        f.SetField("rank", static_cast<int>(i) + 1);
        if (in.parking_class) f.SetField("class", cls.c_str());
        f.SetField("yaw_rad", p.yaw);
        f.SetField("score", p.score);
        GeometryPtr g;
        if (which == FeatureLayer::kParkingPoses) {
          f.SetField("mean_potential", Decimal(p.mean_potential));
          f.SetField("clearance_m", p.clearance_m);
          f.SetField("distance_to_target_m", p.distance_to_target_m);
          f.SetField("distance_to_start_m", p.distance_to_start_m);
          f.SetField("region_index", p.region_index);
          f.SetField("reasons", p.reasons.c_str());
          g = PointGeometry(p.position);
        } else {
          f.SetField("length_m", p.footprint.length);
          f.SetField("width_m", p.footprint.width);
          g = BoxGeometry(p.footprint);
        }
        if (auto st = w.Commit(std::move(g)); !st.ok()) return st;
      }
      return absl::OkStatus();
    }
    case FeatureLayer::kPaths:
      for (std::size_t i = 0; i < in.paths.size(); ++i) {
        const plan::PlannedPath& p = in.paths[i];
        OGRFeature& f = w.Begin();
        f.SetField("id", static_cast<int>(i) + 1);
        const std::string name =
            i < in.path_names.size() ? in.path_names[i] : absl::StrCat("path_", i + 1);
        f.SetField("name", name.c_str());
        f.SetField("length_m", p.length_m);
        f.SetField("cost", p.cost);
        f.SetField("smoothed_length_m", p.smoothed_length_m);
        f.SetField("occupied_share", p.occupied_share);
        f.SetField("smoothed_occupied_share", p.smoothed_occupied_share);
        f.SetField("road_share", p.smoothed_road_share);
        f.SetField("cells", static_cast<int>(p.cells.size()));
        if (auto st = w.Commit(LineGeometry(grid, p)); !st.ok()) return st;
      }
      return absl::OkStatus();
    case FeatureLayer::kMapNodes:
      if (in.nodes == nullptr) return absl::OkStatus();
      for (std::size_t i = 0; i < in.nodes->size(); ++i) {
        const reloc::EnvironmentNode& n = in.nodes->nodes()[i];
        OGRFeature& f = w.Begin();
        f.SetField("id", static_cast<int>(i));
        f.SetField("category", in.nodes->CategoryName(n.category).c_str());
        if (auto st = w.Commit(PointGeometry(n.position)); !st.ok()) return st;
      }
      return absl::OkStatus();
    case FeatureLayer::kRoadNodes:
      for (std::size_t i = 0; i < in.road_nodes.size(); ++i) {
        const reloc::RoadNode& n = in.road_nodes[i];
        OGRFeature& f = w.Begin();
        f.SetField("id", static_cast<int>(i));
        f.SetField("yaw_rad", n.yaw);
        f.SetField("pose_index", n.pose_index);
        f.SetField("left_node", n.left_node);
        f.SetField("right_node", n.right_node);
        if (auto st = w.Commit(PointGeometry(n.position)); !st.ok()) return st;
      }
      return absl::OkStatus();
  }
  return absl::InvalidArgumentError("unknown feature layer");
}

}  // namespace

std::string_view FeatureLayerName(FeatureLayer layer) { return SpecOf(layer).name; }

std::optional<FeatureLayer> FeatureLayerFromName(std::string_view name) {
  for (const LayerSpec& s : Specs()) {
    if (name == s.name) return s.layer;
  }
  return std::nullopt;
}

absl::Status VectorOptions::Validate() const {
  if (geojson_decimals < 1 || geojson_decimals > 15)
    return absl::InvalidArgumentError("VectorOptions.geojson_decimals must be in [1, 15]");
  for (std::size_t i = 0; i < layers.size(); ++i) {
    if (static_cast<std::size_t>(layers[i]) >= kAllFeatureLayers.size())
      return absl::InvalidArgumentError("VectorOptions.layers holds an unknown layer");
    for (std::size_t j = 0; j < i; ++j) {
      if (layers[j] == layers[i])
        return absl::InvalidArgumentError(absl::StrCat(
            "VectorOptions.layers names ", std::string(FeatureLayerName(layers[i])), " twice"));
    }
  }
  if (format == VectorFormat::kGeoJson && layers.size() != 1)
    return absl::InvalidArgumentError(
        absl::StrCat("a GeoJSON file holds one layer; VectorOptions.layers names ", layers.size()));
  return absl::OkStatus();
}

absl::Status WriteFeatures(const FeatureSet& features, const std::string& path,
                           const VectorOptions& options) {
  if (absl::Status st = options.Validate(); !st.ok()) return st;
  if (absl::Status st = features.grid.Validate(); !st.ok()) return st;
  absl::StatusOr<OGRSpatialReference> srs = internal::SpatialRefOf(features.grid.crs);
  if (!srs.ok()) return srs.status();
  internal::RegisterGdalOnce();
  const bool geojson = options.format == VectorFormat::kGeoJson;
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName(geojson ? "GeoJSON" : "GPKG");
  if (driver == nullptr)
    return absl::InternalError(
        absl::StrCat("GDAL has no ", geojson ? "GeoJSON" : "GPKG", " driver"));
  QuietGdal quiet;
  VSIStatBufL stat;
  if (VSIStatL(path.c_str(), &stat) == 0 && VSIUnlink(path.c_str()) != 0)
    return absl::InternalError(absl::StrCat("cannot replace '", path, "'"));
  CPLErrorReset();
  DatasetPtr ds(driver->Create(path.c_str(), 0, 0, 0, GDT_Unknown, nullptr));
  if (ds == nullptr)
    return absl::InternalError(absl::StrCat("cannot create '", path, "': ", LastGdalError()));
  std::vector<FeatureLayer> layers = options.layers;
  if (layers.empty()) layers.assign(kAllFeatureLayers.begin(), kAllFeatureLayers.end());
  const bool transaction = !geojson && ds->StartTransaction() == OGRERR_NONE;
  for (FeatureLayer which : layers) {
    const LayerSpec& spec = SpecOf(which);
    CPLStringList opts;
    if (geojson) {
      opts.SetNameValue("RFC7946", "YES");
      opts.SetNameValue("COORDINATE_PRECISION", std::to_string(options.geojson_decimals).c_str());
    }
    OGRLayer* layer = ds->CreateLayer(spec.name, &*srs, spec.geometry, opts.List());
    if (layer == nullptr)
      return absl::InternalError(
          absl::StrCat("cannot create layer ", spec.name, " in '", path, "': ", LastGdalError()));
    for (const Field& field : spec.fields) {
      OGRFieldDefn defn(field.name, field.type);
      if (layer->CreateField(&defn) != OGRERR_NONE)
        return absl::InternalError(absl::StrCat("cannot create field ", field.name, " of ",
                                                spec.name, ": ", LastGdalError()));
    }
    LayerWriter writer(layer, spec.name);
    if (absl::Status st = WriteLayer(which, features, writer); !st.ok()) return st;
  }
  if (transaction && ds->CommitTransaction() != OGRERR_NONE)
    return absl::InternalError(absl::StrCat("cannot commit '", path, "': ", LastGdalError()));
  return internal::CloseDataset(std::move(ds), path);
}

absl::StatusOr<std::vector<std::uint8_t>> EncodeFeatures(const FeatureSet& features,
                                                         const VectorOptions& options) {
  return internal::EncodeInMemory(
      options.format == VectorFormat::kGeoJson ? ".geojson" : ".gpkg",
      [&](const std::string& name) { return WriteFeatures(features, name, options); });
}

}  // namespace digmap::exporting
