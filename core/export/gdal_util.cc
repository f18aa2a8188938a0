// GDAL/OGR plumbing shared by the export writers.
#include "core/export/gdal_util.h"

#include <atomic>
#include <mutex>

#include "absl/strings/str_cat.h"
#include "cpl_conv.h"
#include "cpl_vsi.h"

namespace digmap::exporting::internal {

void RegisterGdalOnce() {
  static std::once_flag once;
  std::call_once(once, [] { GDALAllRegister(); });
}

std::string LastGdalError() {
  const char* msg = CPLGetLastErrorMsg();
  return msg != nullptr && *msg != '\0' ? std::string(msg) : std::string("unknown GDAL error");
}

absl::StatusOr<OGRSpatialReference> SpatialRefOf(const std::string& crs) {
  QuietGdal quiet;
  OGRSpatialReference srs;
  if (crs.empty() || srs.SetFromUserInput(crs.c_str()) != OGRERR_NONE)
    return absl::InvalidArgumentError(absl::StrCat("unknown CRS '", crs, "'"));
  srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  return srs;
}

absl::Status CloseDataset(DatasetPtr ds, const std::string& path) {
  QuietGdal quiet;
  CPLErrorReset();
  // GDALClose returns CPLErr only from GDAL 3.7 on; read the error state instead.
  GDALClose(ds.release());
  if (CPLGetLastErrorType() == CE_Failure || CPLGetLastErrorType() == CE_Fatal)
    return absl::InternalError(absl::StrCat("cannot finish '", path, "': ", LastGdalError()));
  return absl::OkStatus();
}

absl::StatusOr<std::vector<std::uint8_t>> EncodeInMemory(
    const std::string& extension, absl::FunctionRef<absl::Status(const std::string&)> write) {
  static std::atomic<std::uint64_t> counter{0};
  const std::string name = absl::StrCat("/vsimem/digmap_encode_", counter.fetch_add(1), extension);
  if (absl::Status st = write(name); !st.ok()) {
    VSIUnlink(name.c_str());
    return st;
  }
  vsi_l_offset len = 0;
  GByte* buf = VSIGetMemFileBuffer(name.c_str(), &len, /*bUnlinkAndSeize=*/TRUE);
  if (buf == nullptr) return absl::InternalError("in-memory encoding lost its buffer");
  std::vector<std::uint8_t> out(buf, buf + len);
  VSIFree(buf);
  return out;
}

}  // namespace digmap::exporting::internal
