// Felzenszwalb-Huttenlocher exact squared Euclidean distance transform.
#include "core/fuse/edt.h"

#include <algorithm>
#include <cstddef>
#include <limits>

namespace digmap::fuse {
namespace {

constexpr std::int32_t kFar = std::numeric_limits<std::int32_t>::max() / 4;
constexpr double kInfD = 1e300;

// Lower envelope of parabolas f[q] + (p - q)^2 over one row; writes d[p].
void Dt1d(const double* f, int n, float* d, std::int32_t* v, double* z) {
  // Skip leading cells with no seed parabola so the envelope starts at a finite one.
  int first = 0;
  while (first < n && f[first] >= kInfD) ++first;
  if (first == n) {
    std::fill(d, d + n, kNoSeed);
    return;
  }
  int k = 0;
  v[0] = first;
  z[0] = -kInfD;
  z[1] = kInfD;
  for (int q = first + 1; q < n; ++q) {
    if (f[q] >= kInfD) continue;
    const double fq = f[q] + static_cast<double>(q) * q;
    double s;
    while (true) {
      const int vk = v[k];
      s = (fq - (f[vk] + static_cast<double>(vk) * vk)) / (2.0 * (q - vk));
      if (s <= z[k] && k > 0) {
        --k;
        continue;
      }
      break;
    }
    if (s <= z[k]) {
      // k == 0 and the new parabola dominates everywhere.
      v[0] = q;
      z[0] = -kInfD;
      z[1] = kInfD;
      continue;
    }
    ++k;
    v[k] = q;
    z[k] = s;
    z[k + 1] = kInfD;
  }
  k = 0;
  for (int p = 0; p < n; ++p) {
    while (z[k + 1] < p) ++k;
    const double dx = p - v[k];
    const double val = dx * dx + f[v[k]];
    d[p] = static_cast<float>(val);
  }
}

}  // namespace

void EdtWorkspace::SquaredEdt(const std::uint8_t* mask, int rows, int cols,
                              std::vector<float>& out) {
  const std::size_t n = static_cast<std::size_t>(rows) * cols;
  out.resize(n);
  col_dist_.assign(static_cast<std::size_t>(cols), kFar);
  // Vertical pass, row-wise sweeps (cache friendly): top-down distance to the last seed
  // above, then bottom-up. Stored squared in `out` (as float, exact for < 4096 cells).
  std::vector<std::int32_t>& g = col_dist_;
  for (int r = 0; r < rows; ++r) {
    const std::uint8_t* m = mask + static_cast<std::size_t>(r) * cols;
    float* o = out.data() + static_cast<std::size_t>(r) * cols;
    for (int c = 0; c < cols; ++c) {
      g[c] = m[c] ? 0 : (g[c] >= kFar ? kFar : g[c] + 1);
      o[c] = static_cast<float>(g[c]);  // temporary: unsquared top-down distance
    }
  }
  std::fill(g.begin(), g.end(), kFar);
  for (int r = rows - 1; r >= 0; --r) {
    const std::uint8_t* m = mask + static_cast<std::size_t>(r) * cols;
    float* o = out.data() + static_cast<std::size_t>(r) * cols;
    for (int c = 0; c < cols; ++c) {
      g[c] = m[c] ? 0 : (g[c] >= kFar ? kFar : g[c] + 1);
      const float best = std::min(o[c], static_cast<float>(g[c]));
      o[c] = best;  // still unsquared
    }
  }
  f_.resize(static_cast<std::size_t>(cols));
  v_.resize(static_cast<std::size_t>(cols) + 1);
  z_.resize(static_cast<std::size_t>(cols) + 2);
  for (int r = 0; r < rows; ++r) {
    float* o = out.data() + static_cast<std::size_t>(r) * cols;
    for (int c = 0; c < cols; ++c) {
      const double dv = o[c];
      f_[c] = dv >= static_cast<double>(kFar) ? kInfD : dv * dv;
    }
    Dt1d(f_.data(), cols, o, v_.data(), z_.data());
  }
}

std::vector<float> SquaredEdt(const std::uint8_t* mask, int rows, int cols) {
  EdtWorkspace ws;
  std::vector<float> out;
  ws.SquaredEdt(mask, rows, cols, out);
  return out;
}

}  // namespace digmap::fuse
