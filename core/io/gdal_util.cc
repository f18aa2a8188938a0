// GDAL for untrusted uploads: explicit driver, no sidecars, no network, clean messages.
#include "core/io/gdal_util.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <mutex>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "cpl_conv.h"
#include "cpl_error.h"
#include "cpl_string.h"
#include "cpl_vsi.h"
#include "ogr_spatialref.h"

namespace digmap::io::internal {

void EnsureGdal() {
  static std::once_flag once;
  std::call_once(once, [] {
    GDALAllRegister();
    OSRSetPROJEnableNetwork(FALSE);  // no grid downloads from a CRS in an upload
  });
}

QuietGdalErrors::QuietGdalErrors() {
  CPLPushErrorHandler(CPLQuietErrorHandler);
  CPLErrorReset();
}
QuietGdalErrors::~QuietGdalErrors() { CPLPopErrorHandler(); }

namespace {

// key, value for uploads.
constexpr std::pair<const char*, const char*> kUntrustedOptions[] = {
    {"GDAL_DISABLE_READDIR_ON_OPEN", "EMPTY_DIR"},  // no sibling listing: no sidecar is seen
    {"GDAL_PAM_ENABLED", "NO"},                     // no .aux.xml read or written
    {"GDAL_GEOREF_SOURCES", "INTERNAL"},            // GTiff: no .wld/.tfw/.tab/PAM georeference
    {"CPL_VSIL_CURL_ALLOWED_EXTENSIONS", ".digmap-no-network"},  // /vsicurl/ opens nothing
    {"GDAL_HTTP_MAX_RETRY", "0"},
    {"GTIFF_REPORT_COMPD_CS", "YES"},  // a compound CRS stays compound: its vertical unit is read
    {"GDAL_NUM_THREADS", "1"},
};

}  // namespace

UntrustedInputScope::UntrustedInputScope() {
  for (const auto& [key, value] : kUntrustedOptions) {
    const char* prev = CPLGetThreadLocalConfigOption(key, nullptr);
    had_.push_back(prev != nullptr);
    saved_.emplace_back(key, prev != nullptr ? prev : "");
    CPLSetThreadLocalConfigOption(key, value);
  }
}

UntrustedInputScope::~UntrustedInputScope() {
  for (std::size_t i = 0; i < saved_.size(); ++i) {
    CPLSetThreadLocalConfigOption(saved_[i].first.c_str(),
                                  had_[i] ? saved_[i].second.c_str() : nullptr);
  }
}

std::string GdalErrorText(const std::string& hide, const std::string& label) {
  const char* raw = CPLGetLastErrorMsg();
  std::string msg = (raw != nullptr && *raw != '\0') ? raw : "no detail from GDAL";
  if (!hide.empty()) msg = absl::StrReplaceAll(msg, {{hide, label}});
  // Any remaining absolute path (e.g. one named inside a file) becomes "<path>".
  std::string out;
  for (std::size_t i = 0; i < msg.size();) {
    const bool starts_path =
        msg[i] == '/' && (i == 0 || msg[i - 1] == ' ' || msg[i - 1] == '\'' || msg[i - 1] == '"' ||
                          msg[i - 1] == '(' || msg[i - 1] == '=' || msg[i - 1] == ':');
    if (starts_path && i + 1 < msg.size() && std::isalnum(static_cast<unsigned char>(msg[i + 1]))) {
      out += "<path>";
      while (i < msg.size() && msg[i] != ' ' && msg[i] != '\'' && msg[i] != '"' && msg[i] != ')' &&
             msg[i] != ',')
        ++i;
      continue;
    }
    out += msg[i++];
  }
  if (out.size() > 240) out = out.substr(0, 237) + "...";
  return out;
}

absl::StatusOr<SrsPtr> ParseCrs(const std::string& crs) {
  EnsureGdal();
  // PROJ's database lookup takes milliseconds; the few CRSs a server sees are parsed once.
  static std::mutex mu;
  static std::vector<std::pair<std::string, SrsPtr>> cache;  // at most kCached, newest last
  constexpr std::size_t kCached = 32;
  {
    std::lock_guard lock(mu);
    for (const auto& [text, srs] : cache) {
      if (text == crs) {
        SrsPtr copy(OSRClone(srs.get()));
        OSRSetAxisMappingStrategy(copy.get(), OAMS_TRADITIONAL_GIS_ORDER);
        return copy;
      }
    }
  }
  auto shown = [&] { return crs.size() > 60 ? crs.substr(0, 57) + "..." : crs; };
  if (crs.empty()) return absl::InvalidArgumentError("CRS is empty");
  if (crs.size() > 16384) return absl::InvalidArgumentError("CRS string longer than 16 KiB");
  auto srs = std::make_unique<OGRSpatialReference>();
  QuietGdalErrors quiet;
  if (srs->SetFromUserInput(
          crs.c_str(), OGRSpatialReference::SET_FROM_USER_INPUT_LIMITATIONS_get()) != OGRERR_NONE) {
    return absl::InvalidArgumentError(absl::StrCat("CRS '", shown(),
                                                   "' is not one PROJ knows (an EPSG code such as "
                                                   "\"EPSG:6677\", or WKT)"));
  }
  srs->SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  SrsPtr out(OGRSpatialReference::ToHandle(srs.release()));
  std::lock_guard lock(mu);
  if (cache.size() >= kCached) cache.erase(cache.begin());
  cache.emplace_back(crs, SrsPtr(OSRClone(out.get())));
  return out;
}

SrsPtr HorizontalCopy(OGRSpatialReferenceH srs) {
  SrsPtr copy(OSRClone(srs));
  if (OSRIsCompound(copy.get())) OSRStripVertical(copy.get());
  OSRSetAxisMappingStrategy(copy.get(), OAMS_TRADITIONAL_GIS_ORDER);
  return copy;
}

absl::Status CheckHorizontal(OGRSpatialReferenceH srs, const std::string& what) {
  if (OSRIsProjected(srs) || OSRIsGeographic(srs)) return absl::OkStatus();
  return absl::FailedPreconditionError(
      absl::StrCat(what, " ", CrsName(srs),
                   " is neither projected nor geographic: no transformation to a site"));
}

std::string CrsName(OGRSpatialReferenceH srs) {
  const char* auth = OSRGetAuthorityName(srs, nullptr);
  const char* code = OSRGetAuthorityCode(srs, nullptr);
  if (auth != nullptr && code != nullptr) return absl::StrCat(auth, ":", code);
  const char* name = OSRGetName(srs);
  return name != nullptr ? name : "unnamed CRS";
}

namespace {
std::atomic<std::uint64_t> g_mem_counter{0};
}  // namespace

MemFile::MemFile(std::span<const std::uint8_t> bytes)
    : name_(absl::StrCat("/vsimem/digmap_upload_",
                         g_mem_counter.fetch_add(1, std::memory_order_relaxed), ".tif")) {
  VSILFILE* f = VSIFileFromMemBuffer(name_.c_str(), const_cast<GByte*>(bytes.data()),
                                     static_cast<vsi_l_offset>(bytes.size()), FALSE);
  ok_ = f != nullptr;
  if (f != nullptr) VSIFCloseL(f);
}

MemFile::~MemFile() {
  if (ok_) VSIUnlink(name_.c_str());
}

absl::StatusOr<DatasetPtr> OpenGeoTiff(const std::string& path, const std::string& label) {
  const char* const drivers[] = {"GTiff", nullptr};
  GDALDatasetH ds =
      GDALOpenEx(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY, drivers, nullptr, nullptr);
  if (ds == nullptr) {
    return absl::InvalidArgumentError(
        absl::StrCat(label, ": not a raster GDAL can read as a GeoTIFF (GeoTIFF and COG only; ",
                     GdalErrorText(path, label), ")"));
  }
  DatasetPtr out(ds);
  const char* driver = GDALGetDriverShortName(GDALGetDatasetDriver(ds));
  if (driver == nullptr || std::string(driver) != "GTiff")
    return absl::InvalidArgumentError(absl::StrCat(label, ": not a GeoTIFF"));
  char** files = GDALGetFileList(ds);
  int others = 0;
  for (int i = 0; files != nullptr && files[i] != nullptr; ++i) {
    if (path != files[i]) ++others;
  }
  CSLDestroy(files);
  if (others > 0) {
    return absl::InvalidArgumentError(absl::StrCat(label, ": refers to ", others,
                                                   " other file(s); only self-contained GeoTIFFs "
                                                   "are read"));
  }
  return out;
}

int CPL_STDCALL CancelProgress(double /*complete*/, const char* /*message*/, void* cancel) {
  const auto* token = static_cast<const CancelToken*>(cancel);
  return token == nullptr || token->Check().ok() ? TRUE : FALSE;
}

}  // namespace digmap::io::internal
