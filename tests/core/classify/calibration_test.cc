// Known-answer tests of the isotonic confidence calibration and the calibration error.
#include "core/classify/calibration.h"

#include <cmath>
#include <vector>

#include "gtest/gtest.h"

namespace digmap::classify {
namespace {

TEST(CalibrationTest, OverconfidentScoresMapToTheirObservedAccuracy) {
  // Scores 0.9 are right half of the time, scores 0.3 a tenth of the time.
  std::vector<float> s;
  std::vector<std::uint8_t> c;
  for (int i = 0; i < 100; ++i) {
    s.push_back(0.9f);
    c.push_back(i % 2 == 0);
    s.push_back(0.3f);
    c.push_back(i % 10 == 0);
  }
  auto cal = Calibration::Fit(s, c);
  ASSERT_TRUE(cal.ok()) << cal.status();
  EXPECT_NEAR(cal->Apply(0.9f), 0.5f, 1e-6);
  EXPECT_NEAR(cal->Apply(0.3f), 0.1f, 1e-6);
  EXPECT_NEAR(cal->Apply(0.6f), 0.3f, 1e-6);  // linear between the knots
  EXPECT_NEAR(cal->Apply(1.0f), 0.5f, 1e-6);  // flat beyond the ends
  EXPECT_NEAR(ExpectedCalibrationError(s, c), 0.5 * 0.4 + 0.5 * 0.2, 1e-6);
  std::vector<float> calibrated;
  for (float v : s) calibrated.push_back(cal->Apply(v));
  EXPECT_NEAR(ExpectedCalibrationError(calibrated, c), 0.0, 1e-6);
}

TEST(CalibrationTest, ViolatorsArePooledIntoAMonotoneMap) {
  // 0.2 right, 0.4 wrong, 0.6 right, 0.8 right: the 0.2/0.4 pair pools to 0.5.
  const std::vector<float> s = {0.2f, 0.4f, 0.6f, 0.8f};
  const std::vector<std::uint8_t> c = {1, 0, 1, 1};
  auto cal = Calibration::Fit(s, c, 20, /*min_samples=*/1);
  ASSERT_TRUE(cal.ok());
  ASSERT_EQ(cal->knots().size(), 2u);
  EXPECT_NEAR(cal->knots()[0].x, 0.3f, 1e-6);
  EXPECT_NEAR(cal->knots()[0].y, 0.5f, 1e-6);
  EXPECT_NEAR(cal->knots()[1].y, 1.0f, 1e-6);
  float prev = 0.0f;
  for (float x = 0.0f; x <= 1.0f; x += 0.05f) {
    EXPECT_GE(cal->Apply(x), prev);
    prev = cal->Apply(x);
  }
}

TEST(CalibrationTest, TooFewSamplesGiveTheIdentityAndTextRoundTrips) {
  auto few = Calibration::Fit(std::vector<float>{0.5f}, std::vector<std::uint8_t>{1});
  ASSERT_TRUE(few.ok());
  EXPECT_TRUE(few->identity());
  EXPECT_FLOAT_EQ(few->Apply(0.37f), 0.37f);
  auto cal = Calibration::Parse("0.1:0.05 0.5:0.4 0.95:0.9");
  ASSERT_TRUE(cal.ok()) << cal.status();
  auto back = Calibration::Parse(cal->ToString());
  ASSERT_TRUE(back.ok());
  EXPECT_FLOAT_EQ(back->Apply(0.7f), cal->Apply(0.7f));
  EXPECT_FALSE(Calibration::Parse("0.5:0.4 0.3:0.5").ok());
  EXPECT_FALSE(Calibration::Parse("0.5:1.5").ok());
  EXPECT_FALSE(Calibration::Parse("x").ok());
  EXPECT_FALSE(Calibration::Fit(std::vector<float>{1.5f}, std::vector<std::uint8_t>{1}).ok());
}

}  // namespace
}  // namespace digmap::classify
