// Where digmapd finds the default model files that the build (digmap-train-default) writes.
#pragma once

#include <string>
#include <string_view>

#include "absl/status/statusor.h"

namespace digmap::server {

inline constexpr std::string_view kDefaultModelFileName = "default_model.dm";
inline constexpr std::string_view kDefaultSurfaceModelFileName = "default_surface_model.dsm";

// `configured` when it is not empty (NOT_FOUND when it does not exist). Otherwise the first
// existing one of <exe_dir>/../<file_name> (the build tree: build/server/digmapd next to
// build/<file_name>) and <exe_dir>/../share/digmap/<file_name> (an install prefix:
// <prefix>/bin/digmapd). NOT_FOUND naming the places looked at, with the config key to set.
[[nodiscard]] absl::StatusOr<std::string> ResolveModelFile(const std::string& configured,
                                                           std::string_view file_name,
                                                           std::string_view config_key);

}  // namespace digmap::server
