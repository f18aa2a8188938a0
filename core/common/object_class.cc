// Names of the object classes.
#include "core/common/object_class.h"

namespace digmap {
namespace {
constexpr std::array<std::string_view, kNumObjectClasses> kNames = {
    "sediment",         "backhoe",
    "dump_truck",       "construction_vehicle",
    "personal_vehicle", "construction_material",
    "noise"};
}  // namespace

std::string_view ObjectClassName(ObjectClass c) { return kNames[static_cast<int>(c)]; }

std::optional<ObjectClass> ObjectClassFromName(std::string_view name) {
  for (int i = 0; i < kNumObjectClasses; ++i) {
    if (kNames[i] == name) return static_cast<ObjectClass>(i);
  }
  return std::nullopt;
}

std::optional<ObjectClass> ObjectClassFromInt(int value) {
  if (value < 0 || value >= kNumObjectClasses) return std::nullopt;
  return static_cast<ObjectClass>(value);
}

}  // namespace digmap
