// Tests of the exact Euclidean distance transform against brute force.
#include "core/fuse/edt.h"

#include <cstdint>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace digmap::fuse {
namespace {

std::vector<float> BruteForce(const std::vector<std::uint8_t>& mask, int rows, int cols) {
  std::vector<std::pair<int, int>> seeds;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
      if (mask[r * cols + c]) seeds.emplace_back(r, c);
  std::vector<float> out(static_cast<std::size_t>(rows) * cols, kNoSeed);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      double best = kNoSeed;
      for (auto [sr, sc] : seeds)
        best = std::min(best, static_cast<double>((r - sr) * (r - sr) + (c - sc) * (c - sc)));
      out[r * cols + c] = static_cast<float>(best);
    }
  return out;
}

TEST(EdtTest, MatchesBruteForceOnRandomMasks) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const int rows = 1 + static_cast<int>(rng() % 40), cols = 1 + static_cast<int>(rng() % 40);
    const double density = (trial % 4 == 0) ? 0.002 : 0.05;
    std::vector<std::uint8_t> mask(static_cast<std::size_t>(rows) * cols);
    for (auto& m : mask) m = std::uniform_real_distribution<>(0, 1)(rng) < density;
    const auto got = SquaredEdt(mask.data(), rows, cols);
    const auto want = BruteForce(mask, rows, cols);
    for (std::size_t i = 0; i < got.size(); ++i) ASSERT_EQ(got[i], want[i]) << "trial " << trial;
  }
}

TEST(EdtTest, ExactOnGridWiderThan5000Cells) {
  // OpenCV 4.6's DIST_MASK_PRECISE is wrong from column 4096 on; this must not be.
  const int rows = 24, cols = 5300;
  std::vector<std::uint8_t> mask(static_cast<std::size_t>(rows) * cols, 0);
  mask[3 * cols + 5100] = 1;
  mask[20 * cols + 4500] = 1;
  mask[10 * cols + 17] = 1;
  const auto got = SquaredEdt(mask.data(), rows, cols);
  const auto want = BruteForce(mask, rows, cols);
  for (std::size_t i = 0; i < got.size(); ++i) ASSERT_EQ(got[i], want[i]) << "cell " << i;
}

TEST(EdtTest, NoSeedGivesSentinel) {
  std::vector<std::uint8_t> mask(12, 0);
  for (float v : SquaredEdt(mask.data(), 3, 4)) EXPECT_EQ(v, kNoSeed);
}

}  // namespace
}  // namespace digmap::fuse
