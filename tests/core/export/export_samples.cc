// Writes one file of every export kind into a folder, for the gdalinfo / ogrinfo check
// (gdal_cli_check.sh) and for looking at them in QGIS: export_samples OUT_DIR.
#include <cstdio>
#include <string>

#include "core/export/feature_writer.h"
#include "core/export/geotiff_writer.h"
#include "core/export/nav2_map.h"
#include "export_scene.h"

namespace {

bool Check(const absl::Status& st, const char* what) {
  if (!st.ok()) std::fprintf(stderr, "%s: %s\n", what, std::string(st.message()).c_str());
  return st.ok();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace digmap;
  using namespace digmap::exporting;
  if (argc != 2) {
    std::fprintf(stderr, "usage: export_samples OUT_DIR\n");
    return 2;
  }
  const std::string dir = argv[1];
  const testing::ExportScene s = testing::BuildExportScene();
  if (s.costmap == nullptr) return 1;
  bool ok = true;
  GeoTiffOptions cog;
  cog.cog = true;
  ok &= Check(WriteLayerGeoTiff(s.known, s.grid, dir + "/dem.tif", "elevation"), "dem.tif");
  ok &= Check(WriteLayerGeoTiff(s.known, s.grid, dir + "/dem_cog.tif", "elevation", cog),
              "dem_cog.tif");
  const Layer sediment = s.semantic.field(ObjectClass::kSediment).ToLayer();
  GeoTiffOptions window;
  window.window = CellWindow{100, 120, 100, 120};
  ok &=
      Check(WriteLayerGeoTiff(sediment, s.grid, dir + "/sediment_window.tif", "potential", window),
            "sediment_window.tif");
  ok &= Check(WriteFeatures(s.Features(), dir + "/features.gpkg"), "features.gpkg");
  VectorOptions geojson;
  geojson.format = VectorFormat::kGeoJson;
  geojson.layers = {FeatureLayer::kRegions};
  ok &= Check(WriteFeatures(s.Features(), dir + "/regions.geojson", geojson), "regions.geojson");
  auto occ = OccupancyFromCostmap(*s.costmap, &s.known);
  ok &= Check(occ.status(), "occupancy") && Check(WriteNav2Map(*occ, dir + "/map.yaml"), "map");
  auto speed = SpeedMask(s.semantic);
  ok &= Check(speed.status(), "speed mask") &&
        Check(WriteNav2Map(*speed, dir + "/speed_mask.yaml",
                           Nav2MaskOptions(Nav2Mask::kSpeedPercent)),
              "speed_mask");
  return ok ? 0 : 1;
}
