// The seven object classes of the construction-site paper, with stable names.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

namespace digmap {

// Stable numeric values: they are stored in SQLite and on the wire; never renumber.
enum class ObjectClass : std::uint8_t {
  kSediment = 0,
  kBackhoe = 1,
  kDumpTruck = 2,
  kConstructionVehicle = 3,
  kPersonalVehicle = 4,
  kConstructionMaterial = 5,
  kNoise = 6,
};

inline constexpr int kNumObjectClasses = 7;

inline constexpr std::array<ObjectClass, kNumObjectClasses> kAllObjectClasses = {
    ObjectClass::kSediment,          ObjectClass::kBackhoe,
    ObjectClass::kDumpTruck,         ObjectClass::kConstructionVehicle,
    ObjectClass::kPersonalVehicle,   ObjectClass::kConstructionMaterial,
    ObjectClass::kNoise};

// Stable snake_case name ("dump_truck"). Names are part of the file and API formats.
[[nodiscard]] std::string_view ObjectClassName(ObjectClass c);

// Inverse of ObjectClassName; nullopt for an unknown name. Case-sensitive.
[[nodiscard]] std::optional<ObjectClass> ObjectClassFromName(std::string_view name);

// nullopt when `value` is not one of the enum's values.
[[nodiscard]] std::optional<ObjectClass> ObjectClassFromInt(int value);

[[nodiscard]] constexpr int ToIndex(ObjectClass c) { return static_cast<int>(c); }

}  // namespace digmap
