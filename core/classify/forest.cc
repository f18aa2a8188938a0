// Random-forest classifier: OpenCV RTrees training, vote shares and the model envelope.
#include "core/classify/forest.h"

#include <cmath>
#include <fstream>
#include <optional>
#include <sstream>
#include <string_view>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "opencv2/core.hpp"
#include "opencv2/ml.hpp"

namespace digmap::classify {

struct ForestClassifier::Impl {
  cv::Ptr<cv::ml::RTrees> model;
  ModelInfo info;
};

namespace {

constexpr char kMagic[] = "DIGMAP-RF";

// FNV-1a (64 bit) of the payload: a model file damaged in storage or in transit (bytes
// overwritten inside OpenCV's text, which may still parse) is refused instead of voting.
std::uint64_t PayloadChecksum(std::string_view payload) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char ch : payload) {
    h ^= ch;
    h *= 0x100000001b3ull;
  }
  return h;
}
constexpr char kObjectName[] = "opencv_ml_rtrees";

std::vector<std::string> BuildClassNames() {
  std::vector<std::string> names;
  for (ObjectClass c : kAllObjectClasses) names.emplace_back(ObjectClassName(c));
  names.emplace_back("part");
  return names;
}

Prediction FromVotes(const cv::Mat& votes, int row) {
  Prediction p;
  double total = 0;
  for (int j = 0; j < votes.cols; ++j) total += votes.at<int>(row, j);
  if (total <= 0) return p;
  for (int j = 0; j < votes.cols; ++j) {
    const int label = votes.at<int>(0, j);
    const float share = static_cast<float>(votes.at<int>(row, j) / total);
    if (label == kPartLabel) p.part = share;
    if (label < 0 || label >= kNumObjectClasses) continue;
    p.probabilities[label] = share;
  }
  // Every vote for "not one whole object": noise with no confidence.
  int best = ToIndex(ObjectClass::kNoise);
  for (int k = 0; k < kNumObjectClasses; ++k) {
    if (p.probabilities[k] > p.probabilities[best]) best = k;
  }
  p.object_class = static_cast<ObjectClass>(best);
  p.confidence = p.probabilities[best];
  return p;
}

}  // namespace

absl::Status ForestParams::Validate() const {
  if (num_trees < 1 || num_trees > 10000) {
    return absl::InvalidArgumentError("ForestParams.num_trees must be in [1, 10000]");
  }
  if (max_depth < 1 || max_depth > 64) {
    return absl::InvalidArgumentError("ForestParams.max_depth must be in [1, 64]");
  }
  if (min_sample_count < 1) {
    return absl::InvalidArgumentError("ForestParams.min_sample_count must be >= 1");
  }
  if (active_var_count < 0 || active_var_count > kNumFeatures) {
    return absl::InvalidArgumentError(
        absl::StrCat("ForestParams.active_var_count must be in [0, ", kNumFeatures, "]"));
  }
  return absl::OkStatus();
}

absl::StatusOr<ForestClassifier> ForestClassifier::Train(
    std::span<const FeatureVector> features, std::span<const ObjectClass> labels,
    const ForestParams& params, const CancelToken& cancel) {
  std::vector<int> ints(labels.size());
  for (std::size_t i = 0; i < labels.size(); ++i) ints[i] = ToIndex(labels[i]);
  return Train(features, ints, params, cancel);
}

absl::StatusOr<ForestClassifier> ForestClassifier::Train(
    std::span<const FeatureVector> features, std::span<const int> labels,
    const ForestParams& params, const CancelToken& cancel) {
  if (absl::Status st = params.Validate(); !st.ok()) return st;
  if (features.size() != labels.size()) {
    return absl::InvalidArgumentError(absl::StrCat("features (", features.size(),
                                                   ") and labels (", labels.size(),
                                                   ") differ in count"));
  }
  std::array<int, kNumLabels> counts{};
  for (int c : labels) {
    if (c < 0 || c >= kNumLabels) {
      return absl::InvalidArgumentError(absl::StrCat("training label ", c, " is out of range"));
    }
    ++counts[c];
  }
  int distinct = 0;
  for (int n : counts) distinct += n > 0;
  if (distinct < 2) {
    return absl::InvalidArgumentError("training needs samples of at least 2 classes");
  }
  const int n = static_cast<int>(features.size());
  cv::Mat samples(n, kNumFeatures, CV_32F);
  cv::Mat responses(n, 1, CV_32S);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < kNumFeatures; ++k) {
      const float v = features[i][k];
      if (!std::isfinite(v)) {
        return absl::InvalidArgumentError(
            absl::StrCat("sample ", i, " feature ", FeatureName(k), " is not finite"));
      }
      samples.at<float>(i, k) = v;
    }
    responses.at<int>(i, 0) = labels[i];
  }
  if (absl::Status st = cancel.Check(); !st.ok()) return st;

  auto impl = std::make_shared<Impl>();
  try {
    cv::theRNG().state = params.seed == 0 ? 1 : params.seed;
    cv::Mat var_type(kNumFeatures + 1, 1, CV_8U, cv::Scalar(cv::ml::VAR_ORDERED));
    var_type.at<uchar>(kNumFeatures, 0) = cv::ml::VAR_CATEGORICAL;
    cv::Ptr<cv::ml::TrainData> data = cv::ml::TrainData::create(
        samples, cv::ml::ROW_SAMPLE, responses, cv::noArray(), cv::noArray(), cv::noArray(),
        var_type);
    cv::Ptr<cv::ml::RTrees> rt = cv::ml::RTrees::create();
    rt->setMaxDepth(params.max_depth);
    rt->setMinSampleCount(params.min_sample_count);
    rt->setRegressionAccuracy(0);
    rt->setUseSurrogates(false);
    rt->setMaxCategories(kNumLabels + 1);
    rt->setCVFolds(0);
    rt->setCalculateVarImportance(false);
    rt->setActiveVarCount(params.active_var_count);
    rt->setTermCriteria(
        cv::TermCriteria(cv::TermCriteria::MAX_ITER, params.num_trees, 0.0));
    if (params.balance_classes) {
      // Priors are indexed by the sorted distinct labels.
      std::vector<float> priors;
      for (int k = 0; k < kNumLabels; ++k) {
        if (counts[k] > 0) priors.push_back(static_cast<float>(n) / counts[k]);
      }
      rt->setPriors(cv::Mat(priors, true).reshape(1, 1));
    }
    if (!rt->train(data)) return absl::InternalError("RTrees::train returned false");
    impl->model = rt;
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("OpenCV RTrees training failed: ", e.what()));
  }
  impl->info.feature_version = kFeatureVersion;
  impl->info.num_features = kNumFeatures;
  impl->info.classes = BuildClassNames();
  impl->info.num_trees = static_cast<int>(impl->model->getRoots().size());
  impl->info.num_training_samples = n;
  return ForestClassifier(std::move(impl));
}

Prediction ForestClassifier::Predict(const FeatureVector& features) const {
  return PredictBatch(std::span<const FeatureVector>(&features, 1))[0];
}

std::vector<Prediction> ForestClassifier::PredictBatch(
    std::span<const FeatureVector> features) const {
  std::vector<Prediction> out(features.size());
  if (features.empty()) return out;
  cv::Mat samples(static_cast<int>(features.size()), kNumFeatures, CV_32F,
                  const_cast<float*>(features[0].data()));
  cv::Mat votes;
  try {
    impl_->model->getVotes(samples, votes, cv::ml::DTrees::PREDICT_MAX_VOTE);
  } catch (const cv::Exception&) {
    return out;  // cannot happen for a trained model and 80 columns; noise with 0 votes
  }
  for (std::size_t i = 0; i < features.size(); ++i) {
    out[i] = FromVotes(votes, static_cast<int>(i) + 1);
  }
  return out;
}

const ModelInfo& ForestClassifier::info() const { return impl_->info; }

absl::StatusOr<std::string> ForestClassifier::ToBytes() const {
  std::string payload;
  try {
    cv::FileStorage fs(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
    fs << kObjectName << "{";
    impl_->model->write(fs);
    fs << "}";
    payload = fs.releaseAndGetString();
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("OpenCV could not serialize the forest: ", e.what()));
  }
  const ModelInfo& info = impl_->info;
  std::string out = absl::StrCat(kMagic, "\nfeature_version: ", info.feature_version,
                                 "\nnum_features: ", info.num_features,
                                 "\nclasses: ", absl::StrJoin(info.classes, ","),
                                 "\nnum_trees: ", info.num_trees,
                                 "\nnum_training_samples: ", info.num_training_samples,
                                 "\npayload_bytes: ", payload.size(),
                                 "\npayload_fnv1a64: ", absl::Hex(PayloadChecksum(payload),
                                                                  absl::kZeroPad16),
                                 "\n\n");
  out += payload;
  return out;
}

namespace {

// Parses the header; sets *payload_offset to the start of the payload.
absl::StatusOr<ModelInfo> ParseHeader(const std::string& bytes, std::size_t* payload_offset,
                                      std::size_t* payload_size) {
  const std::size_t end = bytes.find("\n\n");
  if (bytes.rfind(kMagic, 0) != 0 || end == std::string::npos || end > 4096) {
    return absl::DataLossError("not a digmap random-forest model (bad magic or header)");
  }
  ModelInfo info;
  std::int64_t size = -1;
  std::optional<std::uint64_t> checksum;
  bool have_version = false, have_features = false, have_classes = false;
  for (absl::string_view line : absl::StrSplit(absl::string_view(bytes.data(), end), '\n')) {
    if (line == kMagic) continue;
    const std::size_t colon = line.find(": ");
    if (colon == absl::string_view::npos) {
      return absl::DataLossError(absl::StrCat("bad model header line '", line, "'"));
    }
    const absl::string_view key = line.substr(0, colon);
    const absl::string_view value = line.substr(colon + 2);
    bool ok = true;
    if (key == "feature_version") {
      ok = absl::SimpleAtoi(value, &info.feature_version);
      have_version = ok;
    } else if (key == "num_features") {
      ok = absl::SimpleAtoi(value, &info.num_features);
      have_features = ok;
    } else if (key == "classes") {
      info.classes = absl::StrSplit(value, ',');
      have_classes = true;
    } else if (key == "num_trees") {
      ok = absl::SimpleAtoi(value, &info.num_trees);
    } else if (key == "num_training_samples") {
      ok = absl::SimpleAtoi(value, &info.num_training_samples);
    } else if (key == "payload_bytes") {
      ok = absl::SimpleAtoi(value, &size);
    } else if (key == "payload_fnv1a64") {
      std::uint64_t v = 0;
      ok = absl::SimpleHexAtoi(value, &v);
      if (ok) checksum = v;
    }  // unknown keys are ignored (forward compatible)
    if (!ok) return absl::DataLossError(absl::StrCat("bad model header value '", line, "'"));
  }
  if (!have_version || !have_features || !have_classes || size < 0) {
    return absl::DataLossError("model header lacks feature_version, num_features, classes "
                               "or payload_bytes");
  }
  *payload_offset = end + 2;
  if (bytes.size() - *payload_offset != static_cast<std::size_t>(size)) {
    return absl::DataLossError(absl::StrCat("model payload is ", bytes.size() - *payload_offset,
                                            " bytes, the header says ", size,
                                            " (truncated or corrupt)"));
  }
  *payload_size = static_cast<std::size_t>(size);
  // Models written before the checksum have none; every model written since carries it.
  if (checksum && *checksum != PayloadChecksum(std::string_view(bytes).substr(*payload_offset))) {
    return absl::DataLossError("model payload does not match its checksum (corrupt)");
  }
  return info;
}

}  // namespace

absl::StatusOr<ModelInfo> ForestClassifier::ReadInfo(const std::string& bytes) {
  std::size_t offset = 0, size = 0;
  return ParseHeader(bytes, &offset, &size);
}

absl::StatusOr<ForestClassifier> ForestClassifier::FromBytes(const std::string& bytes) {
  std::size_t offset = 0, size = 0;
  absl::StatusOr<ModelInfo> info = ParseHeader(bytes, &offset, &size);
  if (!info.ok()) return info.status();
  if (info->feature_version != kFeatureVersion) {
    return absl::FailedPreconditionError(
        absl::StrCat("model has feature version ", info->feature_version,
                     ", this build computes version ", kFeatureVersion, "; retrain the model"));
  }
  if (info->num_features != kNumFeatures) {
    return absl::FailedPreconditionError(absl::StrCat(
        "model expects ", info->num_features, " features, this build has ", kNumFeatures));
  }
  const std::vector<std::string> build_classes = BuildClassNames();
  if (info->classes != build_classes) {
    return absl::FailedPreconditionError(
        absl::StrCat("model classes [", absl::StrJoin(info->classes, ","),
                     "] differ from this build's [", absl::StrJoin(build_classes, ","), "]"));
  }
  auto impl = std::make_shared<Impl>();
  try {
    impl->model = cv::Algorithm::loadFromString<cv::ml::RTrees>(bytes.substr(offset, size));
  } catch (const cv::Exception& e) {
    return absl::DataLossError(absl::StrCat("model payload does not parse: ", e.what()));
  }
  if (impl->model.empty() || impl->model->getRoots().empty() ||
      impl->model->getVarCount() != kNumFeatures) {
    return absl::DataLossError(
        absl::StrCat("model payload holds no trained ", kNumFeatures, "-feature forest"));
  }
  impl->info = *std::move(info);
  impl->info.num_trees = static_cast<int>(impl->model->getRoots().size());
  return ForestClassifier(std::move(impl));
}

absl::Status ForestClassifier::SaveFile(const std::string& path) const {
  absl::StatusOr<std::string> bytes = ToBytes();
  if (!bytes.ok()) return bytes.status();
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) return absl::InternalError(absl::StrCat("cannot open '", path, "' for writing"));
  f.write(bytes->data(), static_cast<std::streamsize>(bytes->size()));
  f.close();
  if (!f) return absl::InternalError(absl::StrCat("writing '", path, "' failed"));
  return absl::OkStatus();
}

absl::StatusOr<ForestClassifier> ForestClassifier::LoadFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return absl::NotFoundError(absl::StrCat("cannot open model file '", path, "'"));
  std::stringstream ss;
  ss << f.rdbuf();
  absl::StatusOr<ForestClassifier> model = FromBytes(ss.str());
  if (!model.ok()) {
    return absl::Status(model.status().code(),
                        absl::StrCat("'", path, "': ", model.status().message()));
  }
  return model;
}

}  // namespace digmap::classify
