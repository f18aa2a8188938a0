// Input format names.
#include "core/common/input_format.h"

namespace digmap {

std::string_view InputFormatName(InputFormat format) {
  switch (format) {
    case InputFormat::kGeoTiff:
      return "geotiff";
    case InputFormat::kPcd:
      return "pcd";
    case InputFormat::kPly:
      return "ply";
    case InputFormat::kLas:
      return "las";
  }
  return "unknown";
}

std::optional<InputFormat> InputFormatFromName(std::string_view name) {
  for (InputFormat f :
       {InputFormat::kGeoTiff, InputFormat::kPcd, InputFormat::kPly, InputFormat::kLas}) {
    if (InputFormatName(f) == name) return f;
  }
  return std::nullopt;
}

}  // namespace digmap
