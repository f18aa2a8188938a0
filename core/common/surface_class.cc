// Names of the surface classes.
#include "core/common/surface_class.h"

namespace digmap {

const std::array<std::string_view, kNumSurfaceClasses>& SurfaceClassNames() {
  static constexpr std::array<std::string_view, kNumSurfaceClasses> kNames = {
      "soil", "road", "vegetation", "building", "vehicle", "material", "sediment", "other"};
  return kNames;
}

std::string_view SurfaceClassName(SurfaceClass c) {
  const int i = ToIndex(c);
  return i >= 0 && i < kNumSurfaceClasses ? SurfaceClassNames()[i] : std::string_view("invalid");
}

std::optional<SurfaceClass> SurfaceClassFromName(std::string_view name) {
  for (int i = 0; i < kNumSurfaceClasses; ++i) {
    if (SurfaceClassNames()[i] == name) return static_cast<SurfaceClass>(i);
  }
  return std::nullopt;
}

}  // namespace digmap
