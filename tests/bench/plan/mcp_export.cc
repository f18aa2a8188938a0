// Exports the planning scene's semantic cost raster (raw float32, row-major, inf = lethal)
// and A* costs for a few start/goal pairs, for tests/bench/plan/mcp_compare.py.
// Usage: plan_mcp_export OUT_DIR [SIDE=1000] [PAIRS=6]
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <string>

#include "core/plan/astar.h"
#include "tests/bench/plan/plan_scene.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s OUT_DIR [SIDE] [PAIRS]\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  const int side = argc > 2 ? std::atoi(argv[2]) : 1000;
  const int pairs = argc > 3 ? std::atoi(argv[3]) : 6;
  auto scene = digmap::bench::MakePlanScene(side);
  const digmap::plan::Costmap& cm = *scene->costmap;
  const digmap::Layer cost = cm.CostLayer(/*semantic=*/true);
  {
    std::ofstream f(dir + "/cost.f32", std::ios::binary);
    f.write(reinterpret_cast<const char*>(cost.data()), static_cast<std::streamsize>(cost.size() * 4));
  }
  std::ofstream meta(dir + "/paths.json");
  meta << "{\"rows\": " << side << ", \"cols\": " << side
       << ", \"cell_size\": " << cm.grid().cell_size << ", \"paths\": [";
  std::mt19937 rng(5);
  digmap::plan::PlannerWorkspace ws;
  int written = 0;
  for (int k = 0; written < pairs && k < 100 * pairs; ++k) {
    digmap::CellIndex s{2, 2}, t{side - 3, side - 3};
    if (k > 0) {
      s = {static_cast<int>(rng() % side), static_cast<int>(rng() % side)};
      t = {static_cast<int>(rng() % side), static_cast<int>(rng() % side)};
    }
    auto r = digmap::plan::AStar(cm, s, t, ws);
    if (!r.ok()) continue;
    char buf[256];
    // cost_cells: the path cost in cell units (metres / cell size), as MCP_Geometric uses.
    std::snprintf(buf, sizeof(buf),
                  "%s{\"start\": [%d, %d], \"goal\": [%d, %d], \"cost_cells\": %.9f, "
                  "\"expansions\": %lld}",
                  written ? ", " : "", s.row, s.col, t.row, t.col, r->cost / cm.grid().cell_size,
                  static_cast<long long>(r->expansions));
    meta << buf;
    ++written;
  }
  meta << "]}\n";
  std::printf("wrote %s/cost.f32 (%d x %d) and %d paths\n", dir.c_str(), side, side, written);
  return written > 0 ? 0 : 1;
}
