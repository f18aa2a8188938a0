// Colour+depth surface classifier: discretization, counting, decisions, serialization.
#include "core/surface/colour_depth.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"

namespace digmap::surface {
namespace {

constexpr char kMagic[4] = {'D', 'M', 'S', 'C'};
constexpr std::uint32_t kVersion = 1;
constexpr std::uint64_t kMaxDenseKeys = std::uint64_t{1} << 24;

std::uint64_t NumKeys(int t) {
  const auto n = static_cast<std::uint64_t>(t);
  return n * n * n * n;
}

// Little-endian appends and reads for the serialized form.
template <typename T>
void Put(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.append(b, sizeof(T));
}

struct Reader {
  std::string_view in;
  std::size_t pos = 0;
  template <typename T>
  bool Get(T& v) {
    if (in.size() - pos < sizeof(T)) return false;
    std::memcpy(&v, in.data() + pos, sizeof(T));
    pos += sizeof(T);
    return true;
  }
  bool GetString(std::string& s, std::uint32_t n) {
    if (in.size() - pos < n) return false;
    s.assign(in.data() + pos, n);
    pos += n;
    return true;
  }
};

}  // namespace

absl::Status ColourDepthParams::Validate() const {
  if (grid_cells < 2 || grid_cells > 256) {
    return absl::InvalidArgumentError(
        absl::StrCat("grid_cells must be in [2, 256], got ", grid_cells));
  }
  if (!(max_depth_m > 0.0) || !std::isfinite(max_depth_m)) {
    return absl::InvalidArgumentError("max_depth_m must be finite and > 0");
  }
  if (blur_kernel < 1 || blur_kernel > 63 || blur_kernel % 2 == 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("blur_kernel must be odd in [1, 63], got ", blur_kernel));
  }
  return absl::OkStatus();
}

absl::StatusOr<ColourDepthClassifier> ColourDepthClassifier::Create(
    const ColourDepthParams& params, std::vector<std::string> class_names) {
  if (auto st = params.Validate(); !st.ok()) return st;
  if (class_names.empty() || class_names.size() >= kUndefined) {
    return absl::InvalidArgumentError(
        absl::StrCat("need 1 to ", kUndefined - 1, " classes, got ", class_names.size()));
  }
  ColourDepthClassifier c(params, std::move(class_names));
  c.RebuildDecisions();
  return c;
}

absl::StatusOr<std::vector<std::uint32_t>> ColourDepthClassifier::Keys(
    const ColourDepthImage& image) const {
  if (image.rows <= 0 || image.cols <= 0) return absl::InvalidArgumentError("empty image");
  const std::size_t n = static_cast<std::size_t>(image.rows) * image.cols;
  if (image.rgb.size() != 3 * n) {
    return absl::InvalidArgumentError(absl::StrCat("rgb holds ", image.rgb.size(), " bytes; ",
                                                   image.rows, " x ", image.cols, " cells need ",
                                                   3 * n));
  }
  if (image.height == nullptr || image.height->rows() != image.rows ||
      image.height->cols() != image.cols) {
    return absl::InvalidArgumentError("height layer missing or not rows x cols");
  }
  const int t = params_.grid_cells;
  // Colour: box blur (OpenCV), then t cells over 0-255.
  const cv::Mat src(image.rows, image.cols, CV_8UC3, const_cast<std::uint8_t*>(image.rgb.data()));
  cv::Mat colour;  // a new buffer: the caller's pixels are read-only
  if (params_.blur_kernel > 1) {
    cv::blur(src, colour, cv::Size(params_.blur_kernel, params_.blur_kernel), cv::Point(-1, -1),
             cv::BORDER_REPLICATE);
  } else {
    colour = src;
  }
  // Height: NaN as 0; optionally the magnitude of its Laplacian.
  cv::Mat height(image.rows, image.cols, CV_32F);
  for (int r = 0; r < image.rows; ++r) {
    const float* in = image.height->row_ptr(r);
    float* out = height.ptr<float>(r);
    for (int c = 0; c < image.cols; ++c) out[c] = std::isnan(in[c]) ? 0.0f : in[c];
  }
  if (params_.depth == DepthFeature::kLaplacian) {
    cv::Mat lap;
    cv::Laplacian(height, lap, CV_32F, 3, 1.0, 0.0, cv::BORDER_REPLICATE);
    height = cv::abs(lap);
  }
  const float depth_scale = static_cast<float>(t / params_.max_depth_m);
  std::vector<std::uint32_t> keys(n);
  for (int r = 0; r < image.rows; ++r) {
    const std::uint8_t* px = colour.ptr<std::uint8_t>(r);
    const float* h = height.ptr<float>(r);
    std::uint32_t* k = keys.data() + static_cast<std::size_t>(r) * image.cols;
    for (int c = 0; c < image.cols; ++c) {
      const auto rb = static_cast<std::uint32_t>(px[3 * c] * t >> 8);
      const auto gb = static_cast<std::uint32_t>(px[3 * c + 1] * t >> 8);
      const auto bb = static_cast<std::uint32_t>(px[3 * c + 2] * t >> 8);
      const float df = std::max(0.0f, h[c]) * depth_scale;
      const auto db = static_cast<std::uint32_t>(std::min(df, static_cast<float>(t - 1)));
      k[c] = ((rb * t + gb) * t + bb) * t + db;
    }
  }
  return keys;
}

absl::Status ColourDepthClassifier::Train(const ColourDepthImage& image,
                                          std::span<const std::uint8_t> labels) {
  auto keys = Keys(image);
  if (!keys.ok()) return keys.status();
  if (labels.size() != keys->size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("labels hold ", labels.size(), " cells, the image ", keys->size()));
  }
  const auto k = static_cast<std::size_t>(num_classes());
  for (std::size_t i = 0; i < keys->size(); ++i) {
    if (labels[i] >= k) continue;
    auto [it, inserted] =
        slot_of_.try_emplace((*keys)[i], static_cast<std::uint32_t>(counts_.size() / k));
    if (inserted) counts_.resize(counts_.size() + k, 0);
    ++counts_[it->second * k + labels[i]];
    ++trained_cells_;
  }
  RebuildDecisions();
  return absl::OkStatus();
}

std::vector<std::uint32_t> ColourDepthClassifier::CountsAt(std::uint32_t key) const {
  const auto k = static_cast<std::size_t>(num_classes());
  std::vector<std::uint32_t> out(k, 0);
  if (auto it = slot_of_.find(key); it != slot_of_.end()) {
    std::copy_n(counts_.begin() + static_cast<std::ptrdiff_t>(it->second * k), k, out.begin());
  }
  return out;
}

std::uint8_t ColourDepthClassifier::Decide(std::uint32_t key) const {
  auto it = slot_of_.find(key);
  if (it == slot_of_.end()) return kUndefined;
  const auto k = static_cast<std::size_t>(num_classes());
  const std::uint32_t* c = counts_.data() + it->second * k;
  std::uint32_t best = 0;
  std::uint8_t label = kUndefined;
  bool tie = false;
  for (std::size_t j = 0; j < k; ++j) {
    if (c[j] > best) {
      best = c[j];
      label = static_cast<std::uint8_t>(j);
      tie = false;
    } else if (c[j] == best && best > 0) {
      tie = true;
    }
  }
  return tie ? kUndefined : label;
}

void ColourDepthClassifier::RebuildDecisions() {
  const std::uint64_t keys = NumKeys(params_.grid_cells);
  if (keys > kMaxDenseKeys) {
    dense_.clear();
    return;
  }
  dense_.assign(keys, kUndefined);
  for (const auto& [key, slot] : slot_of_) dense_[key] = Decide(key);
}

absl::StatusOr<std::vector<std::uint8_t>> ColourDepthClassifier::Classify(
    const ColourDepthImage& image) const {
  auto keys = Keys(image);
  if (!keys.ok()) return keys.status();
  std::vector<std::uint8_t> out(keys->size());
  if (!dense_.empty()) {
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = dense_[(*keys)[i]];
  } else {
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = Decide((*keys)[i]);
  }
  return out;
}

std::string ColourDepthClassifier::Serialize() const {
  std::string out(kMagic, sizeof(kMagic));
  Put(out, kVersion);
  Put(out, static_cast<std::int32_t>(params_.grid_cells));
  Put(out, params_.max_depth_m);
  Put(out, static_cast<std::int32_t>(params_.blur_kernel));
  Put(out, static_cast<std::int32_t>(params_.depth));
  Put(out, static_cast<std::uint32_t>(class_names_.size()));
  for (const std::string& name : class_names_) {
    Put(out, static_cast<std::uint32_t>(name.size()));
    out += name;
  }
  Put(out, trained_cells_);
  // Entries sorted by key: equal models give equal bytes.
  std::vector<std::pair<std::uint32_t, std::uint32_t>> entries(slot_of_.begin(), slot_of_.end());
  std::sort(entries.begin(), entries.end());
  Put(out, static_cast<std::uint64_t>(entries.size()));
  const auto k = static_cast<std::size_t>(num_classes());
  for (const auto& [key, slot] : entries) {
    Put(out, key);
    for (std::size_t j = 0; j < k; ++j) Put(out, counts_[slot * k + j]);
  }
  return out;
}

absl::StatusOr<ColourDepthClassifier> ColourDepthClassifier::Deserialize(std::string_view bytes) {
  auto bad = [](const std::string& why) {
    return absl::InvalidArgumentError(absl::StrCat("surface model: ", why));
  };
  if (bytes.size() < sizeof(kMagic) || std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0) {
    return bad("not a digmap surface model (magic)");
  }
  Reader r{bytes, sizeof(kMagic)};
  std::uint32_t version = 0, num_names = 0;
  std::int32_t t = 0, blur = 0, depth = 0;
  ColourDepthParams params;
  if (!r.Get(version)) return bad("truncated header");
  if (version != kVersion) return bad(absl::StrCat("version ", version, ", expected ", kVersion));
  if (!r.Get(t) || !r.Get(params.max_depth_m) || !r.Get(blur) || !r.Get(depth) ||
      !r.Get(num_names)) {
    return bad("truncated header");
  }
  if (depth != static_cast<std::int32_t>(DepthFeature::kHeight) &&
      depth != static_cast<std::int32_t>(DepthFeature::kLaplacian)) {
    return bad(absl::StrCat("unknown depth feature ", depth));
  }
  params.grid_cells = t;
  params.blur_kernel = blur;
  params.depth = static_cast<DepthFeature>(depth);
  if (num_names == 0 || num_names >= kUndefined) return bad("bad class count");
  std::vector<std::string> names(num_names);
  for (std::string& name : names) {
    std::uint32_t len = 0;
    if (!r.Get(len) || len > 256 || !r.GetString(name, len)) return bad("truncated class names");
  }
  auto c = Create(params, std::move(names));
  if (!c.ok()) return bad(std::string(c.status().message()));
  std::uint64_t entries = 0;
  if (!r.Get(c->trained_cells_) || !r.Get(entries)) return bad("truncated counts");
  const auto k = static_cast<std::size_t>(c->num_classes());
  if (entries > (bytes.size() - r.pos) / (4 * (k + 1))) return bad("truncated counts");
  const std::uint64_t max_key = NumKeys(t);
  std::int64_t total = 0;
  c->counts_.resize(entries * k);
  for (std::uint64_t e = 0; e < entries; ++e) {
    std::uint32_t key = 0;
    if (!r.Get(key)) return bad("truncated counts");
    if (key >= max_key) return bad(absl::StrCat("key ", key, " outside the t^4 grid"));
    if (!c->slot_of_.try_emplace(key, static_cast<std::uint32_t>(e)).second) {
      return bad(absl::StrCat("key ", key, " twice"));
    }
    for (std::size_t j = 0; j < k; ++j) {
      if (!r.Get(c->counts_[e * k + j])) return bad("truncated counts");
      total += c->counts_[e * k + j];
    }
  }
  if (r.pos != bytes.size()) return bad("trailing bytes");
  if (total != c->trained_cells_) return bad("counts do not add up to the trained cells");
  c->RebuildDecisions();
  return c;
}

absl::StatusOr<std::vector<ClassArea>> ClassAreas(const Layer& labels, const SiteGrid& grid,
                                                  float value, double min_area_m2) {
  if (labels.rows() != grid.rows || labels.cols() != grid.cols) {
    return absl::InvalidArgumentError(absl::StrCat("label layer is ", labels.rows(), " x ",
                                                   labels.cols(), ", the grid ", grid.rows, " x ",
                                                   grid.cols));
  }
  cv::Mat mask(grid.rows, grid.cols, CV_8U);
  for (int r = 0; r < grid.rows; ++r) {
    const float* in = labels.row_ptr(r);
    std::uint8_t* out = mask.ptr<std::uint8_t>(r);
    for (int c = 0; c < grid.cols; ++c) out[c] = in[c] == value ? 1 : 0;
  }
  cv::Mat ids, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask, ids, stats, centroids, 8, CV_32S);
  const double cell_area = grid.cell_size * grid.cell_size;
  std::vector<ClassArea> out;
  for (int k = 1; k < n; ++k) {  // 0 is the background
    const double area = stats.at<int>(k, cv::CC_STAT_AREA) * cell_area;
    if (area < min_area_m2) continue;
    // OpenCV's centroid is in (col, row) cell units with cell centres at integers.
    const double col = centroids.at<double>(k, 0), row = centroids.at<double>(k, 1);
    out.push_back({{grid.origin_x + (col + 0.5) * grid.cell_size,
                    grid.origin_y + (grid.rows - row - 0.5) * grid.cell_size},
                   area});
  }
  std::sort(out.begin(), out.end(),
            [](const ClassArea& a, const ClassArea& b) { return a.area_m2 > b.area_m2; });
  return out;
}

}  // namespace digmap::surface
