# digmap::export: writers for simulator and pipeline outputs (GeoTIFF/COG via GDAL, PLY, LAS).
digmap_library(export
  SOURCES gdal_util.cc window.cc geotiff_writer.cc point_cloud_writer.cc cell_polygons.cc
  DEPS digmap::grid digmap::common absl::status absl::statusor absl::function_ref
  PRIVATE_DEPS GDAL::GDAL absl::strings absl::str_format)

# GIS and robotics exports of the semantic map: GeoPackage/GeoJSON features (OGR) and nav2
# map_server YAML + PGM. They read the plan, fuse and reloc types, which are added after
# this folder (target names resolve at generation time).
set(_export_needs objects fuse plan reloc)
set(_export_missing "")
foreach(m ${_export_needs})
  if(m IN_LIST DIGMAP_SKIP_MODULES)
    list(APPEND _export_missing ${m})
  endif()
endforeach()
if(NOT _export_missing)
  digmap_library(export_gis
    SOURCES feature_writer.cc nav2_map.cc
    DEPS digmap::export digmap::objects digmap::fuse digmap::plan digmap::reloc digmap::grid
         digmap::common absl::status absl::statusor absl::span
    PRIVATE_DEPS GDAL::GDAL absl::strings absl::str_format)
endif()
