// Isotonic confidence calibration and the expected calibration error.
#include "core/classify/calibration.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"

namespace digmap::classify {

absl::StatusOr<Calibration> Calibration::Fit(std::span<const float> scores,
                                             std::span<const std::uint8_t> correct, int max_knots,
                                             int min_samples) {
  if (scores.size() != correct.size()) {
    return absl::InvalidArgumentError("calibration: scores and outcomes differ in count");
  }
  if (max_knots < 2) return absl::InvalidArgumentError("calibration: max_knots must be >= 2");
  for (float s : scores) {
    if (!(s >= 0.0f && s <= 1.0f)) {
      return absl::InvalidArgumentError(absl::StrCat("calibration: score ", s, " not in [0, 1]"));
    }
  }
  if (static_cast<int>(scores.size()) < min_samples) return Calibration();
  std::vector<std::size_t> order(scores.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return scores[a] < scores[b];
  });
  // Pool adjacent violators: blocks of (sum x, sum y, count) with non-decreasing means.
  struct Block {
    double sx = 0, sy = 0, n = 0;
    [[nodiscard]] double mean() const { return sy / n; }
  };
  std::vector<Block> blocks;
  for (std::size_t k = 0; k < order.size();) {
    // Equal scores form one block before any pooling (their order is arbitrary).
    Block b;
    const float x = scores[order[k]];
    for (; k < order.size() && scores[order[k]] == x; ++k) {
      b.sx += x;
      b.sy += correct[order[k]] ? 1.0 : 0.0;
      b.n += 1.0;
    }
    blocks.push_back(b);
    while (blocks.size() >= 2 && blocks[blocks.size() - 2].mean() >= blocks.back().mean()) {
      Block last = blocks.back();
      blocks.pop_back();
      blocks.back().sx += last.sx;
      blocks.back().sy += last.sy;
      blocks.back().n += last.n;
    }
  }
  // Merge neighbouring blocks (smallest first) until at most max_knots remain; merging two
  // monotone blocks keeps the sequence monotone.
  while (static_cast<int>(blocks.size()) > max_knots) {
    std::size_t best = 0;
    for (std::size_t k = 1; k + 1 < blocks.size(); ++k) {
      if (blocks[k].n + blocks[k + 1].n < blocks[best].n + blocks[best + 1].n) best = k;
    }
    blocks[best].sx += blocks[best + 1].sx;
    blocks[best].sy += blocks[best + 1].sy;
    blocks[best].n += blocks[best + 1].n;
    blocks.erase(blocks.begin() + static_cast<std::ptrdiff_t>(best) + 1);
  }
  std::vector<Knot> knots;
  for (const Block& b : blocks) {
    knots.push_back({static_cast<float>(b.sx / b.n), static_cast<float>(b.mean())});
  }
  return Calibration(std::move(knots));
}

float Calibration::Apply(float score) const {
  if (knots_.empty()) return score;
  if (score <= knots_.front().x) return knots_.front().y;
  if (score >= knots_.back().x) return knots_.back().y;
  const auto it = std::upper_bound(knots_.begin(), knots_.end(), score,
                                   [](float s, const Knot& k) { return s < k.x; });
  const Knot& b = *it;
  const Knot& a = *(it - 1);
  const float t = (score - a.x) / (b.x - a.x);
  return a.y + t * (b.y - a.y);
}

std::string Calibration::ToString() const {
  std::string out;
  for (const Knot& k : knots_) {
    if (!out.empty()) out += " ";
    absl::StrAppend(&out, absl::StrFormat("%.6g:%.6g", k.x, k.y));
  }
  return out;
}

absl::StatusOr<Calibration> Calibration::Parse(const std::string& text) {
  std::vector<Knot> knots;
  for (absl::string_view part : absl::StrSplit(text, ' ', absl::SkipEmpty())) {
    const std::vector<absl::string_view> xy = absl::StrSplit(part, ':');
    Knot k;
    if (xy.size() != 2 || !absl::SimpleAtof(xy[0], &k.x) || !absl::SimpleAtof(xy[1], &k.y) ||
        !(k.x >= 0.0f && k.x <= 1.0f && k.y >= 0.0f && k.y <= 1.0f)) {
      return absl::InvalidArgumentError(absl::StrCat("bad calibration knot '", part, "'"));
    }
    if (!knots.empty() && (k.x <= knots.back().x || k.y < knots.back().y)) {
      return absl::InvalidArgumentError("calibration knots are not increasing");
    }
    knots.push_back(k);
  }
  return Calibration(std::move(knots));
}

double ExpectedCalibrationError(std::span<const float> scores, std::span<const std::uint8_t> correct,
                                int bins) {
  if (scores.empty() || scores.size() != correct.size() || bins < 1) return std::nan("");
  std::vector<double> sum_s(bins, 0.0), sum_c(bins, 0.0), n(bins, 0.0);
  for (std::size_t i = 0; i < scores.size(); ++i) {
    const int b = std::clamp(static_cast<int>(scores[i] * bins), 0, bins - 1);
    sum_s[b] += scores[i];
    sum_c[b] += correct[i] ? 1.0 : 0.0;
    n[b] += 1.0;
  }
  double ece = 0.0;
  for (int b = 0; b < bins; ++b) {
    if (n[b] > 0) ece += n[b] / scores.size() * std::abs(sum_s[b] / n[b] - sum_c[b] / n[b]);
  }
  return ece;
}

}  // namespace digmap::classify
