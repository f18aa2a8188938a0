// CRS strings as a user gives them (site creation, uploads): parsed without file or network
// access, and checked for what they are used for.
#pragma once

#include <string>

#include "absl/status/status.h"

namespace digmap::io {

// A site's CRS: an "EPSG:n" code (or another AUTHORITY:CODE PROJ knows) or WKT, naming a
// projected CRS whose axes are metres (every site coordinate is metres). The string is
// parsed by PROJ's database only: no file path, URL or PROJ network lookup is followed.
// INVALID_ARGUMENT with the reason for: an empty or over-long string (> 16 KiB), one that
// PROJ does not know (`EPSG:99999`, garbage), a geographic (degrees), geocentric, vertical or
// local engineering CRS, and a projected CRS in feet or other non-metre units.
[[nodiscard]] absl::Status ValidateSiteCrs(const std::string& crs);

// The CRS of an upload's coordinates (point clouds, a GeoTIFF that names none): as above but
// any horizontal CRS PROJ can transform is accepted (geographic lon/lat included; a
// compound CRS's vertical part is ignored). INVALID_ARGUMENT for unknown strings.
[[nodiscard]] absl::Status ValidateInputCrs(const std::string& crs);

}  // namespace digmap::io
