// GeoTIFF and COG writing through GDAL's C++ API.
#include "core/export/geotiff_writer.h"

#include <cmath>
#include <cstdlib>
#include <limits>
#include <memory>

#include "absl/strings/str_cat.h"
#include "core/export/gdal_util.h"
#include "cpl_conv.h"
#include "cpl_string.h"
#include "gdal_priv.h"
#include "ogr_spatialref.h"

namespace digmap::exporting {
namespace {

using internal::DatasetPtr;
using internal::LastGdalError;
using internal::QuietGdal;

absl::Status CrsToWkt(const std::string& crs, std::string* wkt) {
  absl::StatusOr<OGRSpatialReference> srs = internal::SpatialRefOf(crs);
  if (!srs.ok()) return srs.status();
  QuietGdal quiet;
  char* out = nullptr;
  if (srs->exportToWkt(&out) != OGRERR_NONE || out == nullptr) {
    CPLFree(out);
    return absl::InvalidArgumentError(absl::StrCat("cannot express CRS '", crs, "' as WKT"));
  }
  *wkt = out;
  CPLFree(out);
  return absl::OkStatus();
}

// A dataset being written: the GTiff file itself, or (COG) an in-memory dataset that
// Finish() copies into the file. `window` is the part of the site grid it covers.
struct Target {
  DatasetPtr ds;
  CellWindow window;
  std::string path;
  GeoTiffOptions options;
  GDALDataType type = GDT_Float32;
};

// Creation options of the GTiff or COG driver.
CPLStringList DriverOptions(const GeoTiffOptions& options, GDALDataType type, bool rgb,
                            const CellWindow& out) {
  CPLStringList opts;
  opts.SetNameValue("COMPRESS", options.compress.c_str());
  opts.SetNameValue("BIGTIFF", "IF_SAFER");
  if (options.cog) {
    opts.SetNameValue("BLOCKSIZE", "256");
    opts.SetNameValue("OVERVIEWS", "AUTO");
    opts.SetNameValue("RESAMPLING", options.overview_resampling.c_str());
    if (options.compress == "DEFLATE")
      opts.SetNameValue("LEVEL", std::to_string(options.zlevel).c_str());
    // YES picks the floating-point predictor (3) for Float32 and horizontal (2) for Byte.
    if (options.compress != "NONE") opts.SetNameValue("PREDICTOR", "YES");
    return opts;
  }
  if (options.compress == "DEFLATE")
    opts.SetNameValue("ZLEVEL", std::to_string(options.zlevel).c_str());
  // The floating-point predictor helps DEFLATE, LZW and ZSTD alike (ZSTD without it came out
  // 30% larger than DEFLATE on a 4M-cell DEM).
  if (options.compress != "NONE" && type == GDT_Float32) opts.SetNameValue("PREDICTOR", "3");
  if (options.tiled && out.rows >= 256 && out.cols >= 256) opts.SetNameValue("TILED", "YES");
  if (rgb) opts.SetNameValue("PHOTOMETRIC", "RGB");
  opts.SetNameValue("INTERLEAVE", rgb ? "PIXEL" : "BAND");
  return opts;
}

// Creates the dataset of `grid`'s window with georeferencing.
absl::Status CreateTarget(const SiteGrid& grid, int bands, GDALDataType type,
                          const std::string& path, const GeoTiffOptions& options, bool rgb,
                          Target* target) {
  if (absl::Status st = options.Validate(); !st.ok()) return st;
  if (absl::Status st = grid.Validate(); !st.ok()) return st;
  const CellWindow window = options.window.value_or(FullWindow(grid));
  absl::StatusOr<SiteGrid> out = WindowGrid(grid, window);
  if (!out.ok()) return out.status();
  internal::RegisterGdalOnce();
  std::string wkt;
  if (absl::Status st = CrsToWkt(grid.crs, &wkt); !st.ok()) return st;
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName(options.cog ? "MEM" : "GTiff");
  if (driver == nullptr)
    return absl::InternalError(
        absl::StrCat("GDAL has no ", options.cog ? "MEM" : "GTiff", " driver"));
  CPLStringList opts;
  if (!options.cog) opts = DriverOptions(options, type, rgb, window);
  QuietGdal quiet;
  CPLErrorReset();
  DatasetPtr ds(driver->Create(options.cog ? "" : path.c_str(), out->cols, out->rows, bands, type,
                               opts.List()));
  if (ds == nullptr)
    return absl::InternalError(absl::StrCat("cannot create '", path, "': ", LastGdalError()));
  std::array<double, 6> gt = out->GeoTransform();
  if (ds->SetGeoTransform(gt.data()) != CE_None || ds->SetProjection(wkt.c_str()) != CE_None)
    return absl::InternalError(absl::StrCat("cannot georeference '", path, "': ", LastGdalError()));
  *target = Target{std::move(ds), window, path, options, type};
  return absl::OkStatus();
}

// Closes a plain GeoTIFF, or copies the in-memory dataset into the COG file.
absl::Status Finish(Target target, bool rgb) {
  if (!target.options.cog) return internal::CloseDataset(std::move(target.ds), target.path);
  GDALDriver* cog = GetGDALDriverManager()->GetDriverByName("COG");
  if (cog == nullptr) return absl::InternalError("GDAL has no COG driver (GDAL >= 3.1 needed)");
  CPLStringList opts = DriverOptions(target.options, target.type, rgb, target.window);
  QuietGdal quiet;
  CPLErrorReset();
  DatasetPtr file(cog->CreateCopy(target.path.c_str(), target.ds.get(), /*bStrict=*/FALSE,
                                  opts.List(), nullptr, nullptr));
  if (file == nullptr)
    return absl::InternalError(
        absl::StrCat("cannot create COG '", target.path, "': ", LastGdalError()));
  return internal::CloseDataset(std::move(file), target.path);
}

}  // namespace

absl::Status GeoTiffOptions::Validate() const {
  if (compress != "NONE" && compress != "DEFLATE" && compress != "LZW" && compress != "ZSTD")
    return absl::InvalidArgumentError(absl::StrCat(
        "GeoTiffOptions.compress must be NONE, DEFLATE, LZW or ZSTD, got '", compress, "'"));
  if (zlevel < 1 || zlevel > 9)
    return absl::InvalidArgumentError("GeoTiffOptions.zlevel must be in [1, 9]");
  for (const char* r : {"NEAREST", "AVERAGE", "BILINEAR", "CUBIC", "MODE", "RMS"}) {
    if (overview_resampling == r) return absl::OkStatus();
  }
  return absl::InvalidArgumentError(absl::StrCat(
      "GeoTiffOptions.overview_resampling must be NEAREST, AVERAGE, BILINEAR, CUBIC, MODE or "
      "RMS, got '",
      overview_resampling, "'"));
}

absl::Status WriteFloatGeoTiff(const SiteGrid& grid, const std::vector<const Layer*>& bands,
                               const std::vector<std::string>& band_names, const std::string& path,
                               const GeoTiffOptions& options) {
  if (bands.empty()) return absl::InvalidArgumentError("no bands to write");
  for (const Layer* l : bands) {
    if (l == nullptr || l->rows() != grid.rows || l->cols() != grid.cols)
      return absl::InvalidArgumentError(
          absl::StrCat("band size differs from the grid (", grid.rows, " x ", grid.cols, ")"));
  }
  Target t;
  if (absl::Status st =
          CreateTarget(grid, static_cast<int>(bands.size()), GDT_Float32, path, options, false, &t);
      !st.ok())
    return st;
  QuietGdal quiet;
  const CellWindow& w = t.window;
  for (std::size_t b = 0; b < bands.size(); ++b) {
    GDALRasterBand* band = t.ds->GetRasterBand(static_cast<int>(b) + 1);
    band->SetNoDataValue(std::numeric_limits<double>::quiet_NaN());
    if (b < band_names.size()) band->SetDescription(band_names[b].c_str());
    // The window's first cell; rows are grid.cols floats apart. RasterIO takes a non-const
    // buffer even for writes.
    float* data = const_cast<float*>(bands[b]->row_ptr(w.row)) + w.col;
    if (band->RasterIO(GF_Write, 0, 0, w.cols, w.rows, data, w.cols, w.rows, GDT_Float32,
                       sizeof(float), static_cast<GSpacing>(grid.cols) * sizeof(float)) != CE_None)
      return absl::InternalError(absl::StrCat("cannot write '", path, "': ", LastGdalError()));
  }
  return Finish(std::move(t), /*rgb=*/false);
}

absl::Status WriteDemGeoTiff(const LayeredRaster& dem, const std::string& path,
                             const GeoTiffOptions& options) {
  if (dem.Has(layers::kMax) && dem.Has(layers::kMin) && dem.Has(layers::kMean)) {
    return WriteFloatGeoTiff(dem.grid(),
                             {&dem.at(layers::kMax), &dem.at(layers::kMin), &dem.at(layers::kMean)},
                             {"max", "min", "mean"}, path, options);
  }
  for (std::string_view name : {layers::kElevation, layers::kMean}) {
    if (dem.Has(name))
      return WriteFloatGeoTiff(dem.grid(), {&dem.at(name)}, {"elevation"}, path, options);
  }
  return absl::InvalidArgumentError("DEM has neither max/min/mean nor an elevation layer");
}

absl::StatusOr<std::vector<std::uint8_t>> EncodeFloatGeoTiff(
    const SiteGrid& grid, const std::vector<const Layer*>& bands,
    const std::vector<std::string>& band_names, const GeoTiffOptions& options) {
  return internal::EncodeInMemory(".tif", [&](const std::string& name) {
    return WriteFloatGeoTiff(grid, bands, band_names, name, options);
  });
}

absl::StatusOr<std::vector<std::uint8_t>> EncodeDemGeoTiff(const LayeredRaster& dem,
                                                           const GeoTiffOptions& options) {
  return internal::EncodeInMemory(
      ".tif", [&](const std::string& name) { return WriteDemGeoTiff(dem, name, options); });
}

absl::StatusOr<std::vector<std::uint8_t>> EncodeRgbGeoTiff(const SiteGrid& grid,
                                                           const std::vector<std::uint8_t>& rgb,
                                                           const GeoTiffOptions& options) {
  return internal::EncodeInMemory(
      ".tif", [&](const std::string& name) { return WriteRgbGeoTiff(grid, rgb, name, options); });
}

absl::Status WriteLayerGeoTiff(const Layer& layer, const SiteGrid& grid, const std::string& path,
                               const std::string& band_name, const GeoTiffOptions& options) {
  return WriteFloatGeoTiff(grid, {&layer}, {band_name}, path, options);
}

absl::Status WriteRgbGeoTiff(const SiteGrid& grid, const std::vector<std::uint8_t>& rgb,
                             const std::string& path, const GeoTiffOptions& options) {
  if (static_cast<std::int64_t>(rgb.size()) != grid.num_cells() * 3)
    return absl::InvalidArgumentError(absl::StrCat(
        "RGB buffer has ", rgb.size(), " bytes, the grid needs ", grid.num_cells() * 3));
  Target t;
  if (absl::Status st = CreateTarget(grid, 3, GDT_Byte, path, options, true, &t); !st.ok())
    return st;
  QuietGdal quiet;
  const GDALColorInterp interp[3] = {GCI_RedBand, GCI_GreenBand, GCI_BlueBand};
  for (int b = 0; b < 3; ++b) t.ds->GetRasterBand(b + 1)->SetColorInterpretation(interp[b]);
  int band_map[3] = {1, 2, 3};
  const CellWindow& w = t.window;
  auto* data = const_cast<std::uint8_t*>(rgb.data()) +
               (static_cast<std::size_t>(w.row) * grid.cols + w.col) * 3;
  if (t.ds->RasterIO(GF_Write, 0, 0, w.cols, w.rows, data, w.cols, w.rows, GDT_Byte, 3, band_map, 3,
                     static_cast<GSpacing>(grid.cols) * 3, 1, nullptr) != CE_None)
    return absl::InternalError(absl::StrCat("cannot write '", path, "': ", LastGdalError()));
  return Finish(std::move(t), /*rgb=*/true);
}

int EpsgCodeOf(const std::string& crs) {
  absl::StatusOr<OGRSpatialReference> srs = internal::SpatialRefOf(crs);
  if (!srs.ok()) return 0;
  QuietGdal quiet;
  srs->AutoIdentifyEPSG();
  const char* auth = srs->GetAuthorityName(nullptr);
  const char* code = srs->GetAuthorityCode(nullptr);
  if (auth == nullptr || code == nullptr || std::string(auth) != "EPSG") return 0;
  return std::atoi(code);
}

}  // namespace digmap::exporting
