// A single-band float raster with NaN for missing data; a value type.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "core/grid/site_grid.h"

namespace digmap {

inline constexpr float kMissing = std::numeric_limits<float>::quiet_NaN();

[[nodiscard]] inline bool IsMissing(float v) { return std::isnan(v); }

// rows x cols floats, row-major, row 0 = north. Copying copies the data.
class Layer {
 public:
  Layer() = default;
  Layer(int rows, int cols, float fill = kMissing)
      : rows_(rows), cols_(cols), data_(static_cast<std::size_t>(rows) * cols, fill) {}

  [[nodiscard]] int rows() const { return rows_; }
  [[nodiscard]] int cols() const { return cols_; }
  [[nodiscard]] std::int64_t size() const { return static_cast<std::int64_t>(data_.size()); }
  [[nodiscard]] bool empty() const { return data_.empty(); }

  // Unchecked access; the cell must be inside.
  [[nodiscard]] float& at(int row, int col) {
    return data_[static_cast<std::size_t>(row) * cols_ + col];
  }
  [[nodiscard]] float at(int row, int col) const {
    return data_[static_cast<std::size_t>(row) * cols_ + col];
  }
  [[nodiscard]] float& at(CellIndex c) { return at(c.row, c.col); }
  [[nodiscard]] float at(CellIndex c) const { return at(c.row, c.col); }

  // Checked access: `fallback` when the cell is outside.
  [[nodiscard]] float ValueOr(CellIndex c, float fallback) const {
    if (c.row < 0 || c.row >= rows_ || c.col < 0 || c.col >= cols_) return fallback;
    return at(c);
  }

  [[nodiscard]] float* data() { return data_.data(); }
  [[nodiscard]] const float* data() const { return data_.data(); }
  [[nodiscard]] float* row_ptr(int row) { return data_.data() + static_cast<std::size_t>(row) * cols_; }
  [[nodiscard]] const float* row_ptr(int row) const {
    return data_.data() + static_cast<std::size_t>(row) * cols_;
  }
  [[nodiscard]] std::vector<float>& values() { return data_; }
  [[nodiscard]] const std::vector<float>& values() const { return data_; }

  void Fill(float v);
  // Resizes to rows x cols and sets every cell to `fill`, reusing the allocation when it is
  // large enough (so no fresh page faults on reuse).
  void Reset(int rows, int cols, float fill = kMissing);

  // Number of cells that are not NaN.
  [[nodiscard]] std::int64_t CountValid() const;

  struct Stats {
    std::int64_t valid = 0;
    float min = kMissing;
    float max = kMissing;
    double mean = std::numeric_limits<double>::quiet_NaN();
  };
  // Statistics over the non-NaN cells; NaN min/max/mean when there are none.
  [[nodiscard]] Stats ComputeStats() const;

  friend bool operator==(const Layer& a, const Layer& b);

 private:
  int rows_ = 0;
  int cols_ = 0;
  std::vector<float> data_;
};

}  // namespace digmap
