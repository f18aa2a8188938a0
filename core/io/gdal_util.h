// Internal to core/io: GDAL set up for untrusted bytes, CRS parsing without file or network
// access, and GDAL error text without server paths. Only core/io includes this header.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/common/cancel.h"
#include "gdal.h"
#include "ogr_srs_api.h"

namespace digmap::io::internal {

// Registers GDAL's drivers once and turns PROJ's network access off.
void EnsureGdal();

// Silences GDAL's stderr output for the scope; read errors with GdalErrorText().
class QuietGdalErrors {
 public:
  QuietGdalErrors();
  ~QuietGdalErrors();
  QuietGdalErrors(const QuietGdalErrors&) = delete;
  QuietGdalErrors& operator=(const QuietGdalErrors&) = delete;
};

// For the scope, on this thread: GDAL looks for no sidecar file (.aux.xml, .ovr, .msk, world
// and .tab files: GDAL_DISABLE_READDIR_ON_OPEN=EMPTY_DIR, GDAL_PAM_ENABLED=NO,
// GDAL_GEOREF_SOURCES=INTERNAL) and /vsicurl/ opens nothing (CPL_VSIL_CURL_ALLOWED_EXTENSIONS
// matches no name). Thread-local config options, so other GDAL users of the process (exports)
// keep theirs.
class UntrustedInputScope {
 public:
  UntrustedInputScope();
  ~UntrustedInputScope();
  UntrustedInputScope(const UntrustedInputScope&) = delete;
  UntrustedInputScope& operator=(const UntrustedInputScope&) = delete;

 private:
  std::vector<std::pair<std::string, std::string>> saved_;  // key, previous value ("" = none)
  std::vector<bool> had_;
};

// The last GDAL error, with `hide` (a /vsimem/ name) replaced by `label` and any other path
// ('/' followed by a name) replaced by "<path>", at most 240 characters.
[[nodiscard]] std::string GdalErrorText(const std::string& hide = "",
                                        const std::string& label = "");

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

struct TransformDeleter {
  void operator()(void* ct) const {
    if (ct != nullptr) OCTDestroyCoordinateTransformation(ct);
  }
};
using TransformPtr = std::unique_ptr<void, TransformDeleter>;

// `crs` (EPSG code, AUTHORITY:CODE, WKT, PROJJSON, PROJ string) parsed without reading files
// or URLs, in traditional GIS axis order (x = easting / longitude). INVALID_ARGUMENT naming it
// (truncated) when PROJ does not know it.
[[nodiscard]] absl::StatusOr<SrsPtr> ParseCrs(const std::string& crs);

// A copy of `srs` without its vertical part (compound -> horizontal), GIS axis order.
[[nodiscard]] SrsPtr HorizontalCopy(OGRSpatialReferenceH srs);

// OK when `srs` (its horizontal part) is projected or geographic; FAILED_PRECONDITION naming
// `what` otherwise (a vertical, geocentric or engineering CRS has no 2D transformation to a
// site, and PROJ may search seconds for one: found by fuzzing LAS GeoKeys).
[[nodiscard]] absl::Status CheckHorizontal(OGRSpatialReferenceH srs, const std::string& what);

// A short name for messages: "EPSG:6677" when it has one, else the CRS's name.
[[nodiscard]] std::string CrsName(OGRSpatialReferenceH srs);

// An upload mapped into GDAL's /vsimem/ for the object's lifetime (not copied).
class MemFile {
 public:
  explicit MemFile(std::span<const std::uint8_t> bytes);
  ~MemFile();
  MemFile(const MemFile&) = delete;
  MemFile& operator=(const MemFile&) = delete;
  [[nodiscard]] const std::string& name() const { return name_; }
  [[nodiscard]] bool ok() const { return ok_; }

 private:
  std::string name_;
  bool ok_ = false;
};

// Opens `path` read-only with the GTiff driver only (GeoTIFF and COG); any other format (VRT,
// HDF, NITF, ...) is INVALID_ARGUMENT "not a GeoTIFF". After opening, the files GDAL reports
// for the dataset must be `path` alone, else INVALID_ARGUMENT. Call inside an
// UntrustedInputScope for uploads. Messages name the input `label`, never `path` unless
// `label` is the path.
[[nodiscard]] absl::StatusOr<DatasetPtr> OpenGeoTiff(const std::string& path,
                                                     const std::string& label);

// A GDAL progress callback that stops GDAL when `cancel` (a const CancelToken*) expires.
int CPL_STDCALL CancelProgress(double complete, const char* message, void* cancel);

}  // namespace digmap::io::internal
