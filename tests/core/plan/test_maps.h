// Helpers that build small costmaps and semantic maps for the plan tests.
#pragma once

#include <vector>

#include "core/fuse/semantic_regions.h"
#include "core/grid/layer.h"
#include "core/grid/site_grid.h"
#include "core/plan/costmap.h"

namespace digmap::plan::testing {

inline SiteGrid Grid(int rows, int cols, double cell = 0.25) {
  SiteGrid g;
  g.origin_x = 381000.0;
  g.origin_y = 3951000.0;
  g.cell_size = cell;
  g.rows = rows;
  g.cols = cols;
  return g;
}

// A semantic map whose fields are the given dense layers (empty layer = no field).
inline fuse::SemanticMap MakeSemantic(const SiteGrid& g, const std::vector<std::pair<ObjectClass, Layer>>& layers,
                                      float threshold = 0.3f) {
  fuse::SemanticMap m;
  m.grid = g;
  m.num_days = 1;
  m.region_params.threshold = threshold;
  for (ObjectClass c : kAllObjectClasses) m.fields[ToIndex(c)] = fuse::FusedField::FromLayer(Layer(g.rows, g.cols, 0.0f));
  for (const auto& [c, l] : layers) {
    m.fields[ToIndex(c)] = fuse::FusedField::FromLayer(l);
    auto regs = fuse::ExtractRegions(g, m.fields[ToIndex(c)], c, m.region_params);
    if (regs.ok())
      for (auto& r : *regs) m.regions.push_back(std::move(r));
  }
  return m;
}

inline void FillRect(Layer& l, int r0, int c0, int r1, int c1, float v) {
  for (int r = r0; r < r1; ++r)
    for (int c = c0; c < c1; ++c) l.at(r, c) = v;
}

}  // namespace digmap::plan::testing
