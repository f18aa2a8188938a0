// A small site with every kind of exportable result, built by the real core calls (fused
// fields -> regions, costmap, parking, A*, node map), for the export tests and samples.
#pragma once

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "core/export/feature_writer.h"
#include "core/fuse/semantic_regions.h"
#include "core/grid/layer.h"
#include "core/objects/detection.h"
#include "core/plan/costmap.h"
#include "core/plan/parking.h"
#include "core/plan/path_planner.h"
#include "core/reloc/semantic_map.h"
#include "tests/core/plan/test_maps.h"

namespace digmap::exporting::testing {

struct ExportScene {
  SiteGrid grid = plan::testing::Grid(200, 240);  // 50 x 60 m at 0.25 m, EPSG:6691
  Layer known{200, 240, 100.0f};                  // DEM mean: NaN = no data
  Layer objects{200, 240, kMissing};              // height above ground of object cells
  fuse::SemanticMap semantic;
  std::unique_ptr<plan::Costmap> costmap;
  std::vector<Detection> detections;
  plan::ParkingResult parking;
  std::vector<plan::PlannedPath> paths;
  reloc::NodeMap nodes;
  std::vector<reloc::RoadNode> road_nodes;
  CellIndex object_cell{150, 40};  // one obstacle cell, away from the others

  [[nodiscard]] FeatureSet Features() const {
    FeatureSet f;
    f.grid = grid;
    f.detections = detections;
    f.regions = semantic.regions;
    f.parking = parking.poses;
    f.parking_class = ObjectClass::kDumpTruck;
    f.paths = paths;
    f.path_names = {"semantic", "obstacle_only"};
    f.nodes = &nodes;
    f.road_nodes = road_nodes;
    return f;
  }
};

// A detection whose footprint has a hole, a cell touching it only at a corner and a second
// piece touching the first diagonally.
inline Detection AwkwardDetection(std::int64_t id) {
  Detection d;
  d.id = id;
  d.object_class = ObjectClass::kSediment;
  d.confidence = 0.75f;
  d.max_height = 2.5f;
  for (int r = 20; r < 26; ++r)
    for (int c = 20; c < 26; ++c)
      if (!(r == 22 && c == 22) && !(r == 23 && c == 23)) d.footprint.cells.push_back({r, c});
  d.footprint.cells.push_back({26, 26});  // touches (25, 25) at one corner
  d.footprint.cells.push_back({27, 27});
  d.box = {{381006.0, 3951044.0}, 2.0, 1.5, 0.3};
  return d;
}

inline ExportScene BuildExportScene() {
  using plan::testing::FillRect;
  ExportScene s;
  for (int r = 0; r < 12; ++r)
    for (int c = 228; c < 240; ++c) s.known.at(r, c) = kMissing;  // an unflown corner
  // Dump-truck area east-west with a peak in the middle; a sediment ring (a region with a
  // hole); two construction-material blobs meeting diagonally (a pinched contour).
  Layer truck(200, 240, 0.0f), sediment(200, 240, 0.0f), material(200, 240, 0.0f);
  for (int r = 60; r < 100; ++r)
    for (int c = 60; c < 180; ++c)
      truck.at(r, c) = 0.5f + 0.4f * (1.0f - std::abs(c - 120) / 60.0f);
  FillRect(sediment, 120, 150, 170, 200, 0.8f);
  FillRect(sediment, 135, 165, 155, 185, 0.0f);
  FillRect(material, 20, 150, 40, 170, 0.6f);
  FillRect(material, 40, 170, 60, 190, 0.6f);
  s.semantic =
      plan::testing::MakeSemantic(s.grid, {{ObjectClass::kDumpTruck, truck},
                                           {ObjectClass::kSediment, sediment},
                                           {ObjectClass::kConstructionMaterial, material}});
  FillRect(s.objects, 70, 110, 90, 130, 2.0f);  // a parked truck on the hottest spot
  s.objects.at(s.object_cell) = 1.0f;
  plan::CostmapParams cp;
  cp.inflation_radius_m = 1.25;
  auto cm = plan::Costmap::Build(s.grid, {&s.objects, 0.5f, nullptr}, &s.semantic, cp);
  if (!cm.ok()) return s;
  s.costmap = std::make_unique<plan::Costmap>(*std::move(cm));

  Detection truck_det;
  truck_det.id = 1;
  truck_det.object_class = ObjectClass::kDumpTruck;
  truck_det.confidence = 0.9f;
  truck_det.max_height = 2.0f;
  for (int r = 70; r < 90; ++r)
    for (int c = 110; c < 130; ++c) truck_det.footprint.cells.push_back({r, c});
  truck_det.box = {s.grid.CellCenter({80, 120}), 5.0, 5.0, 0.0};
  s.detections = {truck_det, AwkwardDetection(2)};

  plan::ParkingRequest q;
  q.vehicle = {ObjectClass::kDumpTruck, 7.0, 2.5, 0.5};
  q.start = s.grid.CellCenter({190, 10});
  auto parking = plan::SuggestParking(*s.costmap, s.semantic, q);
  if (parking.ok()) s.parking = *std::move(parking);
  if (!s.parking.poses.empty()) {
    plan::PlannerWorkspace ws;
    plan::PathRequest pr;
    pr.start = q.start;
    pr.goal = s.parking.poses[0].position;
    auto report = plan::PlanPath(*s.costmap, pr, ws);
    if (report.ok()) {
      s.paths.push_back(report->semantic);
      if (report->obstacle_only) s.paths.push_back(*report->obstacle_only);
    }
  }

  std::vector<reloc::SemanticRegion> node_regions;
  for (const fuse::SemanticRegion& r : s.semantic.regions)
    node_regions.push_back({std::string(ObjectClassName(r.object_class)), r.outline, r.centroid});
  auto built = reloc::BuildNodeMap(node_regions, {{"site_office", {381005.0, 3951005.0}}});
  if (built.ok()) s.nodes = built->map;
  std::vector<reloc::TraversalPose> traversal;
  for (int i = 0; i <= 50; ++i) traversal.push_back({{381002.0 + i, 3951025.0}, 0.0});
  auto roads = reloc::BuildRoadNodes(s.nodes, traversal);
  if (roads.ok()) s.road_nodes = *std::move(roads);
  return s;
}

}  // namespace digmap::exporting::testing
