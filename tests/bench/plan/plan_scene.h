// The 4000 x 4000 planning scene shared by the plan benchmark and the MCP export tool.
#pragma once

#include <memory>

#include "core/fuse/fused_map.h"
#include "core/fuse/semantic_regions.h"
#include "core/plan/costmap.h"
#include "tests/bench/fuse/synthetic_days.h"

namespace digmap::bench {

struct PlanScene {
  SyntheticSite site;
  Layer objects;  // latest flight, height above ground
  std::unique_ptr<fuse::SemanticMap> semantic;
  std::unique_ptr<plan::Costmap> costmap;
};

// 10 fused synthetic days; the latest flight is day 10 plus scattered piles.
inline std::unique_ptr<PlanScene> MakePlanScene(int side, double inflation_m = 1.25) {
  auto s = std::make_unique<PlanScene>();
  s->site = MakeSyntheticSite(side, side);
  auto fm = fuse::FusedMap::Create(s->site.grid);
  for (int d = 0; d < 10; ++d) (void)fm->AddDay(fuse::DayId{d}, d, MakeSyntheticDay(s->site, d));
  s->semantic = std::make_unique<fuse::SemanticMap>(std::move(*fuse::BuildSemanticMap(*fm)));
  s->objects = MakeObjectLayer(s->site, MakeSyntheticDay(s->site, 10), 77);
  plan::CostmapParams p;
  p.inflation_radius_m = inflation_m;
  p.class_weights[ToIndex(ObjectClass::kDumpTruck)] = 0.0f;
  s->costmap = std::make_unique<plan::Costmap>(
      std::move(*plan::Costmap::Build(s->site.grid, {&s->objects, 0.5f, nullptr}, s->semantic.get(), p)));
  return s;
}

}  // namespace digmap::bench
