// Building the per-category node grids.
#include "core/reloc/node_index.h"

#include <algorithm>
#include <limits>

#include "absl/strings/str_cat.h"

namespace digmap::reloc {

absl::StatusOr<std::shared_ptr<const RelocMap>> RelocMap::Create(NodeMap map) {
  std::shared_ptr<RelocMap> out(new RelocMap());
  out->grids_.resize(map.categories().size());
  const auto& nodes = map.nodes();
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const WorldPoint p = nodes[i].position;
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) {
      return absl::InvalidArgumentError(absl::StrCat("node ", i, " has a non-finite position"));
    }
    out->grids_[nodes[i].category].members.push_back(static_cast<int>(i));
  }
  for (Grid& g : out->grids_) {
    if (g.members.empty()) continue;
    double xmin = std::numeric_limits<double>::infinity(), ymin = xmin;
    double xmax = -xmin, ymax = -xmin;
    for (int i : g.members) {
      xmin = std::min(xmin, nodes[i].position.x);
      xmax = std::max(xmax, nodes[i].position.x);
      ymin = std::min(ymin, nodes[i].position.y);
      ymax = std::max(ymax, nodes[i].position.y);
    }
    const double w = std::max(xmax - xmin, 1.0), h = std::max(ymax - ymin, 1.0);
    double cell = std::max(1.0, std::sqrt(w * h / static_cast<double>(g.members.size())));
    cell = std::max({cell, w / 4096.0, h / 4096.0});
    g.x0 = xmin;
    g.y0 = ymin;
    g.cell = cell;
    g.inv_cell = 1.0 / cell;
    g.nx = static_cast<int>(std::floor(w / cell)) + 1;
    g.ny = static_cast<int>(std::floor(h / cell)) + 1;
    std::vector<int> cell_of(g.members.size());
    g.cell_start.assign(static_cast<std::size_t>(g.nx) * g.ny + 1, 0);
    for (std::size_t k = 0; k < g.members.size(); ++k) {
      const WorldPoint p = nodes[g.members[k]].position;
      const int c = std::min(g.nx - 1, static_cast<int>((p.x - g.x0) * g.inv_cell));
      const int r = std::min(g.ny - 1, static_cast<int>((p.y - g.y0) * g.inv_cell));
      cell_of[k] = r * g.nx + c;
      ++g.cell_start[cell_of[k] + 1];
    }
    for (std::size_t c = 1; c < g.cell_start.size(); ++c) g.cell_start[c] += g.cell_start[c - 1];
    std::vector<int> fill(g.cell_start.begin(), g.cell_start.end() - 1);
    g.ids.resize(g.members.size());
    g.xs.resize(g.members.size());
    g.ys.resize(g.members.size());
    for (std::size_t k = 0; k < g.members.size(); ++k) {
      const int slot = fill[cell_of[k]]++;
      const int id = g.members[k];
      g.ids[slot] = id;
      g.xs[slot] = nodes[id].position.x;
      g.ys[slot] = nodes[id].position.y;
    }
  }
  out->map_ = std::move(map);
  return std::shared_ptr<const RelocMap>(std::move(out));
}

}  // namespace digmap::reloc
