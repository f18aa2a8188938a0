// Exact Euclidean distance transform (Felzenszwalb-Huttenlocher) on binary masks.
#pragma once

#include <cstdint>
#include <vector>

namespace digmap::fuse {

// Squared Euclidean distance, in cells^2, from every cell centre of a rows x cols mask
// (row-major, non-zero = seed) to the nearest seed cell centre. Exact (separable lower
// envelope of parabolas, Felzenszwalb & Huttenlocher 2012) at any width; no OpenCV.
// Cells with no seed anywhere get kNoSeed. `out` is resized (its allocation reused).
// Values are exact integers below 2^24 (distances < 4096 cells) and rounded to float above.
inline constexpr float kNoSeed = 1e30f;

class EdtWorkspace {
 public:
  // Computes into `out`; reuses this workspace's buffers across calls.
  void SquaredEdt(const std::uint8_t* mask, int rows, int cols, std::vector<float>& out);

 private:
  std::vector<std::int32_t> col_dist_;  // per-column vertical distance (cells)
  std::vector<double> f_;               // one row of input values
  std::vector<std::int32_t> v_;
  std::vector<double> z_;
};

// Convenience form with a temporary workspace.
[[nodiscard]] std::vector<float> SquaredEdt(const std::uint8_t* mask, int rows, int cols);

}  // namespace digmap::fuse
