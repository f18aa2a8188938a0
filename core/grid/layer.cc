// Layer operations.
#include "core/grid/layer.h"

#include <algorithm>
#include <cstring>

namespace digmap {

void Layer::Fill(float v) { std::fill(data_.begin(), data_.end(), v); }

void Layer::Reset(int rows, int cols, float fill) {
  rows_ = rows;
  cols_ = cols;
  data_.assign(static_cast<std::size_t>(rows) * cols, fill);
}

std::int64_t Layer::CountValid() const {
  std::int64_t n = 0;
  for (float v : data_) n += !std::isnan(v);
  return n;
}

Layer::Stats Layer::ComputeStats() const {
  Stats s;
  double sum = 0.0;
  float lo = std::numeric_limits<float>::infinity();
  float hi = -std::numeric_limits<float>::infinity();
  for (float v : data_) {
    if (std::isnan(v)) continue;
    ++s.valid;
    sum += v;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  if (s.valid > 0) {
    s.min = lo;
    s.max = hi;
    s.mean = sum / static_cast<double>(s.valid);
  }
  return s;
}

bool operator==(const Layer& a, const Layer& b) {
  if (a.rows_ != b.rows_ || a.cols_ != b.cols_) return false;
  // Bitwise: NaN == NaN for the purpose of comparing rasters.
  return std::memcmp(a.data_.data(), b.data_.data(), a.data_.size() * sizeof(float)) == 0;
}

}  // namespace digmap
