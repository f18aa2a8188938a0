// GDAL/OGR plumbing shared by the export writers (internal to core/export).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/functional/function_ref.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "cpl_error.h"
#include "gdal_priv.h"
#include "ogr_spatialref.h"

namespace digmap::exporting::internal {

// GDALAllRegister, once per process.
void RegisterGdalOnce();

// Keeps GDAL quiet (no stderr) while alive; messages stay readable by LastGdalError.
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

// CPLGetLastErrorMsg, or "unknown GDAL error" when empty.
[[nodiscard]] std::string LastGdalError();

// The spatial reference of a site CRS string (EPSG code or WKT), in traditional GIS axis
// order (x east / longitude first). INVALID_ARGUMENT naming the CRS when GDAL cannot read it.
[[nodiscard]] absl::StatusOr<OGRSpatialReference> SpatialRefOf(const std::string& crs);

// Closes `ds`, flushing it; INTERNAL naming `path` when GDAL reports a failure meanwhile.
[[nodiscard]] absl::Status CloseDataset(DatasetPtr ds, const std::string& path);

// The bytes that `write(name)` puts into a fresh /vsimem/ file named `name` (ending in
// `extension`, e.g. ".tif"); the file is removed afterwards.
[[nodiscard]] absl::StatusOr<std::vector<std::uint8_t>> EncodeInMemory(
    const std::string& extension, absl::FunctionRef<absl::Status(const std::string&)> write);

}  // namespace digmap::exporting::internal
