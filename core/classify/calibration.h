// Confidence calibration: a monotone map from the forest's vote share to the observed share
// of correct detections (isotonic regression), fitted on flights the forest was not trained
// on, and the expected calibration error that measures it.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace digmap::classify {

// Piecewise-linear, non-decreasing map [0, 1] -> [0, 1] through its knots (x ascending).
// Empty = identity.
class Calibration {
 public:
  struct Knot {
    float x = 0.0f;
    float y = 0.0f;
  };

  Calibration() = default;

  // Isotonic (pool-adjacent-violators) fit of correct (0 or 1) on score, summarised in at most
  // `max_knots` knots at the pooled blocks' mean scores; the map is flat beyond the end
  // knots. With fewer than `min_samples` samples the identity is returned (too little
  // evidence). INVALID_ARGUMENT for mismatched sizes or scores outside [0, 1].
  [[nodiscard]] static absl::StatusOr<Calibration> Fit(std::span<const float> scores,
                                                       std::span<const std::uint8_t> correct,
                                                       int max_knots = 20,
                                                       int min_samples = 50);

  [[nodiscard]] float Apply(float score) const;
  [[nodiscard]] bool identity() const { return knots_.empty(); }
  [[nodiscard]] const std::vector<Knot>& knots() const { return knots_; }

  // "x:y x:y ..." (empty for the identity); Parse refuses non-monotone or out-of-range knots
  // with INVALID_ARGUMENT.
  [[nodiscard]] std::string ToString() const;
  [[nodiscard]] static absl::StatusOr<Calibration> Parse(const std::string& text);

 private:
  explicit Calibration(std::vector<Knot> knots) : knots_(std::move(knots)) {}
  std::vector<Knot> knots_;
};

// Expected calibration error: sum over `bins` equal-width score bins of
// (bin share of samples) * |mean score - share correct|. NaN without samples.
[[nodiscard]] double ExpectedCalibrationError(std::span<const float> scores,
                                              std::span<const std::uint8_t> correct, int bins = 10);

}  // namespace digmap::classify
