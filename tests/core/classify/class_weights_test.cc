// Eq. (1) selection and the Levenberg-Marquardt class-weight fit on constructed trees.
#include "core/classify/class_weights.h"

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace digmap::classify {
namespace {

// Root with two leaf children.
ScoredTree Split(ObjectClass root, float root_conf, ObjectClass child, float child_conf,
                 bool truth_is_children) {
  ScoredTree t;
  t.children = {{1, 2}, {}, {}};
  t.object_class = {root, child, child};
  t.confidence = {root_conf, child_conf, child_conf};
  t.truth = truth_is_children ? std::vector<int>{1, 2} : std::vector<int>{0};
  return t;
}

TEST(ClassWeightsTest, SelectCutFollowsEquationOne) {
  // Root 0.5; child 1 = 0.9; child 2 has children 0.2, 0.4 (mean 0.3) but itself 0.7.
  ScoredTree t;
  t.children = {{1, 2}, {}, {3, 4}, {}, {}};
  t.object_class.assign(5, ObjectClass::kBackhoe);
  t.confidence = {0.5f, 0.9f, 0.7f, 0.2f, 0.4f};
  ASSERT_TRUE(t.Validate().ok());
  EXPECT_THAT(SelectCut(t, UnitClassWeights()), ::testing::ElementsAre(1, 2));
  t.confidence[0] = 0.81f;  // beats the children's mean (0.9 + 0.7) / 2 = 0.8
  EXPECT_THAT(SelectCut(t, UnitClassWeights()), ::testing::ElementsAre(0));
  t.confidence[0] = 0.8f;  // tie: the parent wins
  EXPECT_THAT(SelectCut(t, UnitClassWeights()), ::testing::ElementsAre(0));
  ClassWeights w = UnitClassWeights();
  w[ToIndex(ObjectClass::kBackhoe)] = 2.0;  // scaling every class changes nothing
  EXPECT_THAT(SelectCut(t, w), ::testing::ElementsAre(0));
}

TEST(ClassWeightsTest, ValidateRejectsBadTrees) {
  ScoredTree t = Split(ObjectClass::kNoise, 0.5f, ObjectClass::kBackhoe, 0.5f, true);
  t.truth = {0, 1};  // nested
  EXPECT_FALSE(t.Validate().ok());
  t.truth = {1};  // leaf 2 uncovered
  EXPECT_FALSE(t.Validate().ok());
  t.truth = {};
  t.children[0] = {1, 1};
  EXPECT_FALSE(t.Validate().ok());
}

TEST(ClassWeightsTest, SoftResidualApproachesExactSelection) {
  const ScoredTree wrong = Split(ObjectClass::kNoise, 0.6f, ObjectClass::kDumpTruck, 0.5f, true);
  EXPECT_GT(SoftSelectionResidual(wrong, UnitClassWeights(), 0.01), 0.99);
  const ScoredTree right = Split(ObjectClass::kNoise, 0.4f, ObjectClass::kDumpTruck, 0.5f, true);
  EXPECT_LT(SoftSelectionResidual(right, UnitClassWeights(), 0.01), 0.01);
  EXPECT_NEAR(SoftSelectionResidual(right, UnitClassWeights(), 1e3), 0.5, 0.01);
}

TEST(ClassWeightsTest, FitImprovesAConstructedCase) {
  // The classifier over-trusts "noise" for merged pairs of dump trucks: the right answer is
  // the split, but unit weights keep the noise parent. Backhoe trees must stay unsplit.
  std::vector<ScoredTree> trees;
  for (int i = 0; i < 6; ++i) {
    trees.push_back(Split(ObjectClass::kNoise, 0.55f + 0.02f * i, ObjectClass::kDumpTruck,
                          0.5f, true));
    trees.push_back(Split(ObjectClass::kBackhoe, 0.7f + 0.03f * i, ObjectClass::kNoise, 0.6f,
                          false));
  }
  EXPECT_DOUBLE_EQ(SelectionAccuracy(trees, UnitClassWeights()), 0.5);
  absl::StatusOr<ClassWeightFit> fit = FitClassWeights(trees);
  ASSERT_TRUE(fit.ok()) << fit.status();
  EXPECT_DOUBLE_EQ(fit->accuracy_unit, 0.5);
  EXPECT_DOUBLE_EQ(fit->accuracy_fitted, 1.0);
  EXPECT_DOUBLE_EQ(SelectionAccuracy(trees, fit->weights), 1.0);
  EXPECT_GT(fit->weights[ToIndex(ObjectClass::kDumpTruck)],
            fit->weights[ToIndex(ObjectClass::kNoise)]);
  EXPECT_GT(fit->function_evaluations, 0);
}

TEST(ClassWeightsTest, FitKeepsUnitWeightsWhenNothingImproves) {
  std::vector<ScoredTree> trees = {
      Split(ObjectClass::kNoise, 0.3f, ObjectClass::kDumpTruck, 0.5f, true)};
  absl::StatusOr<ClassWeightFit> fit = FitClassWeights(trees);
  ASSERT_TRUE(fit.ok());
  EXPECT_DOUBLE_EQ(fit->accuracy_fitted, 1.0);
  EXPECT_EQ(fit->weights, UnitClassWeights());
  ClassWeightFitParams bad;
  bad.temperatures = {};
  EXPECT_FALSE(FitClassWeights(trees, bad).ok());
}

}  // namespace
}  // namespace digmap::classify
