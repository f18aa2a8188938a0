// GeoPackage and GeoJSON exports, re-opened with OGR: layers, CRS, counts, attributes,
// validity and coordinates against the core results they came from.
#include "core/export/feature_writer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>

#include "core/export/gdal_util.h"
#include "cpl_error.h"
#include "export_scene.h"
#include "gdal_priv.h"
#include "ogr_geometry.h"
#include "ogr_spatialref.h"
#include "ogrsf_frmts.h"

namespace digmap::exporting {
namespace {

using Dataset = internal::DatasetPtr;

Dataset OpenVector(const std::string& path) {
  GDALAllRegister();
  return Dataset(GDALDataset::Open(path.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY));
}

const testing::ExportScene& Scene() {
  static const auto* s = new testing::ExportScene(testing::BuildExportScene());
  return *s;
}

std::vector<std::unique_ptr<OGRFeature>> Features(OGRLayer* layer) {
  std::vector<std::unique_ptr<OGRFeature>> out;
  layer->ResetReading();
  while (OGRFeature* f = layer->GetNextFeature()) out.emplace_back(f);
  return out;
}

TEST(FeatureWriterTest, SceneHasEveryKindOfResult) {
  const testing::ExportScene& s = Scene();
  ASSERT_NE(s.costmap, nullptr);
  EXPECT_EQ(s.detections.size(), 2u);
  EXPECT_GE(s.semantic.regions.size(), 3u);
  EXPECT_FALSE(s.parking.poses.empty()) << s.parking.explanation;
  EXPECT_EQ(s.paths.size(), 2u);
  EXPECT_GE(s.nodes.size(), 3u);
  EXPECT_FALSE(s.road_nodes.empty());
}

TEST(FeatureWriterTest, GeoPackageHoldsEveryLayerInTheSiteCrs) {
  const testing::ExportScene& s = Scene();
  const std::string path = ::testing::TempDir() + "/features.gpkg";
  ASSERT_TRUE(WriteFeatures(s.Features(), path).ok());
  Dataset ds = OpenVector(path);
  ASSERT_NE(ds, nullptr);
  ASSERT_EQ(ds->GetLayerCount(), static_cast<int>(kAllFeatureLayers.size()));
  const std::size_t expected_counts[] = {
      s.detections.size(),    s.detections.size(),    s.semantic.regions.size(),
      s.parking.poses.size(), s.parking.poses.size(), s.paths.size(),
      s.nodes.size(),         s.road_nodes.size()};
  for (std::size_t i = 0; i < kAllFeatureLayers.size(); ++i) {
    const std::string name(FeatureLayerName(kAllFeatureLayers[i]));
    OGRLayer* layer = ds->GetLayerByName(name.c_str());
    ASSERT_NE(layer, nullptr) << name;
    EXPECT_EQ(layer->GetFeatureCount(), static_cast<GIntBig>(expected_counts[i])) << name;
    const OGRSpatialReference* srs = layer->GetSpatialRef();
    ASSERT_NE(srs, nullptr) << name;
    ASSERT_NE(srs->GetAuthorityCode(nullptr), nullptr) << name;
    EXPECT_STREQ(srs->GetAuthorityCode(nullptr), "6691") << name;
    for (const auto& f : Features(layer)) {
      const OGRGeometry* g = f->GetGeometryRef();
      ASSERT_NE(g, nullptr) << name << " fid " << f->GetFID();
      EXPECT_TRUE(g->IsValid()) << name << " fid " << f->GetFID();
    }
  }

  // Detections: footprint area = cells, attributes, the awkward one in 3 parts, 2 holes.
  auto dets = Features(ds->GetLayerByName("detections"));
  ASSERT_EQ(dets.size(), 2u);
  for (std::size_t i = 0; i < dets.size(); ++i) {
    const Detection& d = s.detections[i];
    const OGRFeature& f = *dets[i];
    EXPECT_EQ(f.GetFieldAsInteger64("id"), d.id);
    EXPECT_STREQ(f.GetFieldAsString("class"), std::string(ObjectClassName(d.object_class)).c_str());
    EXPECT_EQ(f.GetFieldAsInteger("class_id"), ToIndex(d.object_class));
    EXPECT_NEAR(f.GetFieldAsDouble("confidence"), d.confidence, 1e-6);
    EXPECT_EQ(static_cast<float>(f.GetFieldAsDouble("confidence")), d.confidence);
    EXPECT_EQ(f.GetFieldAsInteger("cells"), static_cast<int>(d.footprint.size()));
    const auto* mp = f.GetGeometryRef()->toMultiPolygon();
    EXPECT_NEAR(mp->get_Area(), d.footprint.AreaM2(s.grid), 1e-6);
  }
  const auto* awkward = dets[1]->GetGeometryRef()->toMultiPolygon();
  ASSERT_EQ(awkward->getNumGeometries(), 3);
  EXPECT_EQ(awkward->getGeometryRef(0)->getNumInteriorRings(), 2);
  // Boxes: the oriented box's corners.
  auto boxes = Features(ds->GetLayerByName("detection_boxes"));
  const OGRLinearRing* ring = boxes[0]->GetGeometryRef()->toPolygon()->getExteriorRing();
  ASSERT_EQ(ring->getNumPoints(), 5);
  const auto corners = s.detections[0].box.Corners();
  for (int k = 0; k < 4; ++k) {
    EXPECT_DOUBLE_EQ(ring->getX(k), corners[k].x);
    EXPECT_DOUBLE_EQ(ring->getY(k), corners[k].y);
  }

  // Regions: area = cells, the sediment ring has a hole, the pinched material blob is valid.
  auto regions = Features(ds->GetLayerByName("regions"));
  int with_hole = 0;
  for (std::size_t i = 0; i < regions.size(); ++i) {
    const fuse::SemanticRegion& r = s.semantic.regions[i];
    const auto* mp = regions[i]->GetGeometryRef()->toMultiPolygon();
    EXPECT_NEAR(mp->get_Area(), r.area_m2, 1e-6);
    EXPECT_NEAR(regions[i]->GetFieldAsDouble("area_m2"), r.area_m2, 1e-6);
    EXPECT_STREQ(regions[i]->GetFieldAsString("class"),
                 std::string(ObjectClassName(r.object_class)).c_str());
    for (int k = 0; k < mp->getNumGeometries(); ++k)
      with_hole += mp->getGeometryRef(k)->getNumInteriorRings() > 0 ? 1 : 0;
  }
  EXPECT_GE(with_hole, 1);
  // The two material blobs meet at a corner: their findContours outline touches itself
  // there (invalid, as 1 of 96 regions was in issue 17), the exported union does not.
  for (std::size_t i = 0; i < regions.size(); ++i) {
    const fuse::SemanticRegion& r = s.semantic.regions[i];
    if (r.object_class != ObjectClass::kConstructionMaterial) continue;
    OGRLinearRing outline;
    for (const WorldPoint& p : r.outline) outline.addPoint(p.x, p.y);
    outline.closeRings();
    OGRPolygon contour;
    contour.addRing(&outline);
    CPLPushErrorHandler(CPLQuietErrorHandler);  // GEOS names the self-intersection
    EXPECT_FALSE(contour.IsValid());
    CPLPopErrorHandler();
    EXPECT_EQ(regions[i]->GetGeometryRef()->toMultiPolygon()->getNumGeometries(), 2);
    EXPECT_TRUE(regions[i]->GetGeometryRef()->IsValid());
  }

  // Parking: points at the poses, footprints = the boxes, rank order, reasons kept.
  auto poses = Features(ds->GetLayerByName("parking_poses"));
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const plan::ParkingPose& p = s.parking.poses[i];
    const OGRPoint* pt = poses[i]->GetGeometryRef()->toPoint();
    EXPECT_DOUBLE_EQ(pt->getX(), p.position.x);
    EXPECT_DOUBLE_EQ(pt->getY(), p.position.y);
    EXPECT_EQ(poses[i]->GetFieldAsInteger("rank"), static_cast<int>(i) + 1);
    EXPECT_STREQ(poses[i]->GetFieldAsString("class"), "dump_truck");
    EXPECT_DOUBLE_EQ(poses[i]->GetFieldAsDouble("score"), p.score);
    EXPECT_EQ(poses[i]->GetFieldAsString("reasons"), p.reasons);
  }
  auto footprints = Features(ds->GetLayerByName("parking_footprints"));
  ASSERT_FALSE(footprints.empty());
  EXPECT_NEAR(footprints[0]->GetGeometryRef()->toPolygon()->get_Area(),
              s.parking.poses[0].footprint.length * s.parking.poses[0].footprint.width, 1e-6);

  // Paths: the smoothed waypoints, name and lengths.
  auto paths = Features(ds->GetLayerByName("paths"));
  for (std::size_t i = 0; i < paths.size(); ++i) {
    const plan::PlannedPath& p = s.paths[i];
    const OGRLineString* line = paths[i]->GetGeometryRef()->toLineString();
    ASSERT_EQ(line->getNumPoints(), static_cast<int>(p.waypoints.size()));
    EXPECT_DOUBLE_EQ(line->getX(0), p.waypoints.front().x);
    EXPECT_DOUBLE_EQ(line->getY(line->getNumPoints() - 1), p.waypoints.back().y);
    EXPECT_NEAR(line->get_Length(), p.smoothed_length_m, 1e-6);
    EXPECT_DOUBLE_EQ(paths[i]->GetFieldAsDouble("length_m"), p.length_m);
  }
  EXPECT_STREQ(paths[0]->GetFieldAsString("name"), "semantic");

  // Map nodes: category names and positions.
  auto nodes = Features(ds->GetLayerByName("map_nodes"));
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const reloc::EnvironmentNode& n = s.nodes.nodes()[i];
    EXPECT_EQ(nodes[i]->GetFieldAsString("category"), s.nodes.CategoryName(n.category));
    EXPECT_DOUBLE_EQ(nodes[i]->GetGeometryRef()->toPoint()->getX(), n.position.x);
  }
  auto roads = Features(ds->GetLayerByName("road_nodes"));
  EXPECT_EQ(roads[0]->GetFieldAsInteger("left_node"), s.road_nodes[0].left_node);
}

TEST(FeatureWriterTest, GeoJsonIsRfc7946Wgs84) {
  const testing::ExportScene& s = Scene();
  OGRSpatialReference site, wgs84;
  ASSERT_EQ(site.SetFromUserInput(s.grid.crs.c_str()), OGRERR_NONE);
  site.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  wgs84.importFromEPSG(4326);
  wgs84.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  std::unique_ptr<OGRCoordinateTransformation> to_wgs84(
      OGRCreateCoordinateTransformation(&site, &wgs84));
  ASSERT_NE(to_wgs84, nullptr);

  for (FeatureLayer which : kAllFeatureLayers) {
    const std::string name(FeatureLayerName(which));
    const std::string path = ::testing::TempDir() + "/" + name + ".geojson";
    VectorOptions o;
    o.format = VectorFormat::kGeoJson;
    o.layers = {which};
    ASSERT_TRUE(WriteFeatures(s.Features(), path, o).ok()) << name;
    std::stringstream text;
    text << std::ifstream(path).rdbuf();
    EXPECT_NE(text.str().find("\"FeatureCollection\""), std::string::npos) << name;
    EXPECT_EQ(text.str().find("\"crs\""), std::string::npos) << name;
    Dataset ds = OpenVector(path);
    ASSERT_NE(ds, nullptr) << name;
    ASSERT_EQ(ds->GetLayerCount(), 1);
    OGRLayer* layer = ds->GetLayer(0);
    const OGRSpatialReference* srs = layer->GetSpatialRef();
    ASSERT_NE(srs, nullptr);
    EXPECT_TRUE(srs->IsGeographic()) << name;
    for (const auto& f : Features(layer)) {
      ASSERT_NE(f->GetGeometryRef(), nullptr) << name;
      EXPECT_TRUE(f->GetGeometryRef()->IsValid()) << name << " fid " << f->GetFID();
    }
  }

  // A parking pose lands where the site -> WGS 84 transform puts it (7 decimals ~ 1 cm).
  Dataset ds = OpenVector(::testing::TempDir() + "/parking_poses.geojson");
  auto poses = Features(ds->GetLayer(0));
  ASSERT_FALSE(poses.empty());
  double x = s.parking.poses[0].position.x, y = s.parking.poses[0].position.y;
  ASSERT_TRUE(to_wgs84->Transform(1, &x, &y));
  const OGRPoint* pt = poses[0]->GetGeometryRef()->toPoint();
  EXPECT_NEAR(pt->getX(), x, 1.5e-7);  // longitude first
  EXPECT_NEAR(pt->getY(), y, 1.5e-7);
  EXPECT_GT(pt->getX(), 120.0);  // EPSG:6691 is Japan (zone 54N): lon ~141, lat ~35
  EXPECT_LT(pt->getY(), 46.0);

  // Region polygons keep their area within the reprojection's scale error.
  Dataset regions = OpenVector(::testing::TempDir() + "/regions.geojson");
  auto feats = Features(regions->GetLayer(0));
  ASSERT_EQ(feats.size(), s.semantic.regions.size());
  for (std::size_t i = 0; i < feats.size(); ++i) {
    std::unique_ptr<OGRGeometry> g(feats[i]->GetGeometryRef()->clone());
    g->assignSpatialReference(regions->GetLayer(0)->GetSpatialRef());
    ASSERT_EQ(g->transformTo(&site), OGRERR_NONE);
    EXPECT_NEAR(g->toMultiPolygon()->get_Area() / s.semantic.regions[i].area_m2, 1.0, 2e-3);
  }
}

TEST(FeatureWriterTest, RegionWithoutCellsFallsBackToItsRepairedContour) {
  const testing::ExportScene& s = Scene();
  // A bow-tie contour, as a pinched findContours outline can be.
  fuse::SemanticRegion r;
  r.object_class = ObjectClass::kBackhoe;
  r.outline = {{381000, 3951000}, {381010, 3951010}, {381010, 3951000}, {381000, 3951010}};
  r.area_m2 = 50.0;
  FeatureSet f;
  f.grid = s.grid;
  std::vector<fuse::SemanticRegion> regions = {r};
  f.regions = regions;
  VectorOptions o;
  o.layers = {FeatureLayer::kRegions};
  const std::string path = ::testing::TempDir() + "/bowtie.gpkg";
  ASSERT_TRUE(WriteFeatures(f, path, o).ok());
  Dataset ds = OpenVector(path);
  ASSERT_EQ(ds->GetLayerCount(), 1);
  auto feats = Features(ds->GetLayer(0));
  ASSERT_EQ(feats.size(), 1u);
  ASSERT_NE(feats[0]->GetGeometryRef(), nullptr);
  EXPECT_TRUE(feats[0]->GetGeometryRef()->IsValid());
  EXPECT_NEAR(feats[0]->GetGeometryRef()->toMultiPolygon()->get_Area(), 50.0, 1e-6);
}

TEST(FeatureWriterTest, EncodesInMemoryAndRejectsBadOptions) {
  const testing::ExportScene& s = Scene();
  auto bytes = EncodeFeatures(s.Features());
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  ASSERT_GT(bytes->size(), 16u);
  EXPECT_EQ(std::string(bytes->begin(), bytes->begin() + 15), "SQLite format 3");

  VectorOptions geojson;
  geojson.format = VectorFormat::kGeoJson;
  EXPECT_EQ(EncodeFeatures(s.Features(), geojson).status().code(),
            absl::StatusCode::kInvalidArgument);  // no layer named
  geojson.layers = {FeatureLayer::kPaths, FeatureLayer::kRegions};
  EXPECT_EQ(EncodeFeatures(s.Features(), geojson).status().code(),
            absl::StatusCode::kInvalidArgument);  // two layers
  VectorOptions twice;
  twice.layers = {FeatureLayer::kPaths, FeatureLayer::kPaths};
  EXPECT_EQ(EncodeFeatures(s.Features(), twice).status().code(),
            absl::StatusCode::kInvalidArgument);
  FeatureSet bad = s.Features();
  bad.grid.crs = "EPSG:99999";
  EXPECT_EQ(WriteFeatures(bad, ::testing::TempDir() + "/bad.gpkg").code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(WriteFeatures(s.Features(), "/nonexistent-dir/x.gpkg").code(),
            absl::StatusCode::kInternal);
  for (FeatureLayer l : kAllFeatureLayers) EXPECT_EQ(FeatureLayerFromName(FeatureLayerName(l)), l);
  EXPECT_FALSE(FeatureLayerFromName("nope").has_value());
}

}  // namespace
}  // namespace digmap::exporting
