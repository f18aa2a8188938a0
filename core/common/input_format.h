// The file formats a flight can be uploaded in.
#pragma once

#include <optional>
#include <string_view>

namespace digmap {

// The formats the API names. Their names (InputFormatName) are stored with each flight:
// never rename.
enum class InputFormat { kGeoTiff, kPcd, kPly, kLas };

// "geotiff", "pcd", "ply", "las".
[[nodiscard]] std::string_view InputFormatName(InputFormat format);
// Inverse of InputFormatName; nullopt for any other name.
[[nodiscard]] std::optional<InputFormat> InputFormatFromName(std::string_view name);

}  // namespace digmap
