// Random forest: separates synthetic boxes, vote shares, versioned serialization.
#include "core/classify/forest.h"

#include <filesystem>
#include <random>

#include "absl/strings/str_replace.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/classify/test_objects.h"

namespace digmap::classify {
namespace {

struct Samples {
  std::vector<FeatureVector> features;
  std::vector<ObjectClass> labels;
};

// Boxes of three size classes with jittered sizes, each on its own small site.
Samples MakeBoxes(int per_class, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> jitter(-1, 1);
  std::uniform_real_distribution<float> hjit(-0.2f, 0.2f);
  struct Kind {
    ObjectClass c;
    int rows, cols;
    float h;
  };
  const Kind kinds[] = {{ObjectClass::kPersonalVehicle, 7, 16, 1.5f},
                        {ObjectClass::kDumpTruck, 10, 30, 3.0f},
                        {ObjectClass::kConstructionMaterial, 4, 4, 1.0f}};
  Samples s;
  for (int i = 0; i < per_class; ++i) {
    for (const Kind& k : kinds) {
      LayeredRaster dem = testing::FlatSite(40, 40);
      const bool rotate = (i % 2) == 1;
      const int nr = k.rows + jitter(rng), nc = k.cols + jitter(rng);
      const std::vector<CellIndex> cells =
          testing::AddBox(dem, 3, 3, rotate ? nc : nr, rotate ? nr : nc, k.h + hjit(rng));
      const Layer ground(40, 40, 0.0f);
      absl::StatusOr<DemView> view = DemView::Create(dem, ground);
      absl::StatusOr<FeatureVector> f = ComputeObjectFeatures(*view, cells);
      s.features.push_back(*f);
      s.labels.push_back(k.c);
    }
  }
  return s;
}

ForestParams SmallForest() {
  ForestParams p;
  p.num_trees = 15;
  return p;
}

TEST(ForestTest, SeparatesBoxesOfDifferentSizes) {
  const Samples train = MakeBoxes(10, 1);
  const Samples test = MakeBoxes(6, 2);
  absl::StatusOr<ForestClassifier> rf =
      ForestClassifier::Train(train.features, train.labels, SmallForest());
  ASSERT_TRUE(rf.ok()) << rf.status();
  EXPECT_EQ(rf->info().num_trees, 15);
  const std::vector<Prediction> pred = rf->PredictBatch(test.features);
  ASSERT_EQ(pred.size(), test.labels.size());
  int correct = 0;
  for (std::size_t i = 0; i < pred.size(); ++i) {
    correct += pred[i].object_class == test.labels[i];
    float sum = 0;
    for (float p : pred[i].probabilities) sum += p;
    EXPECT_NEAR(sum, 1.0f, 1e-5);
    EXPECT_FLOAT_EQ(pred[i].confidence, pred[i].probabilities[ToIndex(pred[i].object_class)]);
    EXPECT_GT(pred[i].confidence, 0.34f);
    // Classes never trained get no votes.
    EXPECT_EQ(pred[i].probabilities[ToIndex(ObjectClass::kBackhoe)], 0.0f);
  }
  EXPECT_EQ(correct, static_cast<int>(pred.size()));
  // Confidence is a share of 15 trees.
  const float votes = pred[0].confidence * 15.0f;
  EXPECT_NEAR(votes, std::round(votes), 1e-4);
}

TEST(ForestTest, TrainingIsDeterministicForASeed) {
  const Samples train = MakeBoxes(5, 3);
  absl::StatusOr<ForestClassifier> a =
      ForestClassifier::Train(train.features, train.labels, SmallForest());
  absl::StatusOr<ForestClassifier> b =
      ForestClassifier::Train(train.features, train.labels, SmallForest());
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(*a->ToBytes(), *b->ToBytes());
}

TEST(ForestTest, BytesAndFileRoundTrip) {
  const Samples train = MakeBoxes(6, 4);
  const Samples test = MakeBoxes(3, 5);
  absl::StatusOr<ForestClassifier> rf =
      ForestClassifier::Train(train.features, train.labels, SmallForest());
  ASSERT_TRUE(rf.ok());
  absl::StatusOr<std::string> bytes = rf->ToBytes();
  ASSERT_TRUE(bytes.ok());
  absl::StatusOr<ModelInfo> info = ForestClassifier::ReadInfo(*bytes);
  ASSERT_TRUE(info.ok());
  EXPECT_EQ(info->feature_version, kFeatureVersion);
  EXPECT_EQ(info->num_features, kNumFeatures);
  ASSERT_EQ(info->classes.size(), 8u);
  EXPECT_EQ(info->classes[7], "part");
  EXPECT_EQ(info->classes[2], "dump_truck");
  EXPECT_EQ(info->num_training_samples, 18);
  absl::StatusOr<ForestClassifier> back = ForestClassifier::FromBytes(*bytes);
  ASSERT_TRUE(back.ok()) << back.status();
  const std::string path =
      (std::filesystem::path(::testing::TempDir()) / "forest_test.model").string();
  ASSERT_TRUE(rf->SaveFile(path).ok());
  absl::StatusOr<ForestClassifier> from_file = ForestClassifier::LoadFile(path);
  ASSERT_TRUE(from_file.ok()) << from_file.status();
  for (const FeatureVector& f : test.features) {
    const Prediction p = rf->Predict(f);
    EXPECT_EQ(back->Predict(f).probabilities, p.probabilities);
    EXPECT_EQ(from_file->Predict(f).probabilities, p.probabilities);
  }
  EXPECT_EQ(ForestClassifier::LoadFile(path + ".missing").status().code(),
            absl::StatusCode::kNotFound);
}

TEST(ForestTest, RefusesMismatchedOrCorruptModels) {
  const Samples train = MakeBoxes(4, 6);
  absl::StatusOr<ForestClassifier> rf =
      ForestClassifier::Train(train.features, train.labels, SmallForest());
  ASSERT_TRUE(rf.ok());
  const std::string bytes = *rf->ToBytes();

  const std::string other_version = absl::StrReplaceAll(
      bytes, {{absl::StrCat("feature_version: ", kFeatureVersion), "feature_version: 999"}});
  absl::Status st = ForestClassifier::FromBytes(other_version).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(std::string(st.message()), ::testing::HasSubstr("feature version 999"));

  const std::string other_classes = absl::StrReplaceAll(bytes, {{",noise", ",rock"}});
  st = ForestClassifier::FromBytes(other_classes).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(std::string(st.message()), ::testing::HasSubstr("rock"));

  const std::string other_count =
      absl::StrReplaceAll(bytes, {{absl::StrCat("num_features: ", kNumFeatures), "num_features: 79"}});
  EXPECT_EQ(ForestClassifier::FromBytes(other_count).status().code(),
            absl::StatusCode::kFailedPrecondition);

  EXPECT_EQ(ForestClassifier::FromBytes(bytes.substr(0, bytes.size() / 2)).status().code(),
            absl::StatusCode::kDataLoss);
  EXPECT_EQ(ForestClassifier::FromBytes("hello").status().code(), absl::StatusCode::kDataLoss);
  std::string garbled = bytes;
  const std::size_t payload = garbled.find("\n\n") + 2;
  for (std::size_t i = payload; i < payload + 40 && i < garbled.size(); ++i) garbled[i] = '#';
  EXPECT_FALSE(ForestClassifier::FromBytes(garbled).ok());
  // One digit of a split threshold changed in the middle of the payload: OpenCV still parses
  // it, the checksum does not match.
  std::string one_digit = bytes;
  const std::size_t mid = payload + (bytes.size() - payload) / 2;
  const std::size_t digit = one_digit.find_first_of("123456789", mid);
  ASSERT_NE(digit, std::string::npos);
  one_digit[digit] = one_digit[digit] == '9' ? '8' : static_cast<char>(one_digit[digit] + 1);
  st = ForestClassifier::FromBytes(one_digit).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kDataLoss) << st;
  EXPECT_THAT(std::string(st.message()), ::testing::HasSubstr("checksum"));
  // A model written before the checksum (no such header line) still loads.
  std::string unchecked = bytes;
  const std::size_t line = unchecked.find("\npayload_fnv1a64: ");
  ASSERT_NE(line, std::string::npos);
  unchecked.erase(line, unchecked.find('\n', line + 1) - line);
  EXPECT_TRUE(ForestClassifier::FromBytes(unchecked).ok());
}

TEST(ForestTest, RejectsBadTrainingInput) {
  std::vector<FeatureVector> f(3, FeatureVector{});
  std::vector<ObjectClass> one_class(3, ObjectClass::kNoise);
  EXPECT_EQ(ForestClassifier::Train(f, one_class).status().code(),
            absl::StatusCode::kInvalidArgument);
  std::vector<ObjectClass> two(2, ObjectClass::kNoise);
  EXPECT_EQ(ForestClassifier::Train(f, two).status().code(),
            absl::StatusCode::kInvalidArgument);
  std::vector<ObjectClass> labels = {ObjectClass::kNoise, ObjectClass::kBackhoe,
                                     ObjectClass::kNoise};
  f[1][3] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(ForestClassifier::Train(f, labels).status().code(),
            absl::StatusCode::kInvalidArgument);
  ForestParams bad;
  bad.num_trees = 0;
  EXPECT_EQ(ForestClassifier::Train(f, labels, bad).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace digmap::classify
