// GeoTIFF writing through GDAL's C++ API.
#include "core/export/geotiff_writer.h"

#include <atomic>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>

#include "absl/strings/str_cat.h"
#include "cpl_conv.h"
#include "cpl_error.h"
#include "cpl_string.h"
#include "cpl_vsi.h"
#include "gdal_priv.h"
#include "ogr_spatialref.h"

namespace digmap::exporting {
namespace {

void RegisterOnce() {
  static std::once_flag once;
  std::call_once(once, [] { GDALAllRegister(); });
}

// Keeps GDAL quiet (no stderr) while we work; messages stay readable by CPLGetLastErrorMsg.
class QuietGdal {
 public:
  QuietGdal() { CPLPushErrorHandler(CPLQuietErrorHandler); }
  ~QuietGdal() { CPLPopErrorHandler(); }
  QuietGdal(const QuietGdal&) = delete;
  QuietGdal& operator=(const QuietGdal&) = delete;
};

struct DatasetCloser {
  void operator()(GDALDataset* ds) const {
    if (ds != nullptr) GDALClose(ds);
  }
};
using DatasetPtr = std::unique_ptr<GDALDataset, DatasetCloser>;

std::string LastGdalError() {
  const char* msg = CPLGetLastErrorMsg();
  return msg != nullptr && *msg != '\0' ? std::string(msg) : std::string("unknown GDAL error");
}

absl::Status CrsToWkt(const std::string& crs, std::string* wkt) {
  QuietGdal quiet;
  OGRSpatialReference srs;
  if (srs.SetFromUserInput(crs.c_str()) != OGRERR_NONE)
    return absl::InvalidArgumentError(absl::StrCat("unknown CRS '", crs, "'"));
  char* out = nullptr;
  if (srs.exportToWkt(&out) != OGRERR_NONE || out == nullptr) {
    CPLFree(out);
    return absl::InvalidArgumentError(absl::StrCat("cannot express CRS '", crs, "' as WKT"));
  }
  *wkt = out;
  CPLFree(out);
  return absl::OkStatus();
}

// Creates a GTiff dataset with georeferencing.
absl::Status CreateDataset(const SiteGrid& grid, int bands, GDALDataType type,
                           const std::string& path, const GeoTiffOptions& options, bool rgb,
                           DatasetPtr* out) {
  if (absl::Status st = options.Validate(); !st.ok()) return st;
  if (absl::Status st = grid.Validate(); !st.ok()) return st;
  RegisterOnce();
  std::string wkt;
  if (absl::Status st = CrsToWkt(grid.crs, &wkt); !st.ok()) return st;
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName("GTiff");
  if (driver == nullptr) return absl::InternalError("GDAL has no GTiff driver");
  CPLStringList opts;
  opts.SetNameValue("COMPRESS", options.compress.c_str());
  if (options.compress == "DEFLATE") {
    opts.SetNameValue("ZLEVEL", std::to_string(options.zlevel).c_str());
    if (type == GDT_Float32) opts.SetNameValue("PREDICTOR", "3");
  }
  QuietGdal quiet;
  if (options.tiled && grid.rows >= 256 && grid.cols >= 256) opts.SetNameValue("TILED", "YES");
  opts.SetNameValue("BIGTIFF", "IF_SAFER");
  if (rgb) opts.SetNameValue("PHOTOMETRIC", "RGB");
  opts.SetNameValue("INTERLEAVE", rgb ? "PIXEL" : "BAND");
  CPLErrorReset();
  DatasetPtr ds(driver->Create(path.c_str(), grid.cols, grid.rows, bands, type, opts.List()));
  if (ds == nullptr)
    return absl::InternalError(absl::StrCat("cannot create '", path, "': ", LastGdalError()));
  std::array<double, 6> gt = grid.GeoTransform();
  if (ds->SetGeoTransform(gt.data()) != CE_None || ds->SetProjection(wkt.c_str()) != CE_None)
    return absl::InternalError(absl::StrCat("cannot georeference '", path, "': ", LastGdalError()));
  *out = std::move(ds);
  return absl::OkStatus();
}

}  // namespace

absl::Status GeoTiffOptions::Validate() const {
  if (compress != "NONE" && compress != "DEFLATE" && compress != "LZW" && compress != "ZSTD")
    return absl::InvalidArgumentError(absl::StrCat(
        "GeoTiffOptions.compress must be NONE, DEFLATE, LZW or ZSTD, got '", compress, "'"));
  if (zlevel < 1 || zlevel > 9)
    return absl::InvalidArgumentError("GeoTiffOptions.zlevel must be in [1, 9]");
  return absl::OkStatus();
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
  DatasetPtr ds;
  if (absl::Status st = CreateDataset(grid, static_cast<int>(bands.size()), GDT_Float32, path,
                                      options, false, &ds);
      !st.ok())
    return st;
  QuietGdal quiet;
  for (std::size_t b = 0; b < bands.size(); ++b) {
    GDALRasterBand* band = ds->GetRasterBand(static_cast<int>(b) + 1);
    band->SetNoDataValue(std::numeric_limits<double>::quiet_NaN());
    if (b < band_names.size()) band->SetDescription(band_names[b].c_str());
    // RasterIO takes a non-const buffer even for writes.
    float* data = const_cast<float*>(bands[b]->data());
    if (band->RasterIO(GF_Write, 0, 0, grid.cols, grid.rows, data, grid.cols, grid.rows,
                       GDT_Float32, 0, 0) != CE_None)
      return absl::InternalError(absl::StrCat("cannot write '", path, "': ", LastGdalError()));
  }
  CPLErrorReset();
  GDALClose(ds.release());
  if (CPLGetLastErrorType() == CE_Failure || CPLGetLastErrorType() == CE_Fatal)
    return absl::InternalError(absl::StrCat("cannot finish '", path, "': ", LastGdalError()));
  return absl::OkStatus();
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

namespace {

// The bytes `write(path)` puts into a /vsimem/ file.
template <typename Write>
absl::StatusOr<std::vector<std::uint8_t>> EncodeInMemory(const Write& write) {
  static std::atomic<std::uint64_t> counter{0};
  const std::string name = absl::StrCat("/vsimem/digmap_encode_", counter.fetch_add(1), ".tif");
  if (auto st = write(name); !st.ok()) {
    VSIUnlink(name.c_str());
    return st;
  }
  vsi_l_offset len = 0;
  GByte* buf = VSIGetMemFileBuffer(name.c_str(), &len, /*bUnlinkAndSeize=*/TRUE);
  if (buf == nullptr) return absl::InternalError("GeoTIFF encoding lost its buffer");
  std::vector<std::uint8_t> out(buf, buf + len);
  VSIFree(buf);
  return out;
}

}  // namespace

absl::StatusOr<std::vector<std::uint8_t>> EncodeDemGeoTiff(const LayeredRaster& dem,
                                                           const GeoTiffOptions& options) {
  return EncodeInMemory(
      [&](const std::string& name) { return WriteDemGeoTiff(dem, name, options); });
}

absl::StatusOr<std::vector<std::uint8_t>> EncodeRgbGeoTiff(const SiteGrid& grid,
                                                           const std::vector<std::uint8_t>& rgb,
                                                           const GeoTiffOptions& options) {
  return EncodeInMemory(
      [&](const std::string& name) { return WriteRgbGeoTiff(grid, rgb, name, options); });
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
  DatasetPtr ds;
  if (absl::Status st = CreateDataset(grid, 3, GDT_Byte, path, options, true, &ds); !st.ok())
    return st;
  QuietGdal quiet;
  const GDALColorInterp interp[3] = {GCI_RedBand, GCI_GreenBand, GCI_BlueBand};
  for (int b = 0; b < 3; ++b) ds->GetRasterBand(b + 1)->SetColorInterpretation(interp[b]);
  int band_map[3] = {1, 2, 3};
  auto* data = const_cast<std::uint8_t*>(rgb.data());
  if (ds->RasterIO(GF_Write, 0, 0, grid.cols, grid.rows, data, grid.cols, grid.rows, GDT_Byte, 3,
                   band_map, 3, static_cast<GSpacing>(grid.cols) * 3, 1, nullptr) != CE_None)
    return absl::InternalError(absl::StrCat("cannot write '", path, "': ", LastGdalError()));
  CPLErrorReset();
  GDALClose(ds.release());
  if (CPLGetLastErrorType() == CE_Failure || CPLGetLastErrorType() == CE_Fatal)
    return absl::InternalError(absl::StrCat("cannot finish '", path, "': ", LastGdalError()));
  return absl::OkStatus();
}

int EpsgCodeOf(const std::string& crs) {
  QuietGdal quiet;
  OGRSpatialReference srs;
  if (srs.SetFromUserInput(crs.c_str()) != OGRERR_NONE) return 0;
  srs.AutoIdentifyEPSG();
  const char* auth = srs.GetAuthorityName(nullptr);
  const char* code = srs.GetAuthorityCode(nullptr);
  if (auth == nullptr || code == nullptr || std::string(auth) != "EPSG") return 0;
  return std::atoi(code);
}

}  // namespace digmap::exporting
