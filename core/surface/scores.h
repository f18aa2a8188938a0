// Scores of surface classes against labels: a confusion count over labelled cells.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "absl/status/status.h"

namespace digmap::surface {

// Counts (label, prediction) over the cells whose label is a class index (< num_classes);
// other labels (kUndefined, for one) are unlabelled and skipped. A prediction that is not a
// class index (kUndefined) counts as wrong for its cell's class. Folds of an evaluation add
// up in one confusion.
class SurfaceConfusion {
 public:
  explicit SurfaceConfusion(int num_classes)
      : num_classes_(num_classes),
        counts_(static_cast<std::size_t>(num_classes) * (num_classes + 1)) {}

  // INVALID_ARGUMENT when the sizes differ.
  [[nodiscard]] absl::Status Add(std::span<const std::uint8_t> predicted,
                                 std::span<const std::uint8_t> labels);

  [[nodiscard]] int num_classes() const { return num_classes_; }
  [[nodiscard]] std::int64_t cells() const { return cells_; }  // labelled cells counted
  [[nodiscard]] std::int64_t label_cells(int c) const;         // labelled as class c
  [[nodiscard]] double accuracy() const;                       // NaN when no cells
  // |label c and predicted c| / |label c or predicted c|; NaN when both are empty.
  [[nodiscard]] double iou(int c) const;
  // Mean of iou(c) over the classes it is defined for (labelled or predicted); NaN if none.
  [[nodiscard]] double mean_iou() const;

 private:
  // counts_[label * (num_classes + 1) + prediction]; prediction num_classes: not a class.
  [[nodiscard]] std::int64_t at(int label, int prediction) const {
    return counts_[static_cast<std::size_t>(label) * (num_classes_ + 1) + prediction];
  }
  int num_classes_;
  std::vector<std::int64_t> counts_;
  std::int64_t cells_ = 0;
};

}  // namespace digmap::surface
