// The digmap version string.
#pragma once

#include <string_view>

namespace digmap::server {
inline constexpr std::string_view kVersion = "0.1.0";
}
