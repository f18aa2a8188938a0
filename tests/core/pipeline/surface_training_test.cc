// The default surface model and orthophoto classification into layers.
#include "core/pipeline/surface_training.h"

#include "clients/simdata/default_models.h"

#include <cmath>

#include "gtest/gtest.h"

namespace digmap::pipeline {
namespace {

using simdata::TrainDefaultSurfaceModel;

TEST(SurfaceTrainingTest, TinySiteModelLabelsAnUnseenDay) {
  sim::SimConfig cfg = sim::SimConfig::Tiny();
  cfg.with_ortho = true;
  cfg.num_days = 3;
  sim::SimConfig train_cfg = cfg;
  train_cfg.num_days = 2;
  auto model = TrainDefaultSurfaceModel(train_cfg);
  ASSERT_TRUE(model.ok()) << model.status();
  EXPECT_EQ(model->class_names(), SurfaceClassNames());
  auto s = sim::SiteSimulator::Create(cfg);
  ASSERT_TRUE(s.ok());
  auto day = s->Day(2);
  ASSERT_TRUE(day.ok());
  Layer hag(day->truth.ground.rows(), day->truth.ground.cols());
  for (std::int64_t i = 0; i < hag.size(); ++i)
    hag.data()[i] = day->dem.at("max").data()[i] - day->truth.ground.data()[i];
  std::vector<std::uint8_t> covered(static_cast<std::size_t>(hag.size()), 1);
  covered[0] = 0;
  auto surface = ClassifySurface(*model, day->ortho->rgb, covered, hag);
  ASSERT_TRUE(surface.ok()) << surface.status();
  EXPECT_TRUE(std::isnan(surface->data()[0]));  // not covered
  std::int64_t right = 0, labelled = 0;
  for (std::int64_t i = 1; i < hag.size(); ++i) {
    const float v = surface->data()[i];
    if (std::isnan(v)) continue;
    ++labelled;
    if (static_cast<int>(v) == day->ortho->surface[i]) ++right;
  }
  EXPECT_GT(labelled, hag.size() * 9 / 10);
  EXPECT_GT(static_cast<double>(right) / labelled, 0.9);
  EXPECT_FALSE(ClassifySurface(*model, day->ortho->rgb, std::vector<std::uint8_t>(3, 1), hag).ok());
  sim::SimConfig no_ortho = sim::SimConfig::Tiny();
  EXPECT_FALSE(TrainDefaultSurfaceModel(no_ortho).ok());
}

}  // namespace
}  // namespace digmap::pipeline
