// The bird's-eye 3-channel object image and its PNG debug output.
#include "core/classify/birdseye.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "absl/strings/str_cat.h"
#include "opencv2/imgcodecs.hpp"
#include "opencv2/imgproc.hpp"

namespace digmap::classify {

absl::Status BirdsEyeParams::Validate() const {
  if (size_px < 0 || size_px > 4096) {
    return absl::InvalidArgumentError("BirdsEyeParams.size_px must be in [0, 4096]");
  }
  return absl::OkStatus();
}

absl::StatusOr<cv::Mat> BirdsEyeImage(const ObjectPoints& op, const BirdsEyeParams& params) {
  if (absl::Status st = params.Validate(); !st.ok()) return st;
  if (op.points.empty()) return cv::Mat(1, 1, CV_32FC3, cv::Scalar(0, 0, 0));
  const float cs = op.cell_size;
  float umin = op.points[0].u, umax = umin, vmin = op.points[0].v, vmax = vmin;
  for (const auto& p : op.points) {
    umin = std::min(umin, p.u);
    umax = std::max(umax, p.u);
    vmin = std::min(vmin, p.v);
    vmax = std::max(vmax, p.v);
  }
  const float len = umax - umin + cs, wid = vmax - vmin + cs;
  int cols, rows;
  float px;  // pixel size [m]
  float off_u = 0, off_v = 0;
  if (params.size_px == 0) {
    px = cs;
    cols = std::max(1, static_cast<int>(std::lround(len / cs)));
    rows = std::max(1, static_cast<int>(std::lround(wid / cs)));
  } else {
    cols = rows = params.size_px;
    px = std::max(len, wid) / params.size_px;
    off_u = 0.5f * (params.size_px * px - len);
    off_v = 0.5f * (params.size_px * px - wid);
  }
  const float lo_u = umin - 0.5f * cs - off_u;
  const float hi_v = vmax + 0.5f * cs + off_v;

  cv::Mat img(rows, cols, CV_32FC3, cv::Scalar(0, 0, 0));
  cv::Mat filled(rows, cols, CV_8U, cv::Scalar(0));
  constexpr double kRadToDeg = 180.0 / std::numbers::pi;
  for (const auto& p : op.points) {
    const int c = std::clamp(static_cast<int>((p.u - lo_u) / px), 0, cols - 1);
    const int r = std::clamp(static_cast<int>((hi_v - p.v) / px), 0, rows - 1);
    cv::Vec3f& pix = img.at<cv::Vec3f>(r, c);
    float spread = 0.0f;
    const float cmax = op.cell_max[p.cell], cmin = op.cell_min[p.cell];
    if (!IsMissing(cmax) && !IsMissing(cmin)) spread = cmax - cmin;
    const float pitch = static_cast<float>(
        std::asin(std::clamp(static_cast<double>(p.nz), 0.0, 1.0)) * kRadToDeg);
    if (!filled.at<uchar>(r, c) || p.h > pix[0]) {
      pix[0] = p.h;
      pix[2] = pitch;
    }
    pix[1] = filled.at<uchar>(r, c) ? std::max(pix[1], spread) : spread;
    filled.at<uchar>(r, c) = 1;
  }
  // Nearest fill: distance transform of the empty pixels with labels of the nearest zero.
  cv::Mat empty_mask = 1 - filled;  // non-zero where empty
  if (cv::countNonZero(empty_mask) > 0) {
    try {
      cv::Mat dist, labels;
      cv::distanceTransform(empty_mask, dist, labels, cv::DIST_L2, cv::DIST_MASK_5,
                            cv::DIST_LABEL_PIXEL);
      // Label of each filled pixel -> its position.
      std::vector<cv::Point> label_pos(static_cast<std::size_t>(rows) * cols + 1);
      for (int r = 0; r < rows; ++r) {
        for (int c = 0; c < cols; ++c) {
          if (filled.at<uchar>(r, c)) label_pos[labels.at<int>(r, c)] = {c, r};
        }
      }
      cv::Mat out = img.clone();
      for (int r = 0; r < rows; ++r) {
        for (int c = 0; c < cols; ++c) {
          if (filled.at<uchar>(r, c)) continue;
          const cv::Point q = label_pos[labels.at<int>(r, c)];
          out.at<cv::Vec3f>(r, c) = img.at<cv::Vec3f>(q.y, q.x);
        }
      }
      img = out;
    } catch (const cv::Exception& e) {
      return absl::InternalError(absl::StrCat("nearest fill failed: ", e.what()));
    }
  }
  return img;
}

absl::Status WriteBirdsEyePng(const cv::Mat& image, const std::string& path) {
  if (image.empty() || image.type() != CV_32FC3) {
    return absl::InvalidArgumentError("WriteBirdsEyePng needs a CV_32FC3 image");
  }
  cv::Mat bgr(image.rows, image.cols, CV_8UC3);
  for (int r = 0; r < image.rows; ++r) {
    for (int c = 0; c < image.cols; ++c) {
      const cv::Vec3f v = image.at<cv::Vec3f>(r, c);
      bgr.at<cv::Vec3b>(r, c) = cv::Vec3b(cv::saturate_cast<uchar>(v[2] / 90.0f * 255.0f),
                                          cv::saturate_cast<uchar>(v[1] / 1.0f * 255.0f),
                                          cv::saturate_cast<uchar>(v[0] / 5.0f * 255.0f));
    }
  }
  try {
    if (!cv::imwrite(path, bgr)) {
      return absl::InternalError(absl::StrCat("cannot write PNG '", path, "'"));
    }
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("cannot write PNG '", path, "': ", e.what()));
  }
  return absl::OkStatus();
}

}  // namespace digmap::classify
