// DEM ingest and writing through GDAL (C API): direct window copy or GDALWarp.
#include "core/io/dem_reader.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <mutex>
#include <string_view>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "cpl_conv.h"
#include "cpl_error.h"
#include "cpl_string.h"
#include "cpl_vsi.h"
#include "gdal.h"
#include "gdal_utils.h"
#include "ogr_srs_api.h"

namespace digmap::io {
namespace {

void EnsureGdalRegistered() {
  static std::once_flag once;
  std::call_once(once, [] { GDALAllRegister(); });
}

// Silences GDAL's stderr output for the scope; errors are read with LastGdalError().
class QuietGdalErrors {
 public:
  QuietGdalErrors() {
    CPLPushErrorHandler(CPLQuietErrorHandler);
    CPLErrorReset();
  }
  ~QuietGdalErrors() { CPLPopErrorHandler(); }
  QuietGdalErrors(const QuietGdalErrors&) = delete;
  QuietGdalErrors& operator=(const QuietGdalErrors&) = delete;
};

std::string LastGdalError() {
  const char* msg = CPLGetLastErrorMsg();
  return (msg != nullptr && *msg != '\0') ? std::string(msg) : std::string("no detail from GDAL");
}

struct DatasetCloser {
  void operator()(void* ds) const {
    if (ds != nullptr) GDALClose(ds);
  }
};
using DatasetPtr = std::unique_ptr<void, DatasetCloser>;

struct SrsDeleter {
  void operator()(void* srs) const {
    if (srs != nullptr) OSRDestroySpatialReference(srs);
  }
};
using SrsPtr = std::unique_ptr<void, SrsDeleter>;

std::atomic<std::uint64_t> g_vsimem_counter{0};

std::string VsimemName(std::string_view tag) {
  return absl::StrCat("/vsimem/digmap_", std::string(tag), "_",
                      g_vsimem_counter.fetch_add(1, std::memory_order_relaxed), ".tif");
}

absl::StatusOr<DatasetPtr> OpenRaster(const std::string& path, const std::string& label) {
  GDALDatasetH ds =
      GDALOpenEx(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY, nullptr, nullptr, nullptr);
  if (ds == nullptr) {
    return absl::InvalidArgumentError(
        absl::StrCat(label, ": not a raster GDAL can read (", LastGdalError(), ")"));
  }
  return DatasetPtr(ds);
}

absl::Status CheckFile(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    return absl::NotFoundError(absl::StrCat("DEM file not found: ", path));
  if (std::filesystem::is_regular_file(path, ec) && std::filesystem::file_size(path, ec) == 0)
    return absl::InvalidArgumentError(absl::StrCat("DEM file is empty: ", path));
  return absl::OkStatus();
}

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

const char* ResamplingName(Resampling r) {
  switch (r) {
    case Resampling::kNearest:
      return "near";
    case Resampling::kBilinear:
      return "bilinear";
    case Resampling::kAverage:
      return "average";
  }
  return "near";
}

// Layer names for the bands, in band order.
std::vector<std::string> BandLayerNames(GDALDatasetH ds, int bands) {
  if (bands == 1) return {std::string(layers::kElevation)};
  std::vector<std::string> names = {std::string(layers::kMax), std::string(layers::kMin),
                                    std::string(layers::kMean)};
  std::vector<std::string> desc;
  for (int b = 1; b <= 3; ++b) desc.push_back(Lower(GDALGetDescription(GDALGetRasterBand(ds, b))));
  std::vector<std::string> sorted = desc;
  std::sort(sorted.begin(), sorted.end());
  if (sorted == std::vector<std::string>{"max", "mean", "min"}) return desc;
  return names;
}

absl::StatusOr<LayeredRaster> ReadOpened(GDALDatasetH ds, const SiteGrid& site,
                                         const DemReadOptions& options, const std::string& label) {
  const int cols = GDALGetRasterXSize(ds), rows = GDALGetRasterYSize(ds);
  const int bands = GDALGetRasterCount(ds);
  if (rows <= 0 || cols <= 0 || bands <= 0)
    return absl::InvalidArgumentError(absl::StrCat(label, ": raster is empty"));
  if (static_cast<std::int64_t>(rows) * cols > options.max_source_cells) {
    return absl::ResourceExhaustedError(absl::StrCat(label, ": ", rows, " x ", cols,
                                                     " cells exceed max_source_cells ",
                                                     options.max_source_cells));
  }
  if (bands != 1 && bands != 3) {
    return absl::InvalidArgumentError(
        absl::StrCat(label, ": has ", bands, " bands; a DEM has 1 (height) or 3 (max/min/mean)"));
  }
  for (int b = 1; b <= bands; ++b) {
    if (GDALDataTypeIsComplex(GDALGetRasterDataType(GDALGetRasterBand(ds, b))))
      return absl::InvalidArgumentError(absl::StrCat(label, ": complex band data"));
  }
  double gt[6];
  if (GDALGetGeoTransform(ds, gt) != CE_None) {
    return absl::FailedPreconditionError(
        absl::StrCat(label, ": not georeferenced (no geotransform)"));
  }
  SrsPtr site_srs(OSRNewSpatialReference(nullptr));
  if (OSRSetFromUserInput(site_srs.get(), site.crs.c_str()) != OGRERR_NONE)
    return absl::InvalidArgumentError(absl::StrCat("site CRS not understood: ", site.crs));
  OSRSetAxisMappingStrategy(site_srs.get(), OAMS_TRADITIONAL_GIS_ORDER);
  OGRSpatialReferenceH file_srs = GDALGetSpatialRef(ds);
  const bool has_crs = file_srs != nullptr;
  bool same_crs = true;
  if (!has_crs) {
    if (!options.assume_site_crs) {
      return absl::FailedPreconditionError(absl::StrCat(
          label, ": has no CRS (set assume_site_crs to take it as the site's ", site.crs, ")"));
    }
  } else {
    same_crs = OSRIsSame(file_srs, site_srs.get()) != 0;
    if (!same_crs) {
      SrsPtr src(OSRClone(file_srs));
      OSRSetAxisMappingStrategy(src.get(), OAMS_TRADITIONAL_GIS_ORDER);
      OGRCoordinateTransformationH ct = OCTNewCoordinateTransformation(src.get(), site_srs.get());
      if (ct == nullptr) {
        const char* name = OSRGetName(file_srs);
        return absl::FailedPreconditionError(
            absl::StrCat(label, ": no transformation from its CRS '", name ? name : "?",
                         "' to the site CRS ", site.crs, " (", LastGdalError(), ")"));
      }
      OCTDestroyCoordinateTransformation(ct);
    }
  }
  const std::vector<std::string> names = BandLayerNames(ds, bands);
  LayeredRaster out(site);
  std::vector<Layer*> layer_ptrs;
  for (const std::string& name : names) layer_ptrs.push_back(&out.Add(name, kMissing));

  const double cs = site.cell_size;
  const double site_top = site.origin_y + site.rows * cs;
  const double col_off_f = (gt[0] - site.origin_x) / cs;
  const double row_off_f = (site_top - gt[3]) / cs;
  const bool aligned = same_crs && gt[2] == 0.0 && gt[4] == 0.0 &&
                       std::fabs(gt[1] - cs) <= 1e-9 * cs && std::fabs(gt[5] + cs) <= 1e-9 * cs &&
                       std::fabs(col_off_f - std::round(col_off_f)) < 1e-6 &&
                       std::fabs(row_off_f - std::round(row_off_f)) < 1e-6 &&
                       std::fabs(col_off_f) < 1e9 && std::fabs(row_off_f) < 1e9;
  if (aligned) {
    const std::int64_t col_off = std::llround(col_off_f), row_off = std::llround(row_off_f);
    const std::int64_t c0 = std::max<std::int64_t>(0, col_off);
    const std::int64_t c1 = std::min<std::int64_t>(site.cols, col_off + cols);
    const std::int64_t r0 = std::max<std::int64_t>(0, row_off);
    const std::int64_t r1 = std::min<std::int64_t>(site.rows, row_off + rows);
    if (c0 < c1 && r0 < r1) {
      for (int b = 0; b < bands; ++b) {
        GDALRasterBandH band = GDALGetRasterBand(ds, b + 1);
        Layer& layer = *layer_ptrs[b];
        float* dst = layer.data() + r0 * site.cols + c0;
        const int w = static_cast<int>(c1 - c0), h = static_cast<int>(r1 - r0);
        if (GDALRasterIO(band, GF_Read, static_cast<int>(c0 - col_off),
                         static_cast<int>(r0 - row_off), w, h, dst, w, h, GDT_Float32, 0,
                         static_cast<GSpacing>(site.cols) * sizeof(float)) != CE_None) {
          return absl::InvalidArgumentError(
              absl::StrCat(label, ": reading band ", b + 1, " failed (", LastGdalError(), ")"));
        }
        int has_nodata = 0;
        const double nodata = GDALGetRasterNoDataValue(band, &has_nodata);
        if (has_nodata && !std::isnan(nodata)) {
          const float nd = static_cast<float>(nodata);
          for (std::int64_t r = r0; r < r1; ++r) {
            float* row = layer.row_ptr(static_cast<int>(r));
            for (std::int64_t c = c0; c < c1; ++c)
              if (row[c] == nd) row[c] = kMissing;
          }
        }
      }
    }
  } else {
    GDALDriverH mem = GDALGetDriverByName("MEM");
    if (mem == nullptr) return absl::InternalError("GDAL MEM driver missing");
    DatasetPtr dst(GDALCreate(mem, "", site.cols, site.rows, bands, GDT_Float32, nullptr));
    if (dst == nullptr)
      return absl::InternalError(absl::StrCat("GDAL MEM dataset: ", LastGdalError()));
    const std::array<double, 6> sgt = site.GeoTransform();
    GDALSetGeoTransform(dst.get(), const_cast<double*>(sgt.data()));
    char* wkt = nullptr;
    OSRExportToWkt(site_srs.get(), &wkt);
    GDALSetProjection(dst.get(), wkt);
    CPLFree(wkt);
    for (int b = 1; b <= bands; ++b) {
      GDALRasterBandH band = GDALGetRasterBand(dst.get(), b);
      GDALSetRasterNoDataValue(band, std::numeric_limits<double>::quiet_NaN());
    }
    CPLStringList argv;
    argv.AddString("-r");
    argv.AddString(ResamplingName(options.resampling));
    argv.AddString("-wo");
    argv.AddString("INIT_DEST=NO_DATA");
    argv.AddString("-dstnodata");
    argv.AddString("nan");
    if (!has_crs) {
      argv.AddString("-s_srs");
      argv.AddString(site.crs.c_str());
    }
    GDALWarpAppOptions* wo = GDALWarpAppOptionsNew(argv.List(), nullptr);
    if (wo == nullptr) return absl::InternalError("GDALWarpAppOptionsNew failed");
    int usage_error = 0;
    GDALDatasetH srcs[1] = {ds};
    GDALDatasetH res = GDALWarp(nullptr, dst.get(), 1, srcs, wo, &usage_error);
    GDALWarpAppOptionsFree(wo);
    if (res == nullptr) {
      return absl::FailedPreconditionError(
          absl::StrCat(label, ": warping onto the site grid failed (", LastGdalError(), ")"));
    }
    for (int b = 0; b < bands; ++b) {
      GDALRasterBandH band = GDALGetRasterBand(dst.get(), b + 1);
      if (GDALRasterIO(band, GF_Read, 0, 0, site.cols, site.rows, layer_ptrs[b]->data(), site.cols,
                       site.rows, GDT_Float32, 0, 0) != CE_None) {
        return absl::InternalError(absl::StrCat(label, ": reading warped band failed"));
      }
    }
  }
  std::int64_t valid = 0;
  for (const Layer* l : layer_ptrs) valid += l->CountValid();
  if (valid == 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        label, ": no valid height on the site grid (all nodata, or no overlap with the site)"));
  }
  return out;
}

absl::Status CheckRead(const SiteGrid& site, const DemReadOptions& options) {
  DIGMAP_RETURN_IF_ERROR(options.Validate());
  DIGMAP_RETURN_IF_ERROR(site.Validate());
  if (site.num_cells() > options.max_site_cells) {
    return absl::ResourceExhaustedError(absl::StrCat("site grid of ", site.num_cells(),
                                                     " cells exceeds max_site_cells ",
                                                     options.max_site_cells));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status DemReadOptions::Validate() const {
  if (max_source_cells < 1) return absl::InvalidArgumentError("max_source_cells must be >= 1");
  if (max_site_cells < 1) return absl::InvalidArgumentError("max_site_cells must be >= 1");
  return absl::OkStatus();
}

absl::StatusOr<LayeredRaster> ReadDem(const std::string& path, const SiteGrid& site,
                                      const DemReadOptions& options) {
  DIGMAP_RETURN_IF_ERROR(CheckRead(site, options));
  DIGMAP_RETURN_IF_ERROR(CheckFile(path));
  EnsureGdalRegistered();
  QuietGdalErrors quiet;
  DIGMAP_ASSIGN_OR_RETURN(DatasetPtr ds, OpenRaster(path, path));
  return ReadOpened(ds.get(), site, options, path);
}

namespace {

// An upload's bytes through /vsimem/ onto `site`; `label` names it in errors.
absl::StatusOr<LayeredRaster> ReadBuffer(std::span<const std::uint8_t> bytes, const SiteGrid& site,
                                         const DemReadOptions& options, const std::string& label) {
  DIGMAP_RETURN_IF_ERROR(CheckRead(site, options));
  if (bytes.empty()) return absl::InvalidArgumentError(absl::StrCat(label, " is empty"));
  EnsureGdalRegistered();
  QuietGdalErrors quiet;
  const std::string name = VsimemName("upload");
  VSILFILE* f = VSIFileFromMemBuffer(name.c_str(), const_cast<GByte*>(bytes.data()),
                                     static_cast<vsi_l_offset>(bytes.size()), FALSE);
  if (f == nullptr) return absl::InternalError("cannot map the upload into /vsimem/");
  VSIFCloseL(f);
  absl::StatusOr<LayeredRaster> result;
  {
    absl::StatusOr<DatasetPtr> ds = OpenRaster(name, label);
    if (!ds.ok()) {
      result = ds.status();
    } else {
      result = ReadOpened(ds->get(), site, options, label);
    }
  }
  VSIUnlink(name.c_str());
  return result;
}

}  // namespace

absl::StatusOr<LayeredRaster> ReadDemFromBuffer(std::span<const std::uint8_t> bytes,
                                                const SiteGrid& site,
                                                const DemReadOptions& options) {
  return ReadBuffer(bytes, site, options, "DEM upload");
}

absl::StatusOr<OrthophotoRaster> ReadOrthophotoFromBuffer(std::span<const std::uint8_t> bytes,
                                                          const SiteGrid& site,
                                                          const DemReadOptions& options) {
  DemReadOptions opts = options;
  opts.resampling = Resampling::kNearest;  // colours are not averaged across a warp
  auto bands = ReadBuffer(bytes, site, opts, "orthophoto");
  if (!bands.ok()) return bands.status();
  // ReadOpened names the three bands max, min, mean in band order.
  if (!bands->Has(layers::kMax) || !bands->Has(layers::kMin) || !bands->Has(layers::kMean)) {
    return absl::InvalidArgumentError("orthophoto: has 1 band; an orthophoto has 3 (r, g, b)");
  }
  const Layer* channel[3] = {&bands->at(layers::kMax), &bands->at(layers::kMin),
                             &bands->at(layers::kMean)};
  OrthophotoRaster out;
  out.rows = site.rows;
  out.cols = site.cols;
  const std::size_t n = static_cast<std::size_t>(site.rows) * site.cols;
  out.rgb.assign(3 * n, 0);
  out.covered.assign(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    bool covered = true;
    for (int b = 0; b < 3; ++b) {
      const float v = channel[b]->data()[i];
      if (std::isnan(v)) {
        covered = false;
        continue;
      }
      out.rgb[3 * i + b] = static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
    }
    out.covered[i] = covered ? 1 : 0;
  }
  return out;
}

absl::Status WarmUpDemReader(const std::string& crs) {
  EnsureGdalRegistered();
  QuietGdalErrors quiet;
  SrsPtr srs(OSRNewSpatialReference(nullptr));
  if (OSRSetFromUserInput(srs.get(), crs.c_str()) != OGRERR_NONE) {
    return absl::InvalidArgumentError(absl::StrCat("unknown CRS '", crs, "'"));
  }
  return absl::OkStatus();
}

absl::StatusOr<DemInfo> InspectDem(const std::string& path) {
  DIGMAP_RETURN_IF_ERROR(CheckFile(path));
  EnsureGdalRegistered();
  QuietGdalErrors quiet;
  DIGMAP_ASSIGN_OR_RETURN(DatasetPtr ds, OpenRaster(path, path));
  DemInfo info;
  info.cols = GDALGetRasterXSize(ds.get());
  info.rows = GDALGetRasterYSize(ds.get());
  info.bands = GDALGetRasterCount(ds.get());
  info.has_geotransform = GDALGetGeoTransform(ds.get(), info.geotransform.data()) == CE_None;
  OGRSpatialReferenceH srs = GDALGetSpatialRef(ds.get());
  if (srs != nullptr) {
    char* wkt = nullptr;
    OSRExportToWkt(srs, &wkt);
    if (wkt != nullptr) info.crs_wkt = wkt;
    CPLFree(wkt);
  }
  if (info.bands > 0) {
    int has = 0;
    info.nodata = GDALGetRasterNoDataValue(GDALGetRasterBand(ds.get(), 1), &has);
    info.has_nodata = has != 0;
  }
  return info;
}

}  // namespace digmap::io
