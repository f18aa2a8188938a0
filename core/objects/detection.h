// Objects found on one day's DEM and their classification.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "core/common/object_class.h"
#include "core/grid/geometry.h"
#include "core/grid/site_grid.h"

namespace digmap {

// Per-class probabilities (or vote shares), indexed by ToIndex(ObjectClass). Sum to 1 when
// produced by a classifier.
using ClassProbabilities = std::array<float, kNumObjectClasses>;

// The cells an object covers on the site grid (unordered, each once).
struct Footprint {
  std::vector<CellIndex> cells;

  [[nodiscard]] std::size_t size() const { return cells.size(); }
  [[nodiscard]] bool empty() const { return cells.empty(); }
  // Area [m^2] on `grid`.
  [[nodiscard]] double AreaM2(const SiteGrid& grid) const {
    return static_cast<double>(cells.size()) * grid.cell_size * grid.cell_size;
  }
};

// A classified object of one flight.
struct Detection {
  std::int64_t id = 0;  // unique within a flight; 0 = not yet assigned
  ObjectClass object_class = ObjectClass::kNoise;
  float confidence = 0.0f;             // probability of object_class [0, 1]
  ClassProbabilities probabilities{};  // all classes
  Footprint footprint;
  OrientedBox box;           // oriented bounding box of the footprint (world frame)
  float max_height = 0.0f;   // max height above ground [m]
};

}  // namespace digmap
