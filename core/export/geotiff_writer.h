// GeoTIFF writers (GDAL): Float32 DEMs and layers with NaN nodata, RGB orthophotos; plain
// tiled GeoTIFF or Cloud-Optimized GeoTIFF (COG), for the whole site or a cell window.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/export/window.h"
#include "core/grid/layer.h"
#include "core/grid/raster.h"
#include "core/grid/site_grid.h"

namespace digmap::exporting {

struct GeoTiffOptions {
  std::string compress = "DEFLATE";  // GDAL COMPRESS= value: NONE, DEFLATE, LZW, ZSTD
  int zlevel = 1;                    // DEFLATE level [1, 9] (1: fast)
  bool tiled = true;                 // 256 x 256 tiles (plain GeoTIFF; a COG is always tiled)
  // Cloud-Optimized GeoTIFF: GDAL's COG driver (CreateCopy from an in-memory dataset), 256 x
  // 256 tiles, internal overviews down to one tile, IFDs and tile index at the start of the
  // file, so HTTP range readers (QGIS, rasterio, titiler) fetch only what they show.
  bool cog = false;
  // COG overview resampling (GDAL RESAMPLING=): NEAREST keeps class and label values
  // intact; AVERAGE suits heights and potentials.
  std::string overview_resampling = "NEAREST";
  // Write only these cells; the geotransform's origin moves to the window's north-west
  // corner (WindowGrid). nullopt = the whole grid.
  std::optional<CellWindow> window;

  // INVALID_ARGUMENT naming the first bad field (the window is checked against the grid
  // when writing).
  [[nodiscard]] absl::Status Validate() const;
};

// Writes `bands` (all of the grid's size) as a Float32 GeoTIFF: geotransform from
// grid.GeoTransform() (of the window's grid when options.window is set), CRS from grid.crs
// (EPSG code or WKT, via OGRSpatialReference SetFromUserInput), nodata NaN on every band,
// band descriptions from `band_names`. INVALID_ARGUMENT for bad sizes, window or CRS;
// INTERNAL when GDAL fails (with its message).
[[nodiscard]] absl::Status WriteFloatGeoTiff(const SiteGrid& grid,
                                             const std::vector<const Layer*>& bands,
                                             const std::vector<std::string>& band_names,
                                             const std::string& path,
                                             const GeoTiffOptions& options = {});

// A DEM: 3 bands max, min, mean when all three layers exist, else 1 band "elevation" (or
// the "mean" layer). INVALID_ARGUMENT when neither exists.
[[nodiscard]] absl::Status WriteDemGeoTiff(const LayeredRaster& dem, const std::string& path,
                                           const GeoTiffOptions& options = {});

// WriteFloatGeoTiff into memory (GDAL /vsimem/): the file's bytes, e.g. for an export RPC
// that streams them.
[[nodiscard]] absl::StatusOr<std::vector<std::uint8_t>> EncodeFloatGeoTiff(
    const SiteGrid& grid, const std::vector<const Layer*>& bands,
    const std::vector<std::string>& band_names, const GeoTiffOptions& options = {});

// WriteDemGeoTiff into memory (GDAL /vsimem/): the file's bytes, e.g. for an upload.
[[nodiscard]] absl::StatusOr<std::vector<std::uint8_t>> EncodeDemGeoTiff(
    const LayeredRaster& dem, const GeoTiffOptions& options = {});

// One layer as a 1-band Float32 GeoTIFF (e.g. the per-cell label raster).
[[nodiscard]] absl::Status WriteLayerGeoTiff(const Layer& layer, const SiteGrid& grid,
                                             const std::string& path,
                                             const std::string& band_name = "value",
                                             const GeoTiffOptions& options = {});

// An RGB orthophoto: `rgb` holds rows x cols x 3 bytes, row-major (row 0 north), written as
// 3 Byte bands with PHOTOMETRIC=RGB on the same georeferencing.
[[nodiscard]] absl::Status WriteRgbGeoTiff(const SiteGrid& grid,
                                           const std::vector<std::uint8_t>& rgb,
                                           const std::string& path,
                                           const GeoTiffOptions& options = {});

// WriteRgbGeoTiff into memory: the file's bytes, e.g. for an upload.
[[nodiscard]] absl::StatusOr<std::vector<std::uint8_t>> EncodeRgbGeoTiff(
    const SiteGrid& grid, const std::vector<std::uint8_t>& rgb, const GeoTiffOptions& options = {});

// EPSG code of a CRS string ("EPSG:6691" or WKT with an authority); 0 when unknown.
[[nodiscard]] int EpsgCodeOf(const std::string& crs);

}  // namespace digmap::exporting
