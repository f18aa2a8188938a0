// The 80-value object feature vector: point collection, alignment, normals and statistics.
#include "core/classify/features.h"

#include "core/grid/plane_fit.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "Eigen/Dense"
#include "absl/strings/str_cat.h"

namespace digmap::classify {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

// Unit normal (world frame, nz >= 0) of the least-squares plane through the surface values
// around `c`; vertical when the fit is degenerate.
Eigen::Vector3d SurfaceNormal(const Layer& surface, CellIndex c, int radius, double cs) {
  PlaneFitSums sums;
  for (int dr = -radius; dr <= radius; ++dr) {
    const int r = c.row + dr;
    if (r < 0 || r >= surface.rows()) continue;
    for (int dc = -radius; dc <= radius; ++dc) {
      const int col = c.col + dc;
      if (col < 0 || col >= surface.cols()) continue;
      const float z = surface.at(r, col);
      if (!IsMissing(z)) sums.Add(dc * cs, -dr * cs, z);  // row 0 is north
    }
  }
  double a = 0, b = 0;
  if (!sums.Solve(&a, &b)) return {0, 0, 1};
  return Eigen::Vector3d(-a, -b, 1.0).normalized();
}

void MeanVarMax(const std::vector<float>& values, float* max, float* mean, float* var) {
  if (values.empty()) {
    *max = *mean = *var = 0.0f;
    return;
  }
  double s = 0, mx = values[0];
  for (float v : values) {
    s += v;
    mx = std::max<double>(mx, v);
  }
  const double m = s / values.size();
  double q = 0;
  for (float v : values) q += (v - m) * (v - m);
  *max = static_cast<float>(mx);
  *mean = static_cast<float>(m);
  *var = static_cast<float>(q / values.size());
}

}  // namespace

std::string FeatureName(int i) {
  if (i < 0 || i >= kNumFeatures) return "invalid";
  if (i < kHeightOffset) return absl::StrCat("eigenvalue_", i + 1);
  if (i == kHeightOffset) return "height";
  if (i == kWidthOffset) return "width";
  if (i == kLengthOffset) return "length";
  if (i < kAngleBinOffset) return absl::StrCat("height_bin_", i - kHeightBinOffset);
  if (i < kSliceHeightOffset) {
    const int k = i - kAngleBinOffset;
    return absl::StrCat("angle_bin_y", k / kNumPitchBins, "_p", k % kNumPitchBins);
  }
  static constexpr const char* kStat[] = {"max", "mean", "var"};
  static constexpr const char* kShape[] = {
      "area",           "fill_ratio",     "volume",         "mean_height",    "std_height",
      "median_height",  "p90_height",     "elongation",     "top_share",      "slice0_height_ratio",
      "slice1_height_ratio", "slice2_height_ratio", "slice3_height_ratio", "slice4_height_ratio",
      "slice0_width_ratio", "slice1_width_ratio", "slice2_width_ratio", "slice3_width_ratio",
      "slice4_width_ratio", "eigen_ratio_21", "eigen_ratio_31", "height_to_length",
      "width_to_length", "trough_share",   "edge_share"};
  static_assert(sizeof(kShape) / sizeof(kShape[0]) == kNumShapeFeatures);
  if (i >= kAreaOffset) return kShape[i - kAreaOffset];
  if (i < kSliceWidthOffset) {
    const int k = i - kSliceHeightOffset;
    return absl::StrCat("slice", k / 3, "_height_", kStat[k % 3]);
  }
  const int k = i - kSliceWidthOffset;
  return absl::StrCat("slice", k / 3, "_width_", kStat[k % 3]);
}

absl::Status FeatureParams::Validate() const {
  if (!(min_height_m >= 0.0f && min_height_m < 100.0f)) {
    return absl::InvalidArgumentError("FeatureParams.min_height_m must be in [0, 100) m");
  }
  if (height_bin_m != 0.25f) {
    return absl::InvalidArgumentError(
        "FeatureParams.height_bin_m is fixed to 0.25 m by the feature version");
  }
  if (normal_radius_cells < 1 || normal_radius_cells > 5) {
    return absl::InvalidArgumentError("FeatureParams.normal_radius_cells must be in [1, 5]");
  }
  return absl::OkStatus();
}

absl::StatusOr<DemView> DemView::Create(const LayeredRaster& dem, const Layer& ground) {
  DemView view;
  view.grid_ = &dem.grid();
  if (dem.Has(layers::kMax) && dem.Has(layers::kMin) && dem.Has(layers::kMean)) {
    view.values_ = {&dem.at(layers::kMax), &dem.at(layers::kMin), &dem.at(layers::kMean)};
    view.num_values_ = 3;
  } else if (dem.Has(layers::kElevation)) {
    view.values_ = {&dem.at(layers::kElevation), nullptr, nullptr};
    view.num_values_ = 1;
  } else {
    return absl::InvalidArgumentError(
        "DEM has neither layers max/min/mean nor elevation");
  }
  if (ground.rows() != dem.grid().rows || ground.cols() != dem.grid().cols) {
    return absl::InvalidArgumentError(absl::StrCat(
        "ground layer is ", ground.rows(), " x ", ground.cols(), ", the grid ",
        dem.grid().rows, " x ", dem.grid().cols));
  }
  view.ground_ = &ground;
  return view;
}

absl::StatusOr<ObjectPoints> CollectObjectPoints(const DemView& view,
                                                 std::span<const CellIndex> cells,
                                                 const FeatureParams& params) {
  if (absl::Status st = params.Validate(); !st.ok()) return st;
  const SiteGrid& grid = view.grid();
  const double cs = grid.cell_size;
  ObjectPoints out;
  out.cell_size = static_cast<float>(cs);
  out.cell_max.assign(cells.size(), kMissing);
  out.cell_min.assign(cells.size(), kMissing);
  if (cells.empty()) return out;

  // Local metric coordinates relative to the first cell (keeps float precision).
  const CellIndex ref = cells[0];
  struct Raw {
    double x, y;
    float h;
    int cell;
    int row, col;
  };
  std::vector<Raw> raw;
  raw.reserve(cells.size());
  for (std::size_t i = 0; i < cells.size(); ++i) {
    const CellIndex c = cells[i];
    if (!grid.Contains(c)) continue;
    const float g = view.ground().at(c);
    if (IsMissing(g)) continue;
    // cell_max / cell_min over all of the cell's values (bird's-eye spread channel).
    for (int k = 0; k < view.num_value_layers(); ++k) {
      const float z = view.value_layer(k).at(c);
      if (IsMissing(z)) continue;
      const float h = z - g;
      if (IsMissing(out.cell_max[i]) || h > out.cell_max[i]) out.cell_max[i] = h;
      if (IsMissing(out.cell_min[i]) || h < out.cell_min[i]) out.cell_min[i] = h;
    }
    const float top = view.surface().at(c);
    if (IsMissing(top)) continue;
    const float h = top - g;
    if (h > params.min_height_m) {
      raw.push_back({(c.col - ref.col) * cs, -(c.row - ref.row) * cs, h, static_cast<int>(i),
                     c.row - ref.row, c.col - ref.col});
    }
  }
  if (raw.empty()) {
    const WorldPoint p = grid.CellCenter(ref);
    out.centroid_x = p.x;
    out.centroid_y = p.y;
    return out;
  }

  double mx = 0, my = 0;
  for (const Raw& r : raw) {
    mx += r.x;
    my += r.y;
  }
  mx /= raw.size();
  my /= raw.size();
  double cxx = 0, cxy = 0, cyy = 0;
  for (const Raw& r : raw) {
    const double dx = r.x - mx, dy = r.y - my;
    cxx += dx * dx;
    cxy += dx * dy;
    cyy += dy * dy;
  }
  Eigen::Matrix2d cov;
  cov << cxx, cxy, cxy, cyy;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
  Eigen::Vector2d axis = eig.eigenvectors().col(1);  // largest eigenvalue (ascending order)
  double hu = 0;
  for (const Raw& r : raw) hu += r.h * ((r.x - mx) * axis.x() + (r.y - my) * axis.y());
  if (hu < 0) axis = -axis;
  const double ux = axis.x(), uy = axis.y();

  const WorldPoint ref_world = grid.CellCenter(ref);
  out.centroid_x = ref_world.x + mx;
  out.centroid_y = ref_world.y + my;
  out.axis_yaw = std::atan2(uy, ux);

  // Normals once per cell.
  std::vector<Eigen::Vector3f> normals(cells.size(), Eigen::Vector3f(0, 0, 1));
  std::vector<char> have(cells.size(), 0);
  out.points.reserve(raw.size());
  for (const Raw& r : raw) {
    if (!have[r.cell]) {
      const Eigen::Vector3d n =
          SurfaceNormal(view.surface(), cells[r.cell], params.normal_radius_cells, cs);
      normals[r.cell] = Eigen::Vector3f(static_cast<float>(n.x() * ux + n.y() * uy),
                                        static_cast<float>(-n.x() * uy + n.y() * ux),
                                        static_cast<float>(n.z()));
      have[r.cell] = 1;
    }
    const double dx = r.x - mx, dy = r.y - my;
    ObjectPoints::Point p;
    p.u = static_cast<float>(dx * ux + dy * uy);
    p.v = static_cast<float>(-dx * uy + dy * ux);
    p.h = r.h;
    p.nu = normals[r.cell].x();
    p.nv = normals[r.cell].y();
    p.nz = normals[r.cell].z();
    p.cell = r.cell;
    p.row = r.row;
    p.col = r.col;
    out.points.push_back(p);
  }
  return out;
}

FeatureVector ComputeFeatures(const ObjectPoints& op) {
  FeatureVector f{};
  const auto& pts = op.points;
  if (pts.empty()) return f;
  const double n = static_cast<double>(pts.size());
  const float cs = op.cell_size;

  // Global: eigenvalues of the 3D covariance, dimensions.
  double mu = 0, mv = 0, mh = 0;
  float umin = pts[0].u, umax = pts[0].u, vmin = pts[0].v, vmax = pts[0].v, hmax = pts[0].h;
  for (const auto& p : pts) {
    mu += p.u;
    mv += p.v;
    mh += p.h;
    umin = std::min(umin, p.u);
    umax = std::max(umax, p.u);
    vmin = std::min(vmin, p.v);
    vmax = std::max(vmax, p.v);
    hmax = std::max(hmax, p.h);
  }
  mu /= n;
  mv /= n;
  mh /= n;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) {
    const Eigen::Vector3d d(p.u - mu, p.v - mv, p.h - mh);
    cov += d * d.transpose();
  }
  cov /= n;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov, Eigen::EigenvaluesOnly);
  for (int k = 0; k < 3; ++k) {
    f[kEigenvalueOffset + k] = static_cast<float>(std::max(0.0, eig.eigenvalues()[2 - k]));
  }
  const float length = umax - umin + cs;
  f[kHeightOffset] = hmax;
  f[kWidthOffset] = vmax - vmin + cs;
  f[kLengthOffset] = length;

  // Height and angle bins.
  for (const auto& p : pts) {
    const int hb = std::clamp(static_cast<int>(std::floor((p.h - 0.5f) / 0.25f)), 0,
                              kNumHeightBins - 1);
    f[kHeightBinOffset + hb] += 1.0f;
    double yaw = std::atan2(static_cast<double>(p.nv), static_cast<double>(p.nu)) * kRadToDeg;
    yaw = std::fmod(yaw + 360.0, 180.0);
    const double pitch = std::asin(std::clamp(static_cast<double>(p.nz), 0.0, 1.0)) * kRadToDeg;
    const int yb = std::clamp(static_cast<int>(yaw / 36.0), 0, kNumYawBins - 1);
    const int pb = std::clamp(static_cast<int>(pitch / 18.0), 0, kNumPitchBins - 1);
    f[kAngleBinOffset + yb * kNumPitchBins + pb] += 1.0f;
  }
  for (int k = 0; k < kNumHeightBins; ++k) f[kHeightBinOffset + k] /= static_cast<float>(n);
  for (int k = 0; k < kNumYawBins * kNumPitchBins; ++k) {
    f[kAngleBinOffset + k] /= static_cast<float>(n);
  }

  // Slices along the length; strips of one cell inside them.
  const float slice_len = length / kNumSlices;
  const int num_strips = std::max(1, static_cast<int>(std::ceil(length / cs - 1e-4f)));
  std::vector<float> strip_vmin(num_strips, 1e30f), strip_vmax(num_strips, -1e30f);
  std::vector<std::vector<float>> slice_h(kNumSlices);
  const float lo = umin - 0.5f * cs;  // the object's extent starts half a cell before
  for (const auto& p : pts) {
    const float du = p.u - lo;
    const int s = std::clamp(static_cast<int>(du / slice_len), 0, kNumSlices - 1);
    slice_h[s].push_back(p.h);
    const int t = std::clamp(static_cast<int>(du / cs), 0, num_strips - 1);
    strip_vmin[t] = std::min(strip_vmin[t], p.v);
    strip_vmax[t] = std::max(strip_vmax[t], p.v);
  }
  std::vector<std::vector<float>> slice_w(kNumSlices);
  for (int t = 0; t < num_strips; ++t) {
    if (strip_vmax[t] < strip_vmin[t]) continue;
    const float centre = (t + 0.5f) * cs;
    const int s = std::clamp(static_cast<int>(centre / slice_len), 0, kNumSlices - 1);
    slice_w[s].push_back(strip_vmax[t] - strip_vmin[t] + cs);
  }
  for (int s = 0; s < kNumSlices; ++s) {
    float* h = &f[kSliceHeightOffset + 3 * s];
    MeanVarMax(slice_h[s], &h[0], &h[1], &h[2]);
    float* w = &f[kSliceWidthOffset + 3 * s];
    MeanVarMax(slice_w[s], &w[0], &w[1], &w[2]);
  }

  // Shape statistics.
  const float width = f[kWidthOffset];
  const double area = n * static_cast<double>(cs) * cs;
  std::vector<float> hs;
  hs.reserve(pts.size());
  double var = 0;
  int top = 0;
  for (const auto& p : pts) {
    hs.push_back(p.h);
    var += (p.h - mh) * (p.h - mh);
    top += p.h >= 0.8f * hmax;
  }
  auto rank = [&](double q) {
    const std::size_t k = std::min(hs.size() - 1, static_cast<std::size_t>(q * hs.size()));
    std::nth_element(hs.begin(), hs.begin() + static_cast<std::ptrdiff_t>(k), hs.end());
    return hs[k];
  };
  f[kAreaOffset] = static_cast<float>(area);
  f[kFillOffset] = static_cast<float>(area / (static_cast<double>(length) * width));
  f[kVolumeOffset] = static_cast<float>(mh * area);
  f[kMeanHeightOffset] = static_cast<float>(mh);
  f[kStdHeightOffset] = static_cast<float>(std::sqrt(var / n));
  f[kMedianHeightOffset] = rank(0.5);
  f[kP90HeightOffset] = rank(0.9);
  f[kElongationOffset] = length / width;
  f[kTopShareOffset] = static_cast<float>(top / n);

  // Scale-free profiles.
  for (int s = 0; s < kNumSlices; ++s) {
    f[kSliceHeightRatioOffset + s] = hmax > 0.0f ? f[kSliceHeightOffset + 3 * s] / hmax : 0.0f;
    f[kSliceWidthRatioOffset + s] = width > 0.0f ? f[kSliceWidthOffset + 3 * s + 1] / width : 0.0f;
  }
  const float l1 = f[kEigenvalueOffset];
  f[kEigenRatioOffset] = l1 > 0.0f ? f[kEigenvalueOffset + 1] / l1 : 0.0f;
  f[kEigenRatioOffset + 1] = l1 > 0.0f ? f[kEigenvalueOffset + 2] / l1 : 0.0f;
  f[kHeightToLengthOffset] = hmax / length;
  f[kWidthToLengthOffset] = width / length;

  // Top-surface structure on a local raster of the points' cells.
  int r0 = pts[0].row, r1 = r0, c0 = pts[0].col, c1 = c0;
  for (const auto& p : pts) {
    r0 = std::min(r0, p.row);
    r1 = std::max(r1, p.row);
    c0 = std::min(c0, p.col);
    c1 = std::max(c1, p.col);
  }
  const int lr = r1 - r0 + 1, lc = c1 - c0 + 1;
  std::vector<float> top_h(static_cast<std::size_t>(lr) * lc, kMissing);
  for (const auto& p : pts) top_h[static_cast<std::size_t>(p.row - r0) * lc + (p.col - c0)] = p.h;
  auto at = [&](int r, int c) {
    if (r < 0 || c < 0 || r >= lr || c >= lc) return kMissing;
    return top_h[static_cast<std::size_t>(r) * lc + c];
  };
  int trough = 0, edge = 0;
  for (int r = 0; r < lr; ++r) {
    for (int c = 0; c < lc; ++c) {
      const float h = at(r, c);
      if (IsMissing(h)) continue;
      const bool across_rows = !IsMissing(at(r - 2, c)) && !IsMissing(at(r + 2, c)) &&
                               at(r - 2, c) - h >= 0.15f && at(r + 2, c) - h >= 0.15f;
      const bool across_cols = !IsMissing(at(r, c - 2)) && !IsMissing(at(r, c + 2)) &&
                               at(r, c - 2) - h >= 0.15f && at(r, c + 2) - h >= 0.15f;
      trough += across_rows || across_cols;
      edge += IsMissing(at(r - 1, c)) || IsMissing(at(r + 1, c)) || IsMissing(at(r, c - 1)) ||
              IsMissing(at(r, c + 1));
    }
  }
  f[kTroughOffset] = static_cast<float>(trough / n);
  f[kEdgeOffset] = static_cast<float>(edge / n);
  return f;
}

absl::StatusOr<FeatureVector> ComputeObjectFeatures(const DemView& view,
                                                    std::span<const CellIndex> cells,
                                                    const FeatureParams& params) {
  absl::StatusOr<ObjectPoints> pts = CollectObjectPoints(view, cells, params);
  if (!pts.ok()) return pts.status();
  return ComputeFeatures(*pts);
}

}  // namespace digmap::classify
