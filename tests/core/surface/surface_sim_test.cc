// The colour+depth classifier on the simulator's orthophotos: train on days 0-3, test on
// days 4-5 and on the hold-out layout; a sweep over the grid, the blur and the depth feature.
#include <cmath>
#include <cstdio>

#include "core/sim/site_simulator.h"
#include "core/surface/colour_depth.h"
#include "core/surface/scores.h"
#include "gtest/gtest.h"

namespace digmap::surface {
namespace {

const std::vector<std::string> kNames = {"soil",    "road",     "vegetation", "building",
                                         "vehicle", "material", "sediment",   "other"};

struct Day {
  sim::DayFlight flight;
  Layer hag;  // height above the true ground [m], NaN without a return
};

std::vector<Day> Days(int layout, int first, int last) {
  sim::SimConfig cfg = sim::SimConfig::Default();
  cfg.with_ortho = true;
  cfg.layout = layout;
  auto s = sim::SiteSimulator::Create(cfg);
  EXPECT_TRUE(s.ok()) << s.status();
  std::vector<Day> out;
  for (int d = first; d <= last; ++d) {
    Day day;
    auto f = s->Day(d);
    EXPECT_TRUE(f.ok()) << f.status();
    day.flight = std::move(*f);
    const Layer& top = day.flight.dem.at("max");
    const Layer& ground = day.flight.truth.ground;
    day.hag = Layer(top.rows(), top.cols());
    for (std::int64_t i = 0; i < top.size(); ++i) {
      day.hag.data()[i] = top.data()[i] - ground.data()[i];
    }
    out.push_back(std::move(day));
  }
  return out;
}

ColourDepthImage View(const Day& d) {
  return {d.flight.ortho->rows, d.flight.ortho->cols, d.flight.ortho->rgb, &d.hag};
}

struct Score {
  double accuracy = 0;   // right / all cells
  double undefined = 0;  // share labelled kUndefined
  std::vector<double> iou;
  double mean_iou = 0;  // over the classes labelled or predicted
};

Score Evaluate(const ColourDepthClassifier& c, const std::vector<Day>& days) {
  const int k = static_cast<int>(kNames.size());
  SurfaceConfusion confusion(k);
  double all = 0, undefined = 0;
  for (const Day& d : days) {
    auto out = c.Classify(View(d));
    EXPECT_TRUE(out.ok());
    EXPECT_TRUE(confusion.Add(*out, d.flight.ortho->surface).ok());
    for (const std::uint8_t p : *out) {
      ++all;
      if (p == kUndefined) ++undefined;
    }
  }
  Score s;
  s.accuracy = confusion.accuracy();
  s.undefined = undefined / all;
  for (int j = 0; j < k; ++j) s.iou.push_back(confusion.iou(j));
  s.mean_iou = confusion.mean_iou();
  return s;
}

absl::StatusOr<ColourDepthClassifier> Train(const ColourDepthParams& p,
                                            const std::vector<Day>& days) {
  auto c = ColourDepthClassifier::Create(p, kNames);
  if (!c.ok()) return c.status();
  for (const Day& d : days) {
    if (auto st = c->Train(View(d), d.flight.ortho->surface); !st.ok()) return st;
  }
  return c;
}

TEST(SurfaceSimTest, SweepAndDefaultAccuracy) {
  const std::vector<Day> train = Days(0, 0, 3), test = Days(0, 4, 5), holdout = Days(1, 0, 1);
  std::printf(
      "| t | blur | depth | accuracy (same layout) | undefined | mean IoU | accuracy "
      "(hold-out layout) | mean IoU (hold-out) |\n|---|---|---|---|---|---|---|---|\n");
  for (DepthFeature depth : {DepthFeature::kHeight, DepthFeature::kLaplacian}) {
    for (int t : {4, 8, 16, 32, 64}) {
      for (int blur : {1, 3, 7}) {
        ColourDepthParams p;
        p.grid_cells = t;
        p.blur_kernel = blur;
        p.depth = depth;
        auto c = Train(p, train);
        ASSERT_TRUE(c.ok()) << c.status();
        const Score s = Evaluate(*c, test), h = Evaluate(*c, holdout);
        std::printf("| %d | %d | %s | %.3f | %.3f | %.3f | %.3f | %.3f |\n", t, blur,
                    depth == DepthFeature::kHeight ? "height" : "|laplacian|", s.accuracy,
                    s.undefined, s.mean_iou, h.accuracy, h.mean_iou);
      }
    }
  }
  const ColourDepthParams defaults;
  auto c = Train(defaults, train);
  ASSERT_TRUE(c.ok());
  const Score s = Evaluate(*c, test), h = Evaluate(*c, holdout);
  std::printf("defaults (t %d, blur %d, height): accuracy %.3f, hold-out %.3f; IoU per class:",
              defaults.grid_cells, defaults.blur_kernel, s.accuracy, h.accuracy);
  for (std::size_t j = 0; j < kNames.size(); ++j)
    std::printf(" %s %.2f", kNames[j].c_str(), s.iou[j]);
  std::printf("\n");
  // Measured: 0.967 / 0.988; road 0.99, vegetation 0.99, vehicle 0.87, mean IoU 0.825.
  EXPECT_GT(s.accuracy, 0.95);
  EXPECT_GT(h.accuracy, 0.97);
  EXPECT_GT(s.iou[1], 0.95);  // road
  EXPECT_GT(s.iou[2], 0.95);  // vegetation
  EXPECT_GT(s.iou[4], 0.8);   // vehicle
  EXPECT_GT(s.mean_iou, 0.75);
  EXPECT_LT(s.undefined, 0.05);
}

}  // namespace
}  // namespace digmap::surface
