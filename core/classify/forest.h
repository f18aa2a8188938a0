// Random-forest object classifier (OpenCV cv::ml::RTrees) with versioned serialization.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/classify/features.h"
#include "core/common/cancel.h"
#include "core/common/object_class.h"
#include "core/objects/detection.h"

namespace digmap::classify {

// Training labels: an object class (its ToIndex), or kPartLabel for a candidate segment that
// is not one whole object (a fragment of one, or a merge of several). The forest learns parts
// so that `noise` stays the class of real noise objects (people, poles, spikes...) and an
// unfamiliar object is not called noise only because it looks like no training object; a
// part is never a prediction: Prediction::part holds its vote share.
inline constexpr int kPartLabel = kNumObjectClasses;
inline constexpr int kNumLabels = kNumObjectClasses + 1;

struct ForestParams {
  int num_trees = 100;        // trees in the forest (the paper: 100)
  int max_depth = 20;         // per tree
  int min_sample_count = 2;   // smallest node that is split further
  int active_var_count = 0;   // features tried per split; 0 = sqrt(80)
  bool balance_classes = true;  // class priors ~ 1 / class frequency
  std::uint64_t seed = 1;     // training is deterministic for a given seed

  [[nodiscard]] absl::Status Validate() const;
};

// One object's classification. probabilities = share of the trees voting for each class;
// part = the share voting "not one whole object" (they sum to 1 with part); object_class =
// the most voted class; confidence = its share.
struct Prediction {
  ObjectClass object_class = ObjectClass::kNoise;
  float confidence = 0.0f;
  ClassProbabilities probabilities{};
  float part = 0.0f;
};

// What a serialized model says about itself (readable without loading the forest).
struct ModelInfo {
  int feature_version = 0;
  int num_features = 0;
  std::vector<std::string> classes;  // label names in index order (the classes, then "part")
  int num_trees = 0;
  std::int64_t num_training_samples = 0;
};

// A trained forest. Immutable after training or loading; copies share the model; Predict is
// thread-safe.
class ForestClassifier {
 public:
  // Trains on `features[i]` labelled `labels[i]` (0..kNumLabels-1). INVALID_ARGUMENT when
  // the sizes differ, a label is out of range, there are fewer than 2 distinct labels, a
  // feature is not finite or the params are bad; INTERNAL with OpenCV's message when OpenCV
  // fails; CANCELLED/DEADLINE_EXCEEDED when the token fires before training starts
  // (OpenCV's training itself cannot be interrupted).
  [[nodiscard]] static absl::StatusOr<ForestClassifier> Train(
      std::span<const FeatureVector> features, std::span<const int> labels,
      const ForestParams& params = {}, const CancelToken& cancel = {});
  // The same with object classes only (no parts).
  [[nodiscard]] static absl::StatusOr<ForestClassifier> Train(
      std::span<const FeatureVector> features, std::span<const ObjectClass> labels,
      const ForestParams& params = {}, const CancelToken& cancel = {});

  [[nodiscard]] Prediction Predict(const FeatureVector& features) const;
  [[nodiscard]] std::vector<Prediction> PredictBatch(
      std::span<const FeatureVector> features) const;

  // Serialized model: a text header (magic "DIGMAP-RF", feature version, feature count,
  // class names, tree count, sample count, payload size) followed by OpenCV's YAML of the
  // forest. INTERNAL when OpenCV fails.
  [[nodiscard]] absl::StatusOr<std::string> ToBytes() const;
  // FAILED_PRECONDITION when the model's feature version, feature count or class list
  // differ from this build's (the message names both); DATA_LOSS when the bytes are not a
  // digmap forest or are truncated/corrupt.
  [[nodiscard]] static absl::StatusOr<ForestClassifier> FromBytes(const std::string& bytes);
  // Reads only the header; DATA_LOSS as FromBytes (no version check).
  [[nodiscard]] static absl::StatusOr<ModelInfo> ReadInfo(const std::string& bytes);

  // Files hold exactly ToBytes(). NOT_FOUND / PERMISSION_DENIED-style errors as
  // INTERNAL/NOT_FOUND with the path in the message.
  [[nodiscard]] absl::Status SaveFile(const std::string& path) const;
  [[nodiscard]] static absl::StatusOr<ForestClassifier> LoadFile(const std::string& path);

  [[nodiscard]] const ModelInfo& info() const;

 private:
  struct Impl;
  explicit ForestClassifier(std::shared_ptr<const Impl> impl) : impl_(std::move(impl)) {}
  std::shared_ptr<const Impl> impl_;
};

}  // namespace digmap::classify
