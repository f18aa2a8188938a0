// Synthetic large sites for the fuse and plan benchmarks: usual areas, daily detections,
// a latest-flight object layer. Deterministic for a seed.
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include "core/common/object_class.h"
#include "core/grid/geometry.h"
#include "core/grid/layer.h"
#include "core/grid/region.h"
#include "core/grid/site_grid.h"
#include "core/objects/detection.h"

namespace digmap::bench {

struct SyntheticArea {
  ObjectClass object_class;
  double x0, y0, x1, y1;  // local metres
};

struct SyntheticSite {
  SiteGrid grid;
  std::vector<SyntheticArea> areas;
};

// A site of rows x cols cells at 0.25 m with a usual area (40 x 30 m) every 100 m, classes
// cycling through the six area classes.
inline SyntheticSite MakeSyntheticSite(int rows, int cols) {
  SyntheticSite s;
  s.grid.origin_x = 381000.0;
  s.grid.origin_y = 3951000.0;
  s.grid.cell_size = 0.25;
  s.grid.rows = rows;
  s.grid.cols = cols;
  const ObjectClass classes[] = {ObjectClass::kDumpTruck,       ObjectClass::kBackhoe,
                                 ObjectClass::kSediment,        ObjectClass::kConstructionVehicle,
                                 ObjectClass::kPersonalVehicle, ObjectClass::kConstructionMaterial};
  int k = 0;
  for (double y = 30.0; y + 40.0 < s.grid.height_m(); y += 100.0)
    for (double x = 30.0; x + 50.0 < s.grid.width_m(); x += 100.0)
      s.areas.push_back({classes[(k++) % 6], x, y, x + 40.0, y + 30.0});
  return s;
}

inline void ObjectSize(ObjectClass c, double& length, double& width) {
  switch (c) {
    case ObjectClass::kDumpTruck: length = 8.0; width = 2.5; return;
    case ObjectClass::kBackhoe: length = 7.0; width = 3.0; return;
    case ObjectClass::kSediment: length = 12.0; width = 10.0; return;
    case ObjectClass::kConstructionVehicle: length = 6.0; width = 3.0; return;
    case ObjectClass::kPersonalVehicle: length = 4.5; width = 1.8; return;
    default: length = 6.0; width = 2.0; return;
  }
}

// One day's detections: 3 objects in every area, at random positions inside it.
inline std::vector<Detection> MakeSyntheticDay(const SyntheticSite& s, int day) {
  std::mt19937 rng(1000 + day);
  std::vector<Detection> out;
  std::int64_t id = 1;
  for (const SyntheticArea& a : s.areas) {
    for (int i = 0; i < 3; ++i) {
      double l, w;
      ObjectSize(a.object_class, l, w);
      std::uniform_real_distribution<double> ux(a.x0 + l / 2, a.x1 - l / 2), uy(a.y0 + l / 2, a.y1 - l / 2);
      Detection d;
      d.id = id++;
      d.object_class = a.object_class;
      d.box = OrientedBox{{s.grid.origin_x + ux(rng), s.grid.origin_y + uy(rng)}, l, w,
                          (rng() % 2) ? 0.0 : M_PI / 2};
      ForEachCellInBox(s.grid, d.box, [&](CellIndex c) { d.footprint.cells.push_back(c); });
      out.push_back(std::move(d));
    }
  }
  return out;
}

// Latest flight: the day's objects plus scattered piles (2-8 m) off the areas, as a
// height-above-ground layer (2 m on objects, 0 elsewhere). Corners stay free.
inline Layer MakeObjectLayer(const SyntheticSite& s, const std::vector<Detection>& day, int seed) {
  Layer hag(s.grid.rows, s.grid.cols, 0.0f);
  for (const Detection& d : day)
    for (const CellIndex& c : d.footprint.cells) hag.at(c) = 2.0f;
  std::mt19937 rng(seed);
  const int piles = static_cast<int>(s.grid.width_m() * s.grid.height_m() / 400.0);
  std::uniform_real_distribution<double> ux(20.0, s.grid.width_m() - 20.0),
      uy(20.0, s.grid.height_m() - 20.0), us(2.0, 8.0);
  for (int i = 0; i < piles; ++i) {
    const OrientedBox b{{s.grid.origin_x + ux(rng), s.grid.origin_y + uy(rng)}, us(rng), us(rng),
                        0.3 * i};
    ForEachCellInBox(s.grid, b, [&](CellIndex c) { hag.at(c) = 1.5f; });
  }
  return hag;
}

}  // namespace digmap::bench
