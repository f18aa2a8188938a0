// GeoTIFF DEM and orthophoto ingest through GDAL (C API): window copy or GDALWarp into
// NaN-filled buffers, units and scale applied, coverage and plausibility checked.
#include "core/io/dem_reader.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>
#include <memory>
#include <string_view>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/common/status_macros.h"
#include "core/io/crs.h"
#include "core/io/gdal_util.h"
#include "cpl_conv.h"
#include "cpl_string.h"
#include "gdal_utils.h"

namespace digmap::io {
namespace {

using internal::DatasetPtr;
using internal::SrsPtr;
using internal::TransformPtr;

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

// Where an input lies, in site coordinates, for messages.
struct Footprint {
  bool known = false;
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

// The file's georeference resolved against the site.
struct SourceGeo {
  std::array<double, 6> gt{};
  SrsPtr srs;             // horizontal CRS of the file's coordinates
  bool same_crs = false;  // as the site's
  Footprint footprint;
};

// Site bounds and the footprint's relation to them: "x a..b, y c..d (EPSG:n) lies 60.1 km
// south-west of the site (x ..., y ...)" or "... overlaps the site".
std::string WhereText(const Footprint& f, const SiteGrid& site, const std::string& crs_name) {
  const double sx0 = site.origin_x, sy0 = site.origin_y;
  const double sx1 = sx0 + site.width_m(), sy1 = sy0 + site.height_m();
  const std::string site_text =
      absl::StrFormat("the site spans x %.1f..%.1f, y %.1f..%.1f", sx0, sx1, sy0, sy1);
  if (!f.known) return absl::StrCat("its footprint cannot be placed in the site CRS; ", site_text);
  std::string text = absl::StrFormat("its footprint is x %.1f..%.1f, y %.1f..%.1f in %s", f.x0,
                                     f.x1, f.y0, f.y1, crs_name);
  const double dx = std::max({0.0, sx0 - f.x1, f.x0 - sx1});
  const double dy = std::max({0.0, sy0 - f.y1, f.y0 - sy1});
  if (dx == 0 && dy == 0) return absl::StrCat(text, ", overlapping the site (", site_text, ")");
  const double ex = 0.5 * (f.x0 + f.x1) - 0.5 * (sx0 + sx1);
  const double ey = 0.5 * (f.y0 + f.y1) - 0.5 * (sy0 + sy1);
  static const char* kDirs[8] = {"east", "north-east", "north", "north-west",
                                 "west", "south-west", "south", "south-east"};
  const double angle = std::atan2(ey, ex);
  const int octant = static_cast<int>(std::lround(angle / (M_PI / 4))) & 7;
  const double d = std::hypot(dx, dy);
  const std::string dist =
      d >= 1000 ? absl::StrFormat("%.1f km", d / 1000) : absl::StrFormat("%.0f m", d);
  return absl::StrCat(text, ", ", dist, " ", kDirs[octant], " of the site (", site_text, ")");
}

// Dimensions, sample types, block sizes and the declared size against the bytes present;
// before anything is read.
absl::Status CheckHeader(GDALDatasetH ds, const DemReadOptions& options, std::uint64_t file_bytes,
                         const std::string& label) {
  const int cols = GDALGetRasterXSize(ds), rows = GDALGetRasterYSize(ds);
  const int bands = GDALGetRasterCount(ds);
  if (rows <= 0 || cols <= 0 || bands <= 0)
    return absl::InvalidArgumentError(absl::StrCat(label, ": raster is empty"));
  const std::int64_t cells = static_cast<std::int64_t>(rows) * cols;
  if (cells > options.max_source_cells) {
    return absl::ResourceExhaustedError(absl::StrCat(label, ": ", rows, " x ", cols,
                                                     " cells exceed max_source_cells ",
                                                     options.max_source_cells));
  }
  double declared = 0;
  for (int b = 1; b <= bands; ++b) {
    GDALRasterBandH band = GDALGetRasterBand(ds, b);
    const GDALDataType type = GDALGetRasterDataType(band);
    if (GDALDataTypeIsComplex(type))
      return absl::InvalidArgumentError(absl::StrCat(label, ": complex band data"));
    const int size = GDALGetDataTypeSizeBytes(type);
    declared += static_cast<double>(cells) * size;
    int bx = 0, by = 0;
    GDALGetBlockSize(band, &bx, &by);
    const double block = static_cast<double>(bx) * by * size;
    if (block > static_cast<double>(options.max_block_bytes)) {
      return absl::ResourceExhaustedError(
          absl::StrCat(label, ": one ", bx, " x ", by, " block of band ", b, " decodes to ",
                       static_cast<std::int64_t>(block), " bytes, more than max_block_bytes ",
                       options.max_block_bytes, " (write it tiled: gdal_translate -co TILED=YES)"));
    }
  }
  if (declared > 64.0 * (1 << 20) &&
      declared > options.max_compression_ratio * static_cast<double>(file_bytes)) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: declares %.0f MiB of pixels in a %.1f KiB file (more than %.0f:1); refused as a "
        "decompression bomb",
        label, declared / (1 << 20), file_bytes / 1024.0, options.max_compression_ratio));
  }
  return absl::OkStatus();
}

// The site's CRS (its string was validated at site creation; still parsed without file or
// network access here).
absl::StatusOr<SrsPtr> SiteSrs(const SiteGrid& site) {
  auto srs = internal::ParseCrs(site.crs);
  if (!srs.ok()) return absl::InvalidArgumentError(absl::StrCat("site ", srs.status().message()));
  return std::move(*srs);
}

absl::StatusOr<SourceGeo> ResolveGeo(GDALDatasetH ds, const SiteGrid& site,
                                     OGRSpatialReferenceH site_srs, const DemReadOptions& options,
                                     const std::string& label) {
  SourceGeo geo;
  if (GDALGetGeoTransform(ds, geo.gt.data()) != CE_None) {
    return absl::FailedPreconditionError(
        absl::StrCat(label, ": not georeferenced (no geotransform)"));
  }
  const auto& gt = geo.gt;
  if (!std::all_of(gt.begin(), gt.end(), [](double v) { return std::isfinite(v); }) ||
      gt[1] * gt[5] - gt[2] * gt[4] == 0.0) {
    return absl::InvalidArgumentError(absl::StrCat(label, ": degenerate geotransform"));
  }
  OGRSpatialReferenceH file_srs = GDALGetSpatialRef(ds);
  if (file_srs != nullptr) {
    geo.srs = internal::HorizontalCopy(file_srs);
  } else if (!options.crs.empty()) {
    DIGMAP_ASSIGN_OR_RETURN(SrsPtr given, internal::ParseCrs(options.crs));
    geo.srs = internal::HorizontalCopy(given.get());
  } else if (options.assume_site_crs) {
    geo.srs = internal::HorizontalCopy(site_srs);
  } else {
    return absl::FailedPreconditionError(
        absl::StrCat(label, ": has no CRS; embed it (gdal_edit.py -a_srs ", site.crs,
                     " FILE) or give the upload's crs (an EPSG code or WKT)"));
  }
  DIGMAP_RETURN_IF_ERROR(
      internal::CheckHorizontal(geo.srs.get(), absl::StrCat(label, ": its CRS")));
  geo.same_crs = OSRIsSame(geo.srs.get(), site_srs) != 0;
  TransformPtr ct;
  if (!geo.same_crs) {
    internal::QuietGdalErrors quiet;
    ct.reset(OCTNewCoordinateTransformation(geo.srs.get(), site_srs));
    if (ct == nullptr) {
      return absl::FailedPreconditionError(absl::StrCat(
          label, ": no transformation from its CRS '", internal::CrsName(geo.srs.get()),
          "' to the site CRS ", site.crs, " (", internal::GdalErrorText(), ")"));
    }
  }
  // Footprint: 8 points along each edge of the raster, in site coordinates.
  const int cols = GDALGetRasterXSize(ds), rows = GDALGetRasterYSize(ds);
  std::vector<double> xs, ys;
  for (int i = 0; i <= 8; ++i) {
    const double t = i / 8.0;
    for (auto [px, py] : {std::pair{t * cols, 0.0}, std::pair{t * cols, 1.0 * rows},
                          std::pair{0.0, t * rows}, std::pair{1.0 * cols, t * rows}}) {
      xs.push_back(gt[0] + px * gt[1] + py * gt[2]);
      ys.push_back(gt[3] + px * gt[4] + py * gt[5]);
    }
  }
  std::vector<int> ok(xs.size(), TRUE);
  if (ct != nullptr) {
    internal::QuietGdalErrors quiet;
    OCTTransformEx(ct.get(), static_cast<int>(xs.size()), xs.data(), ys.data(), nullptr, ok.data());
  }
  Footprint& f = geo.footprint;
  f.x0 = f.y0 = std::numeric_limits<double>::infinity();
  f.x1 = f.y1 = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < xs.size(); ++i) {
    if (!ok[i] || !std::isfinite(xs[i]) || !std::isfinite(ys[i])) continue;
    f.known = true;
    f.x0 = std::min(f.x0, xs[i]);
    f.x1 = std::max(f.x1, xs[i]);
    f.y0 = std::min(f.y0, ys[i]);
    f.y1 = std::max(f.y1, ys[i]);
  }
  return geo;
}

// Sets source-invalid cells of `layer`'s window [r0, r0+h) x [c0, c0+w) to NaN: nodata values
// or GDAL's mask band (per-dataset masks, alpha); file window starts at (fr, fc).
absl::Status ApplySourceMask(GDALRasterBandH band, Layer& layer, int r0, int c0, int h, int w,
                             int fr, int fc, const std::string& label) {
  const int flags = GDALGetMaskFlags(band);
  if (flags & GMF_ALL_VALID) return absl::OkStatus();
  if (flags == GMF_NODATA) {
    int has_nodata = 0;
    const double nodata = GDALGetRasterNoDataValue(band, &has_nodata);
    if (!has_nodata || std::isnan(nodata)) return absl::OkStatus();
    const float nd = static_cast<float>(nodata);
    for (int r = r0; r < r0 + h; ++r) {
      float* row = layer.row_ptr(r);
      for (int c = c0; c < c0 + w; ++c)
        if (row[c] == nd) row[c] = kMissing;
    }
    return absl::OkStatus();
  }
  std::vector<std::uint8_t> mask(static_cast<std::size_t>(w) * h);
  if (GDALRasterIO(GDALGetMaskBand(band), GF_Read, fc, fr, w, h, mask.data(), w, h, GDT_Byte, 0,
                   0) != CE_None) {
    return absl::InvalidArgumentError(absl::StrCat(label, ": reading its mask failed"));
  }
  for (int r = 0; r < h; ++r) {
    float* row = layer.row_ptr(r0 + r) + c0;
    const std::uint8_t* m = mask.data() + static_cast<std::size_t>(r) * w;
    for (int c = 0; c < w; ++c)
      if (m[c] == 0) row[c] = kMissing;
  }
  return absl::OkStatus();
}

// Every band of the file on the site grid as raw sample values (no scale / unit), NaN where
// the file has no valid value or does not reach.

// The site's extent as "west,south,east,north" in degrees of its CRS's geographic CRS (corners
// and edge midpoints), or nullopt when they do not transform.
std::optional<std::string> SiteAreaOfInterest(const SiteGrid& site, OGRSpatialReferenceH site_srs) {
  SrsPtr geog(OSRCloneGeogCS(site_srs));
  if (geog == nullptr) return std::nullopt;
  OSRSetAxisMappingStrategy(geog.get(), OAMS_TRADITIONAL_GIS_ORDER);
  internal::QuietGdalErrors quiet;
  TransformPtr ct(OCTNewCoordinateTransformation(site_srs, geog.get()));
  if (ct == nullptr) return std::nullopt;
  const double w = site.cols * site.cell_size, h = site.rows * site.cell_size;
  std::vector<double> xs, ys;
  for (double fx : {0.0, 0.5, 1.0}) {
    for (double fy : {0.0, 0.5, 1.0}) {
      xs.push_back(site.origin_x + fx * w);
      ys.push_back(site.origin_y + fy * h);
    }
  }
  std::vector<int> ok(xs.size(), FALSE);
  OCTTransformEx(ct.get(), static_cast<int>(xs.size()), xs.data(), ys.data(), nullptr, ok.data());
  double west = 180, east = -180, south = 90, north = -90;
  for (std::size_t i = 0; i < xs.size(); ++i) {
    if (!ok[i] || !std::isfinite(xs[i]) || !std::isfinite(ys[i]) || std::fabs(xs[i]) > 180 ||
        std::fabs(ys[i]) > 90) {
      return std::nullopt;
    }
    west = std::min(west, xs[i]);
    east = std::max(east, xs[i]);
    south = std::min(south, ys[i]);
    north = std::max(north, ys[i]);
  }
  return absl::StrFormat("%.9f,%.9f,%.9f,%.9f", west, south, east, north);
}

absl::StatusOr<std::vector<Layer>> PlaceBands(GDALDatasetH ds, const SourceGeo& geo,
                                              const SiteGrid& site, OGRSpatialReferenceH site_srs,
                                              Resampling resampling, bool alpha_as_data,
                                              const std::string& label, const std::string& hide,
                                              const CancelToken& cancel) {
  const int cols = GDALGetRasterXSize(ds), rows = GDALGetRasterYSize(ds);
  const int bands = GDALGetRasterCount(ds);
  std::vector<Layer> out;
  out.reserve(bands);
  for (int b = 0; b < bands; ++b) out.emplace_back(site.rows, site.cols, kMissing);
  const auto& gt = geo.gt;
  const double cs = site.cell_size;
  const double site_top = site.origin_y + site.rows * cs;
  const double col_off_f = (gt[0] - site.origin_x) / cs;
  const double row_off_f = (site_top - gt[3]) / cs;
  const bool aligned = geo.same_crs && gt[2] == 0.0 && gt[4] == 0.0 &&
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
    if (c0 >= c1 || r0 >= r1) return out;  // no overlap: all NaN
    const int w = static_cast<int>(c1 - c0), h = static_cast<int>(r1 - r0);
    const int fc = static_cast<int>(c0 - col_off), fr = static_cast<int>(r0 - row_off);
    for (int b = 0; b < bands; ++b) {
      GDALRasterBandH band = GDALGetRasterBand(ds, b + 1);
      Layer& layer = out[b];
      float* dst = layer.data() + r0 * site.cols + c0;
      GDALRasterIOExtraArg extra;
      INIT_RASTERIO_EXTRA_ARG(extra);
      extra.pfnProgress = internal::CancelProgress;
      extra.pProgressData = const_cast<CancelToken*>(&cancel);
      if (GDALRasterIOEx(band, GF_Read, fc, fr, w, h, dst, w, h, GDT_Float32, 0,
                         static_cast<GSpacing>(site.cols) * sizeof(float), &extra) != CE_None) {
        DIGMAP_RETURN_IF_ERROR(cancel.Check());
        return absl::InvalidArgumentError(absl::StrCat(label, ": reading band ", b + 1, " failed (",
                                                       internal::GdalErrorText(hide, label), ")"));
      }
      DIGMAP_RETURN_IF_ERROR(ApplySourceMask(band, layer, static_cast<int>(r0),
                                             static_cast<int>(c0), h, w, fr, fc, label));
      DIGMAP_RETURN_IF_ERROR(cancel.Check());
    }
    return out;
  }
  // Warp into the layers themselves (NaN-filled: cells the source does not reach stay NaN,
  // also where GDALWarp skips a whole chunk).
  GDALDriverH mem = GDALGetDriverByName("MEM");
  if (mem == nullptr) return absl::InternalError("GDAL MEM driver missing");
  DatasetPtr dst(GDALCreate(mem, "", site.cols, site.rows, 0, GDT_Float32, nullptr));
  if (dst == nullptr) return absl::InternalError("GDAL MEM dataset not created");
  for (int b = 0; b < bands; ++b) {
    char pointer[64] = {};
    CPLPrintPointer(pointer, out[b].data(), sizeof(pointer) - 1);
    const std::string opt = absl::StrCat("DATAPOINTER=", pointer);
    char* opts[] = {const_cast<char*>(opt.c_str()), nullptr};
    if (GDALAddBand(dst.get(), GDT_Float32, opts) != CE_None)
      return absl::InternalError("GDAL MEM band not added");
    GDALSetRasterNoDataValue(GDALGetRasterBand(dst.get(), b + 1),
                             std::numeric_limits<double>::quiet_NaN());
  }
  std::array<double, 6> sgt = site.GeoTransform();
  GDALSetGeoTransform(dst.get(), sgt.data());
  GDALSetSpatialRef(dst.get(), site_srs);
  char* src_wkt = nullptr;
  OSRExportToWkt(geo.srs.get(), &src_wkt);
  const std::string src_crs = src_wkt != nullptr ? src_wkt : "";
  CPLFree(src_wkt);
  CPLStringList argv;
  for (const char* a : {"-r", ResamplingName(resampling), "-wo", "INIT_DEST=NO_DATA", "-wo",
                        "UNIFIED_SRC_NODATA=NO", "-dstnodata", "nan", "-s_srs", src_crs.c_str()})
    argv.AddString(a);
  // The area the coordinate operation is chosen for: the site's, in degrees. Left to itself,
  // GDAL derives it from the upload's raster bounds, and a crafted placement (a global CRS,
  // bounds across the antimeridian) sends Debian's PROJ 9.1 into unbounded recursion in
  // Extent::intersection: a stack overflow that kills the daemon (fuzz_orthophoto finding).
  const std::optional<std::string> aoi = SiteAreaOfInterest(site, site_srs);
  if (!aoi) {
    return absl::FailedPreconditionError(
        absl::StrCat(label, ": the site's extent has no longitude/latitude in its CRS"));
  }
  argv.AddString("-to");
  argv.AddString(absl::StrCat("AREA_OF_INTEREST=", *aoi).c_str());
  if (alpha_as_data) argv.AddString("-nosrcalpha");
  GDALWarpAppOptions* wo = GDALWarpAppOptionsNew(argv.List(), nullptr);
  if (wo == nullptr) return absl::InternalError("GDALWarpAppOptionsNew failed");
  GDALWarpAppOptionsSetProgress(wo, internal::CancelProgress, const_cast<CancelToken*>(&cancel));
  int usage_error = 0;
  GDALDatasetH srcs[1] = {ds};
  GDALDatasetH res = GDALWarp(nullptr, dst.get(), 1, srcs, wo, &usage_error);
  GDALWarpAppOptionsFree(wo);
  DIGMAP_RETURN_IF_ERROR(cancel.Check());
  if (res == nullptr) {
    return absl::FailedPreconditionError(absl::StrCat(
        label, ": warping onto the site grid failed (", internal::GdalErrorText(hide, label), ")"));
  }
  dst.reset();  // flushes; the layers hold the result
  return out;
}

absl::StatusOr<SrsPtr> PrepareRead(const SiteGrid& site, const DemReadOptions& options) {
  DIGMAP_RETURN_IF_ERROR(options.Validate());
  DIGMAP_RETURN_IF_ERROR(site.Validate());
  if (site.num_cells() > options.max_site_cells) {
    return absl::ResourceExhaustedError(absl::StrCat("site grid of ", site.num_cells(),
                                                     " cells exceeds max_site_cells ",
                                                     options.max_site_cells));
  }
  internal::EnsureGdal();
  return SiteSrs(site);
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

// How a band's raw values become metres: value_m = (raw * scale + offset) * unit.
struct HeightConversion {
  double scale = 1.0;
  double offset = 0.0;
  double unit_m = 1.0;
  std::string unit_text;  // for messages: "cm (the file's unit)", "m (no unit declared)"
  bool integer = false;
  std::string type_name;
};

absl::StatusOr<HeightConversion> ConversionOf(GDALDatasetH ds, GDALRasterBandH band,
                                              const DemReadOptions& options,
                                              const std::string& label) {
  HeightConversion c;
  int ok = 0;
  const double scale = GDALGetRasterScale(band, &ok);
  if (ok && scale != 0.0) c.scale = scale;
  const double offset = GDALGetRasterOffset(band, &ok);
  if (ok) c.offset = offset;
  if (!std::isfinite(c.scale) || !std::isfinite(c.offset))
    return absl::InvalidArgumentError(absl::StrCat(label, ": non-finite scale or offset"));
  const GDALDataType type = GDALGetRasterDataType(band);
  c.integer = GDALDataTypeIsInteger(type) != 0;
  c.type_name = GDALGetDataTypeName(type);
  std::string unit = options.height_unit;
  std::string source = "given";
  if (unit.empty()) {
    const char* u = GDALGetRasterUnitType(band);
    if (u != nullptr && *u != '\0') {
      unit = u;
      source = "the file's unit";
    }
  }
  if (unit.empty()) {
    // A vertical CRS in the file names its unit (GDAL usually copies it to the unit type).
    OGRSpatialReferenceH srs = GDALGetSpatialRef(ds);
    if (srs != nullptr && (OSRIsCompound(srs) || OSRIsVertical(srs))) {
      char* name = nullptr;
      const double to_m = OSRGetTargetLinearUnits(srs, "VERT_CS", &name);
      if (to_m > 0 && std::isfinite(to_m)) {
        c.unit_m = to_m;
        c.unit_text = absl::StrCat(name != nullptr ? name : "?", " (the file's vertical CRS)");
        return c;
      }
    }
    c.unit_text = "m (no unit declared: metres assumed)";
    return c;
  }
  auto to_m = MetresPerHeightUnit(unit);
  if (!to_m.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(label, ": height unit of ", source, ": ", to_m.status().message()));
  }
  c.unit_m = *to_m;
  c.unit_text = absl::StrCat(unit, " (", source, ")");
  return c;
}

const char* kDeclareUnitHint =
    "if the values are centimetres or millimetres, declare the unit in the file "
    "(gdal_edit.py -units cm FILE, or -scale 0.01) or upload Float32 metres";

void ConvertToMetres(Layer& layer, const HeightConversion& c) {
  if (c.scale == 1.0 && c.offset == 0.0 && c.unit_m == 1.0) return;
  float* v = layer.data();
  const std::int64_t n = static_cast<std::int64_t>(layer.rows()) * layer.cols();
  for (std::int64_t i = 0; i < n; ++i) {
    if (!std::isnan(v[i])) v[i] = static_cast<float>((v[i] * c.scale + c.offset) * c.unit_m);
  }
}

// Heights in metres that no site has: out of range, too much relief, or (integer files)
// mostly near-vertical steps between neighbours, or steps coarser than objects.
absl::Status CheckHeights(const std::vector<Layer>& bands, const HeightConversion& c,
                          const SiteGrid& site, const HeightCheck& check,
                          const std::string& label) {
  if (!check.enabled) return absl::OkStatus();
  std::vector<float> sample;
  const std::int64_t n = site.num_cells();
  const std::int64_t stride =
      std::max<std::int64_t>(1, n * static_cast<std::int64_t>(bands.size()) / (1 << 20));
  std::int64_t k = 0;
  for (const Layer& l : bands) {
    const float* v = l.data();
    for (std::int64_t i = 0; i < n; ++i, ++k)
      if (k % stride == 0 && !std::isnan(v[i])) sample.push_back(v[i]);
  }
  if (sample.empty()) return absl::OkStatus();
  const auto [lo_it, hi_it] = std::minmax_element(sample.begin(), sample.end());
  const double lo = *lo_it, hi = *hi_it;
  auto raw = [&](double m) { return (m / c.unit_m - c.offset) / c.scale; };
  const std::string values =
      absl::StrFormat("%s values %g to %g read as %g to %g m (unit %s, scale %g, offset %g)",
                      c.type_name, raw(lo), raw(hi), lo, hi, c.unit_text, c.scale, c.offset);
  if (lo < check.min_height_m || hi > check.max_height_m) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: implausible heights: %s, outside [%g, %g] m; a fill value such as "
                        "-9999 needs a declared nodata (gdal_edit.py -a_nodata -9999 FILE); %s",
                        label, values, check.min_height_m, check.max_height_m, kDeclareUnitHint));
  }
  const std::size_t i_lo = sample.size() / 1000, i_hi = sample.size() - 1 - sample.size() / 1000;
  std::nth_element(sample.begin(), sample.begin() + i_lo, sample.end());
  const double p_lo = sample[i_lo];
  std::nth_element(sample.begin(), sample.begin() + i_hi, sample.end());
  const double p_hi = sample[i_hi];
  if (p_hi - p_lo > check.max_relief_m) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: implausible heights: %s; 99.8%% of them span %.0f m (at most %g m on a site); %s",
        label, values, p_hi - p_lo, check.max_relief_m, kDeclareUnitHint));
  }
  if (!c.integer) return absl::OkStatus();
  const Layer& l = bands[0];
  const double steep = std::tan(60.0 * M_PI / 180.0) * site.cell_size;
  std::int64_t differ = 0, steep_pairs = 0;
  const int row_step = std::max(1, static_cast<int>(n / (1 << 20)));
  for (int r = 0; r + 1 < l.rows(); r += row_step) {
    const float* a = l.row_ptr(r);
    const float* b = l.row_ptr(r + 1);
    for (int col = 0; col < l.cols(); ++col) {
      for (float d : {col + 1 < l.cols() ? a[col + 1] - a[col] : 0.0f, b[col] - a[col]}) {
        if (std::isnan(d) || d == 0.0f) continue;
        ++differ;
        if (std::fabs(d) > steep) ++steep_pairs;
      }
    }
  }
  if (differ >= 100 && steep_pairs > check.max_steep_share * differ) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: implausible heights: %s; %.0f%% of the neighbouring cells that differ rise more "
        "than 60 degrees between %g m cells; %s",
        label, values, 100.0 * steep_pairs / differ, site.cell_size, kDeclareUnitHint));
  }
  const double step = std::fabs(c.scale) * c.unit_m;
  if (step > check.max_integer_step_m) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: %s; integer heights in steps of %g m are too coarse: objects are found from 0.5 m "
        "up, so every step would become one (at most %g m per step); %s",
        label, values, step, check.max_integer_step_m, kDeclareUnitHint));
  }
  return absl::OkStatus();
}

absl::StatusOr<LayeredRaster> ReadDemOpened(GDALDatasetH ds, const SiteGrid& site,
                                            OGRSpatialReferenceH site_srs,
                                            const DemReadOptions& options, std::uint64_t file_bytes,
                                            const std::string& label, const std::string& hide,
                                            const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(CheckHeader(ds, options, file_bytes, label));
  const int bands = GDALGetRasterCount(ds);
  if (bands != 1 && bands != 3) {
    return absl::InvalidArgumentError(
        absl::StrCat(label, ": has ", bands, " bands; a DEM has 1 (height) or 3 (max/min/mean)"));
  }
  std::vector<HeightConversion> conv;
  for (int b = 1; b <= bands; ++b) {
    DIGMAP_ASSIGN_OR_RETURN(HeightConversion c,
                            ConversionOf(ds, GDALGetRasterBand(ds, b), options, label));
    conv.push_back(std::move(c));
  }
  DIGMAP_ASSIGN_OR_RETURN(SourceGeo geo, ResolveGeo(ds, site, site_srs, options, label));
  DIGMAP_ASSIGN_OR_RETURN(std::vector<Layer> placed,
                          PlaceBands(ds, geo, site, site_srs, options.resampling,
                                     /*alpha_as_data=*/false, label, hide, cancel));
  // Coverage: the share of site cells that got a height from any band.
  std::int64_t covered = 0;
  const std::int64_t n = site.num_cells();
  for (std::int64_t i = 0; i < n; ++i) {
    for (const Layer& l : placed) {
      if (!std::isnan(l.data()[i])) {
        ++covered;
        break;
      }
    }
  }
  const std::string crs_name = internal::CrsName(site_srs);
  if (covered == 0) {
    return absl::InvalidArgumentError(
        absl::StrCat(label,
                     ": no valid height on the site grid (all nodata, or no overlap with "
                     "the site); ",
                     WhereText(geo.footprint, site, crs_name)));
  }
  const double share = static_cast<double>(covered) / static_cast<double>(n);
  if (share < options.min_site_coverage) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: covers %.2f%% of the site (%d of %d cells have a height; at least %.4g%% "
        "required); %s",
        label, 100.0 * share, covered, n, 100.0 * options.min_site_coverage,
        WhereText(geo.footprint, site, crs_name)));
  }
  for (int b = 0; b < bands; ++b) ConvertToMetres(placed[b], conv[b]);
  DIGMAP_RETURN_IF_ERROR(CheckHeights(placed, conv[0], site, options.height_check, label));
  const std::vector<std::string> names = BandLayerNames(ds, bands);
  LayeredRaster out(site);
  for (int b = 0; b < bands; ++b) DIGMAP_RETURN_IF_ERROR(out.Add(names[b], std::move(placed[b])));
  return out;
}

enum class OrthoLayout { kRgb, kRgba, kPalette };

absl::StatusOr<OrthoLayout> LayoutOf(GDALDatasetH ds, const std::string& label) {
  const int bands = GDALGetRasterCount(ds);
  if (bands == 3) return OrthoLayout::kRgb;
  if (bands == 4 && GDALGetRasterColorInterpretation(GDALGetRasterBand(ds, 4)) == GCI_AlphaBand)
    return OrthoLayout::kRgba;
  if (bands == 1 && GDALGetRasterColorTable(GDALGetRasterBand(ds, 1)) != nullptr)
    return OrthoLayout::kPalette;
  std::string interp;
  for (int b = 1; b <= bands; ++b) {
    absl::StrAppend(
        &interp, b > 1 ? ", " : "",
        GDALGetColorInterpretationName(GDALGetRasterColorInterpretation(GDALGetRasterBand(ds, b))));
  }
  return absl::InvalidArgumentError(absl::StrCat(
      label, ": has ", bands, " band", bands == 1 ? "" : "s", " (", interp,
      "); an orthophoto has 3 (r, g, b), 4 (r, g, b, alpha) or 1 with a colour table"));
}

std::uint8_t ToByte(float v) {
  return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
}

absl::StatusOr<OrthophotoRaster> ReadOrthoOpened(GDALDatasetH ds, const SiteGrid& site,
                                                 OGRSpatialReferenceH site_srs,
                                                 const DemReadOptions& options,
                                                 std::uint64_t file_bytes, const std::string& label,
                                                 const std::string& hide,
                                                 const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(CheckHeader(ds, options, file_bytes, label));
  DIGMAP_ASSIGN_OR_RETURN(OrthoLayout layout, LayoutOf(ds, label));
  DIGMAP_ASSIGN_OR_RETURN(SourceGeo geo, ResolveGeo(ds, site, site_srs, options, label));
  DIGMAP_ASSIGN_OR_RETURN(
      std::vector<Layer> ch,
      PlaceBands(ds, geo, site, site_srs, Resampling::kNearest,
                 /*alpha_as_data=*/layout == OrthoLayout::kRgba, label, hide, cancel));
  struct Entry {
    std::uint8_t r = 0, g = 0, b = 0;
    bool valid = false;
  };
  std::vector<Entry> palette;
  if (layout == OrthoLayout::kPalette) {
    GDALColorTableH table = GDALGetRasterColorTable(GDALGetRasterBand(ds, 1));
    const int count = std::min(GDALGetColorEntryCount(table), 65536);
    for (int i = 0; i < count; ++i) {
      GDALColorEntry e;
      GDALGetColorEntryAsRGB(table, i, &e);
      palette.push_back({static_cast<std::uint8_t>(std::clamp<short>(e.c1, 0, 255)),
                         static_cast<std::uint8_t>(std::clamp<short>(e.c2, 0, 255)),
                         static_cast<std::uint8_t>(std::clamp<short>(e.c3, 0, 255)), e.c4 > 0});
    }
  }
  OrthophotoRaster out;
  out.rows = site.rows;
  out.cols = site.cols;
  const std::size_t n = static_cast<std::size_t>(site.rows) * site.cols;
  out.rgb.assign(3 * n, 0);
  out.covered.assign(n, 0);
  std::size_t any = 0;
  for (std::size_t i = 0; i < n; ++i) {
    std::uint8_t* px = out.rgb.data() + 3 * i;
    bool covered = true;
    if (layout == OrthoLayout::kPalette) {
      const float idx = ch[0].data()[i];
      covered = !std::isnan(idx) && idx >= 0 && idx < static_cast<float>(palette.size()) &&
                palette[static_cast<std::size_t>(idx)].valid;
      if (covered) {
        const Entry& e = palette[static_cast<std::size_t>(idx)];
        px[0] = e.r;
        px[1] = e.g;
        px[2] = e.b;
      }
    } else {
      for (int b = 0; b < 3; ++b) {
        const float v = ch[b].data()[i];
        if (std::isnan(v)) {
          covered = false;
          continue;
        }
        px[b] = ToByte(v);
      }
      if (layout == OrthoLayout::kRgba) {
        const float a = ch[3].data()[i];
        if (std::isnan(a) || a < 0.5f) {
          covered = false;
          px[0] = px[1] = px[2] = 0;
        }
      }
    }
    out.covered[i] = covered ? 1 : 0;
    any += covered ? 1 : 0;
  }
  if (any == 0) {
    return absl::InvalidArgumentError(
        absl::StrCat(label, ": covers no cell of the site (all no data, or no overlap); ",
                     WhereText(geo.footprint, site, internal::CrsName(site_srs))));
  }
  return out;
}

// An upload through /vsimem/, opened as a GeoTIFF with the untrusted-input settings.
template <typename Fn>
auto WithUpload(std::span<const std::uint8_t> bytes, const std::string& label, Fn&& fn)
    -> decltype(fn(GDALDatasetH{}, std::string{})) {
  if (bytes.empty()) return absl::InvalidArgumentError(absl::StrCat(label, " is empty"));
  internal::UntrustedInputScope untrusted;
  internal::QuietGdalErrors quiet;
  internal::MemFile file(bytes);
  if (!file.ok()) return absl::InternalError("cannot map the upload into GDAL's memory files");
  DIGMAP_ASSIGN_OR_RETURN(DatasetPtr ds, internal::OpenGeoTiff(file.name(), label));
  return fn(ds.get(), file.name());
}

}  // namespace

absl::Status DemReadOptions::Validate() const {
  if (max_source_cells < 1) return absl::InvalidArgumentError("max_source_cells must be >= 1");
  if (max_site_cells < 1) return absl::InvalidArgumentError("max_site_cells must be >= 1");
  if (max_block_bytes < 1) return absl::InvalidArgumentError("max_block_bytes must be >= 1");
  if (!(max_compression_ratio >= 1))
    return absl::InvalidArgumentError("max_compression_ratio must be >= 1");
  if (!(min_site_coverage >= 0 && min_site_coverage <= 1))
    return absl::InvalidArgumentError("min_site_coverage must be in [0, 1]");
  if (!crs.empty()) {
    if (absl::Status st = ValidateInputCrs(crs); !st.ok()) return st;
  }
  if (!height_unit.empty()) {
    if (auto u = MetresPerHeightUnit(height_unit); !u.ok())
      return absl::InvalidArgumentError(absl::StrCat("height_unit: ", u.status().message()));
  }
  const HeightCheck& h = height_check;
  if (!(h.min_height_m < h.max_height_m) || !(h.max_relief_m > 0) || !(h.max_integer_step_m > 0) ||
      !(h.max_steep_share >= 0 && h.max_steep_share <= 1))
    return absl::InvalidArgumentError("height_check: bad bounds");
  return absl::OkStatus();
}

absl::StatusOr<double> MetresPerHeightUnit(const std::string& unit) {
  std::string u = Lower(unit);
  u.erase(std::remove_if(u.begin(), u.end(), [](char ch) { return ch == ' ' || ch == '_'; }),
          u.end());
  struct Known {
    const char* names[8];
    double metres;
  };
  static const Known kKnown[] = {
      {{"m", "metre", "metres", "meter", "meters", "metr", nullptr}, 1.0},
      {{"dm", "decimetre", "decimetres", "decimeter", "decimeters", nullptr}, 0.1},
      {{"cm", "centimetre", "centimetres", "centimeter", "centimeters", nullptr}, 0.01},
      {{"mm", "millimetre", "millimetres", "millimeter", "millimeters", nullptr}, 0.001},
      {{"ft", "foot", "feet", "internationalfoot", "foot(international)", "intlfoot", nullptr},
       0.3048},
      {{"us-ft", "ftus", "ussurveyfoot", "usfoot", "foot_us", "surveyfoot", "us-foot", nullptr},
       1200.0 / 3937.0},
  };
  for (const Known& k : kKnown) {
    for (const char* const* name = k.names; *name != nullptr; ++name)
      if (u == *name) return k.metres;
  }
  return absl::InvalidArgumentError(absl::StrCat("unknown height unit '", unit.substr(0, 40),
                                                 "' (known: m, dm, cm, mm, ft, us-ft)"));
}

absl::StatusOr<LayeredRaster> ReadDem(const std::string& path, const SiteGrid& site,
                                      const DemReadOptions& options, const CancelToken& cancel) {
  DIGMAP_ASSIGN_OR_RETURN(SrsPtr site_srs, PrepareRead(site, options));
  DIGMAP_RETURN_IF_ERROR(CheckFile(path));
  std::error_code ec;
  const std::uint64_t size = std::filesystem::file_size(path, ec);
  internal::UntrustedInputScope untrusted;
  internal::QuietGdalErrors quiet;
  DIGMAP_ASSIGN_OR_RETURN(DatasetPtr ds, internal::OpenGeoTiff(path, path));
  return ReadDemOpened(ds.get(), site, site_srs.get(), options, ec ? 0 : size, path, "", cancel);
}

absl::StatusOr<LayeredRaster> ReadDemFromBuffer(std::span<const std::uint8_t> bytes,
                                                const SiteGrid& site, const DemReadOptions& options,
                                                const CancelToken& cancel) {
  DIGMAP_ASSIGN_OR_RETURN(SrsPtr site_srs, PrepareRead(site, options));
  const std::string label = "DEM upload";
  return WithUpload(
      bytes, label, [&](GDALDatasetH ds, const std::string& name) -> absl::StatusOr<LayeredRaster> {
        return ReadDemOpened(ds, site, site_srs.get(), options, bytes.size(), label, name, cancel);
      });
}

absl::StatusOr<OrthophotoRaster> ReadOrthophotoFromBuffer(std::span<const std::uint8_t> bytes,
                                                          const SiteGrid& site,
                                                          const DemReadOptions& options,
                                                          const CancelToken& cancel) {
  DIGMAP_ASSIGN_OR_RETURN(SrsPtr site_srs, PrepareRead(site, options));
  const std::string label = "orthophoto";
  return WithUpload(
      bytes, label,
      [&](GDALDatasetH ds, const std::string& name) -> absl::StatusOr<OrthophotoRaster> {
        return ReadOrthoOpened(ds, site, site_srs.get(), options, bytes.size(), label, name,
                               cancel);
      });
}

absl::Status WarmUpDemReader(const std::string& crs) {
  internal::EnsureGdal();
  auto srs = internal::ParseCrs(crs);
  return srs.ok() ? absl::OkStatus() : srs.status();
}

absl::StatusOr<DemInfo> InspectDem(const std::string& path) {
  DIGMAP_RETURN_IF_ERROR(CheckFile(path));
  internal::EnsureGdal();
  internal::UntrustedInputScope untrusted;
  internal::QuietGdalErrors quiet;
  DIGMAP_ASSIGN_OR_RETURN(DatasetPtr ds, internal::OpenGeoTiff(path, path));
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
    GDALRasterBandH band = GDALGetRasterBand(ds.get(), 1);
    int has = 0;
    info.nodata = GDALGetRasterNoDataValue(band, &has);
    info.has_nodata = has != 0;
    info.data_type = GDALGetDataTypeName(GDALGetRasterDataType(band));
    const char* unit = GDALGetRasterUnitType(band);
    info.unit = unit != nullptr ? unit : "";
    int ok = 0;
    const double scale = GDALGetRasterScale(band, &ok);
    if (ok) info.scale = scale;
    const double offset = GDALGetRasterOffset(band, &ok);
    if (ok) info.offset = offset;
  }
  return info;
}

}  // namespace digmap::io
