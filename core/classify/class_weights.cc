// Eq. (1) subcluster selection and the Levenberg-Marquardt class-weight fit.
#include "core/classify/class_weights.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "Eigen/Core"
#include "absl/strings/str_cat.h"
#include "unsupported/Eigen/NonLinearOptimization"
#include "unsupported/Eigen/NumericalDiff"

namespace digmap::classify {
namespace {

double Score(const ScoredTree& t, int node, const ClassWeights& w) {
  return w[ToIndex(t.object_class[node])] * static_cast<double>(t.confidence[node]);
}

// Exact eq. (1): returns s~(node), fills keep[node].
double Tilde(const ScoredTree& t, int node, const ClassWeights& w, std::vector<char>& keep) {
  const double s = Score(t, node, w);
  const auto& ch = t.children[node];
  if (ch.empty()) {
    keep[node] = 1;
    return s;
  }
  double sum = 0;
  for (int c : ch) sum += Tilde(t, c, w, keep);
  const double mean = sum / ch.size();
  keep[node] = s >= mean;
  return std::max(s, mean);
}

void Collect(const ScoredTree& t, int node, const std::vector<char>& keep,
             std::vector<int>& out) {
  if (keep[node]) {
    out.push_back(node);
    return;
  }
  for (int c : t.children[node]) Collect(t, c, keep, out);
}

// True when every node of the selected cut below `node` is classified noise.
bool AllSelectedNoise(const ScoredTree& t, int node, const std::vector<char>& keep) {
  if (keep[node]) return t.object_class[node] == ObjectClass::kNoise;
  for (int c : t.children[node]) {
    if (!AllSelectedNoise(t, c, keep)) return false;
  }
  return true;
}

void CollapseNoise(const ScoredTree& t, int node, std::vector<char>& keep) {
  if (keep[node]) return;
  if (t.object_class[node] == ObjectClass::kNoise && AllSelectedNoise(t, node, keep)) {
    keep[node] = 1;
    return;
  }
  for (int c : t.children[node]) CollapseNoise(t, c, keep);
}

double Sigmoid(double x) { return 1.0 / (1.0 + std::exp(-x)); }

// Soft scores bottom-up; fills p_keep.
double SoftTilde(const ScoredTree& t, int node, const ClassWeights& w, double tau,
                 std::vector<double>& p_keep) {
  const double s = Score(t, node, w);
  const auto& ch = t.children[node];
  if (ch.empty()) {
    p_keep[node] = 1.0;
    return s;
  }
  double sum = 0;
  for (int c : ch) sum += SoftTilde(t, c, w, tau, p_keep);
  const double m = sum / ch.size();
  const double p = Sigmoid((s - m) / tau);
  p_keep[node] = p;
  return p * s + (1.0 - p) * m;
}

double ProbTruth(const ScoredTree& t, int node, const std::vector<char>& is_truth,
                 const std::vector<double>& p_keep) {
  if (is_truth[node]) return p_keep[node];
  const auto& ch = t.children[node];
  if (ch.empty()) return 0.0;
  double p = 1.0 - p_keep[node];
  for (int c : ch) {
    if (p == 0.0) break;
    p *= ProbTruth(t, c, is_truth, p_keep);
  }
  return p;
}

ClassWeights FromTheta(const Eigen::VectorXd& theta, double lo, double hi) {
  ClassWeights w;
  double mean_log = theta.mean();
  for (int k = 0; k < kNumObjectClasses; ++k) {
    w[k] = std::clamp(std::exp(theta[k] - mean_log), lo, hi);
  }
  return w;
}

struct SurrogateFunctor {
  using Scalar = double;
  using InputType = Eigen::VectorXd;
  using ValueType = Eigen::VectorXd;
  using JacobianType = Eigen::MatrixXd;
  enum { InputsAtCompileTime = Eigen::Dynamic, ValuesAtCompileTime = Eigen::Dynamic };

  std::span<const ScoredTree> trees;  // only trees with a truth
  double tau = 0.1;
  double sqrt_reg = 0.1;
  double lo = 0.05, hi = 20.0;

  int inputs() const { return kNumObjectClasses; }
  int values() const { return static_cast<int>(trees.size()) + kNumObjectClasses; }

  int operator()(const Eigen::VectorXd& theta, Eigen::VectorXd& fvec) const {
    ClassWeights w;
    for (int k = 0; k < kNumObjectClasses; ++k) w[k] = std::clamp(std::exp(theta[k]), lo, hi);
    for (std::size_t i = 0; i < trees.size(); ++i) {
      fvec[static_cast<Eigen::Index>(i)] = SoftSelectionResidual(trees[i], w, tau);
    }
    for (int k = 0; k < kNumObjectClasses; ++k) {
      fvec[static_cast<Eigen::Index>(trees.size()) + k] = sqrt_reg * theta[k];
    }
    return 0;
  }
};

}  // namespace

absl::Status ScoredTree::Validate() const {
  const int n = size();
  if (n == 0) return absl::InvalidArgumentError("ScoredTree has no nodes");
  if (static_cast<int>(object_class.size()) != n || static_cast<int>(confidence.size()) != n) {
    return absl::InvalidArgumentError("ScoredTree arrays differ in size");
  }
  std::vector<int> parent_count(n, 0);
  for (int i = 0; i < n; ++i) {
    for (int c : children[i]) {
      if (c <= 0 || c >= n) return absl::InvalidArgumentError(absl::StrCat("bad child id ", c));
      ++parent_count[c];
    }
  }
  for (int i = 1; i < n; ++i) {
    if (parent_count[i] != 1) {
      return absl::InvalidArgumentError(absl::StrCat("node ", i, " has ", parent_count[i],
                                                     " parents"));
    }
  }
  if (!truth.empty()) {
    std::vector<char> is_truth(n, 0);
    for (int t : truth) {
      if (t < 0 || t >= n) return absl::InvalidArgumentError("truth node out of range");
      is_truth[t] = 1;
    }
    // Every root-to-leaf path must hold exactly one truth node.
    std::vector<std::pair<int, int>> stack = {{0, 0}};
    while (!stack.empty()) {
      auto [node, seen] = stack.back();
      stack.pop_back();
      seen += is_truth[node];
      if (seen > 1) return absl::InvalidArgumentError("truth nodes are nested");
      if (children[node].empty() && seen != 1) {
        return absl::InvalidArgumentError("truth does not cover every leaf");
      }
      for (int c : children[node]) stack.push_back({c, seen});
    }
  }
  return absl::OkStatus();
}

std::vector<int> SelectCut(const ScoredTree& tree, const ClassWeights& weights,
                           bool collapse_noise) {
  std::vector<char> keep(tree.size(), 0);
  Tilde(tree, 0, weights, keep);
  if (collapse_noise) CollapseNoise(tree, 0, keep);
  std::vector<int> out;
  Collect(tree, 0, keep, out);
  return out;
}

double SelectionAccuracy(std::span<const ScoredTree> trees, const ClassWeights& weights,
                         bool collapse_noise) {
  int n = 0, correct = 0;
  for (const ScoredTree& t : trees) {
    if (t.truth.empty()) continue;
    ++n;
    std::vector<int> cut = SelectCut(t, weights, collapse_noise);
    std::vector<int> truth = t.truth;
    std::sort(cut.begin(), cut.end());
    std::sort(truth.begin(), truth.end());
    correct += cut == truth;
  }
  return n == 0 ? std::numeric_limits<double>::quiet_NaN() : static_cast<double>(correct) / n;
}

double SoftSelectionResidual(const ScoredTree& tree, const ClassWeights& weights,
                             double temperature) {
  std::vector<double> p_keep(tree.size(), 1.0);
  SoftTilde(tree, 0, weights, temperature, p_keep);
  std::vector<char> is_truth(tree.size(), 0);
  for (int t : tree.truth) is_truth[t] = 1;
  return 1.0 - ProbTruth(tree, 0, is_truth, p_keep);
}

absl::Status ClassWeightFitParams::Validate() const {
  if (temperatures.empty()) return absl::InvalidArgumentError("no temperatures");
  for (double t : temperatures) {
    if (!(t > 0)) return absl::InvalidArgumentError("temperatures must be > 0");
  }
  if (!(regularization >= 0)) return absl::InvalidArgumentError("regularization must be >= 0");
  if (max_function_evaluations < 10) {
    return absl::InvalidArgumentError("max_function_evaluations must be >= 10");
  }
  if (!(min_weight > 0 && min_weight < 1 && max_weight > 1)) {
    return absl::InvalidArgumentError("need 0 < min_weight < 1 < max_weight");
  }
  return absl::OkStatus();
}

absl::StatusOr<ClassWeightFit> FitClassWeights(std::span<const ScoredTree> trees,
                                               const ClassWeightFitParams& params,
                                               const CancelToken& cancel) {
  if (absl::Status st = params.Validate(); !st.ok()) return st;
  std::vector<ScoredTree> labelled;
  for (const ScoredTree& t : trees) {
    if (absl::Status st = t.Validate(); !st.ok()) return st;
    if (!t.truth.empty() && !t.children[0].empty()) labelled.push_back(t);
  }
  ClassWeightFit fit;
  fit.accuracy_unit = SelectionAccuracy(trees, UnitClassWeights(), params.collapse_noise);
  fit.accuracy_fitted = fit.accuracy_unit;
  if (labelled.empty()) return fit;

  Eigen::VectorXd theta = Eigen::VectorXd::Zero(kNumObjectClasses);
  SurrogateFunctor f;
  f.trees = labelled;
  f.sqrt_reg = std::sqrt(params.regularization);
  f.lo = params.min_weight;
  f.hi = params.max_weight;
  for (double tau : params.temperatures) {
    if (absl::Status st = cancel.Check(); !st.ok()) return st;
    f.tau = tau;
    Eigen::NumericalDiff<SurrogateFunctor> nd(f, 1e-4);
    Eigen::LevenbergMarquardt<Eigen::NumericalDiff<SurrogateFunctor>, double> lm(nd);
    lm.parameters.maxfev = params.max_function_evaluations;
    lm.minimize(theta);
    for (int k = 0; k < kNumObjectClasses; ++k) {
      theta[k] = std::clamp(theta[k], std::log(params.min_weight), std::log(params.max_weight));
    }
    fit.function_evaluations += static_cast<int>(lm.nfev);
  }
  const ClassWeights w = FromTheta(theta, params.min_weight, params.max_weight);
  const double acc = SelectionAccuracy(trees, w, params.collapse_noise);
  if (acc > fit.accuracy_unit) {
    fit.weights = w;
    fit.accuracy_fitted = acc;
  }
  return fit;
}

}  // namespace digmap::classify
