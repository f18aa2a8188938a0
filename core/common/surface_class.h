// What an orthophoto cell shows: the surface classes of the colour+depth classifier.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

namespace digmap {

// Stable numeric values: stored in surface label tiles, models and on the wire; never
// renumber.
enum class SurfaceClass : std::uint8_t {
  kSoil = 0,
  kRoad = 1,        // gravel or paved site road
  kVegetation = 2,  // grass, bushes
  kBuilding = 3,    // site office, toilets, sheds
  kVehicle = 4,     // backhoes, dump trucks, construction and personal vehicles
  kMaterial = 5,    // construction material
  kSediment = 6,    // sediment piles
  kOther = 7,       // people, poles, fences, spikes
};

inline constexpr int kNumSurfaceClasses = 8;

// Stable lowercase name ("road"). Names are part of the model and API formats.
[[nodiscard]] std::string_view SurfaceClassName(SurfaceClass c);

// The names in value order.
[[nodiscard]] const std::array<std::string_view, kNumSurfaceClasses>& SurfaceClassNames();

// Inverse of SurfaceClassName; nullopt for an unknown name.
[[nodiscard]] std::optional<SurfaceClass> SurfaceClassFromName(std::string_view name);

[[nodiscard]] constexpr int ToIndex(SurfaceClass c) { return static_cast<int>(c); }

}  // namespace digmap
