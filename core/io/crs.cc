// CRS strings from users: parsed by PROJ's database alone, checked for their use.
#include "core/io/crs.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/io/gdal_util.h"

namespace digmap::io {

absl::Status ValidateSiteCrs(const std::string& crs) {
  auto srs = internal::ParseCrs(crs);
  if (!srs.ok()) return srs.status();
  OGRSpatialReferenceH h = srs->get();
  const std::string name = internal::CrsName(h);
  if (OSRIsCompound(h)) {
    return absl::InvalidArgumentError(
        absl::StrCat("site CRS ", name, " is compound; give its horizontal, projected part"));
  }
  if (!OSRIsProjected(h)) {
    const char* kind = OSRIsGeographic(h)   ? "geographic (degrees)"
                       : OSRIsGeocentric(h) ? "geocentric"
                       : OSRIsVertical(h)   ? "vertical"
                       : OSRIsLocal(h)      ? "a local engineering CRS"
                                            : "not projected";
    return absl::InvalidArgumentError(
        absl::StrCat("site CRS ", name, " is ", kind,
                     "; a site needs a projected CRS in metres (e.g. the UTM zone's EPSG code)"));
  }
  char* unit = nullptr;
  const double to_m = OSRGetLinearUnits(h, &unit);
  if (!(std::fabs(to_m - 1.0) < 1e-9)) {
    return absl::InvalidArgumentError(absl::StrCat("site CRS ", name, " has units of ",
                                                   unit != nullptr ? unit : "?", " (", to_m,
                                                   " m); site coordinates are metres"));
  }
  return absl::OkStatus();
}

absl::Status ValidateInputCrs(const std::string& crs) {
  auto srs = internal::ParseCrs(crs);
  if (!srs.ok()) return srs.status();
  const absl::Status st =
      internal::CheckHorizontal(internal::HorizontalCopy(srs->get()).get(), "CRS");
  return st.ok() ? st : absl::InvalidArgumentError(st.message());
}

}  // namespace digmap::io
