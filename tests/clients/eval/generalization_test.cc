// Perception on simulated sites of families the model never saw: every family in turn is
// held out, a model trained on the others is tested on it. These are the numbers that say
// whether the chain generalizes; same-distribution numbers are not evidence of that.
// `digmap-eval --generalization --sites 3 --seed 7` (3 sites x 3 days of 160 x 120 m per
// family, 100 trees; about a minute on 2 cores), another seed than docs/evaluation.md's; the thresholds sit about 0.05 below what it
// measured when written (object IoU 0.623, cell 0.648, true->noise 2.3%, worst day's ground
// RMSE 0.072 m; printed on every run).
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "clients/eval/flight_eval.h"
#include "clients/simdata/training_set.h"
#include "core/common/object_class.h"

namespace digmap::eval {
namespace {

struct Fixture {
  std::vector<simdata::LabelledSite> sites;
  pl::PerceptionParams params;
};

const Fixture& Sites() {
  static const Fixture* fx = [] {
    auto* f = new Fixture;
    simdata::SiteSpace space;
    space.families = {0, 1, 2, 3};
    space.sites_per_family = 3;
    space.days = 3;
    space.width_m = 160.0;
    space.height_m = 120.0;
    space.seed = 7;
    const std::vector<sim::SimConfig> configs = simdata::SiteConfigs(space);
    auto sites = simdata::MakeLabelledSites(configs, f->params, /*threads=*/2);
    EXPECT_TRUE(sites.ok()) << sites.status();
    if (sites.ok()) f->sites = *std::move(sites);
    return f;
  }();
  return *fx;
}

TEST(GeneralizationTest, HeldOutFamilies) {
  const Fixture& fx = Sites();
  ASSERT_EQ(fx.sites.size(), 12u);
  pl::TrainParams train;
  train.forest.num_trees = 100;
  DayResult pooled;
  double worst_ground = 0.0;
  for (int held = 0; held < 4; ++held) {
    std::vector<const simdata::LabelledSite*> others;
    for (const auto& s : fx.sites) {
      if (s.family != held) others.push_back(&s);
    }
    auto model = simdata::TrainOnSites(others, train);
    ASSERT_TRUE(model.ok()) << model.status();
    DayResult family;
    for (const auto& s : fx.sites) {
      if (s.family != held) continue;
      for (std::size_t d = 0; d < s.flights.size(); ++d) {
        const DayResult r = EvaluateFlight("day", s.dems[d], s.flights[d], *model, fx.params,
                                           s.true_grounds[d]);
        ASSERT_GT(r.ground.cells, 0);
        // The target for the fused ground, on every simulated day of every family
        // (deepening pits, fill, regraded roads, steep banks): RMSE <= 0.10 m.
        EXPECT_LE(r.ground.rmse, 0.10) << "family " << held << " site " << s.config.seed
                                       << " day " << d;
        worst_ground = std::max(worst_ground, r.ground.rmse);
        family.Pool(r);
      }
    }
    std::printf("family %d held out: object IoU %.3f, cell IoU %.3f\n", held,
                family.metrics.objects.MeanIou(), family.metrics.cells.MeanIou());
    pooled.Pool(family);
  }
  const pl::FailureCounts& fc = pooled.metrics.failures;
  const double to_noise = static_cast<double>(fc.true_to_noise) / fc.true_objects;
  std::printf("pooled held out: object IoU %.3f, cell IoU %.3f, true->noise %.1f%% of %lld, "
              "fragments %lld, specks %lld, worst ground RMSE %.3f m\n",
              pooled.metrics.objects.MeanIou(), pooled.metrics.cells.MeanIou(), 100 * to_noise,
              static_cast<long long>(fc.true_objects), static_cast<long long>(fc.fragments),
              static_cast<long long>(fc.specks), worst_ground);
  const auto iou = pooled.metrics.objects.Iou();
  for (int c = 0; c < kNumObjectClasses; ++c) {
    std::printf("  %-22s %.3f\n", std::string(ObjectClassName(static_cast<ObjectClass>(c))).c_str(),
                iou[static_cast<std::size_t>(c)]);
  }
  // Measured at this scale: see the printout. The targets (0.80 object, 0.70 cell,
  // every class >= 0.6) are not met yet (docs/evaluation.md); these guard what is reached.
  EXPECT_GE(pooled.metrics.objects.MeanIou(), 0.57);
  EXPECT_GE(pooled.metrics.cells.MeanIou(), 0.58);
  // Real objects are not dumped into noise: the target.
  EXPECT_LT(to_noise, 0.05);
}

}  // namespace
}  // namespace digmap::eval
