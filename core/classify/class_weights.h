// Competing-subcluster selection with class weights (eq. 1) and the Levenberg-Marquardt fit
// of the weight vector on validation trees (paper III-C).
#pragma once

#include <array>
#include <span>
#include <vector>

#include "absl/status/statusor.h"
#include "core/common/cancel.h"
#include "core/common/object_class.h"

namespace digmap::classify {

// Index ToIndex(ObjectClass). Same type as segment::ClassWeights.
using ClassWeights = std::array<double, kNumObjectClasses>;

[[nodiscard]] inline ClassWeights UnitClassWeights() {
  ClassWeights w;
  w.fill(1.0);
  return w;
}

// A competing-subcluster tree reduced to what selection needs. Node 0 is the root; every
// other node appears in exactly one children list; children are disjoint parts of their
// parent.
struct ScoredTree {
  std::vector<std::vector<int>> children;  // per node
  std::vector<ObjectClass> object_class;   // classifier's class per node
  std::vector<float> confidence;           // classifier's confidence per node [0, 1]
  std::vector<int> truth;  // the labelled best cut (node ids), empty when unknown

  [[nodiscard]] int size() const { return static_cast<int>(children.size()); }
  // INVALID_ARGUMENT for mismatched sizes, bad child ids, or a truth that is not a cut.
  [[nodiscard]] absl::Status Validate() const;
};

// Eq. (1) bottom-up with s(t) = w[class(t)] * confidence(t):
// s~(t) = max(s(t), mean over children of s~(child)); a parent wins ties. Returns the
// selected cut (node ids, in depth-first order).
// With `collapse_noise` (a digmap extension, not in the paper): afterwards, the highest
// node classified noise whose selected descendants are all classified noise replaces
// them, since cutting noise into noise only fragments it.
[[nodiscard]] std::vector<int> SelectCut(const ScoredTree& tree, const ClassWeights& weights,
                                         bool collapse_noise = false);

// Share of the trees (those with a non-empty truth) whose selected cut equals the truth
// cut as a set; NaN when there are none.
[[nodiscard]] double SelectionAccuracy(std::span<const ScoredTree> trees,
                                       const ClassWeights& weights, bool collapse_noise = false);

// The smooth surrogate of 1 - accuracy that LM minimises, for one tree: selection is made
// soft by choosing "keep t" with probability p_t = sigmoid((s(t) - m(t)) / temperature),
// m(t) = mean of the children's soft scores, soft score s~(t) = p_t s(t) + (1 - p_t) m(t);
// the residual is 1 - P(selection == truth), P computed top-down (keep a truth node,
// descend through the others). Leaves keep themselves with probability 1.
[[nodiscard]] double SoftSelectionResidual(const ScoredTree& tree, const ClassWeights& weights,
                                           double temperature);

struct ClassWeightFitParams {
  std::vector<double> temperatures = {0.1, 0.03, 0.01};  // annealing schedule
  double regularization = 0.01;  // residual sqrt(reg) * log(w_k): pulls toward w = 1
  int max_function_evaluations = 400;  // per temperature
  double min_weight = 0.05;      // weights are clamped into [min, max]
  double max_weight = 20.0;
  bool collapse_noise = false;   // the exact accuracy that picks fitted vs unit weights
                                 // uses SelectCut(..., collapse_noise)

  [[nodiscard]] absl::Status Validate() const;
};

struct ClassWeightFit {
  ClassWeights weights = UnitClassWeights();
  double accuracy_unit = 0.0;    // SelectionAccuracy with unit weights
  double accuracy_fitted = 0.0;  // with `weights`
  int function_evaluations = 0;
};

// Fits w = exp(theta) by Levenberg-Marquardt (Eigen unsupported, numerical Jacobian) on
// the surrogate residuals of the trees with a truth, then keeps whichever of the fitted
// and the unit weights has the higher exact accuracy (the unit weights win ties).
// Weights are normalised to geometric mean 1 (selection is scale-invariant).
// INVALID_ARGUMENT for bad params or trees.
[[nodiscard]] absl::StatusOr<ClassWeightFit> FitClassWeights(
    std::span<const ScoredTree> trees, const ClassWeightFitParams& params = {},
    const CancelToken& cancel = {});

}  // namespace digmap::classify
