// The bird's-eye 3-channel image of one object (paper III-D 2), for a CNN classifier.
#pragma once

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/classify/features.h"
#include "opencv2/core.hpp"

namespace digmap::classify {

struct BirdsEyeParams {
  int size_px = 0;  // 0: one pixel per cell of the aligned extent; > 0: a size x size image
                    // with the object scaled to fit (aspect kept, centred)
  [[nodiscard]] absl::Status Validate() const;
};

// CV_32FC3 image in the object's aligned frame (columns along +u, rows along -v, so row 0
// is the +v side). Channels:
//   0: max height above ground of the points in the pixel [m];
//   1: max height spread within a cell (max - min of its height values) [m] (0 where the
//      cell has one value, as on the alternate rows of a 3-band DEM);
//   2: pitch of the highest point's normal, asin(nz) [deg] (90 = flat).
// Pixels that no point falls in take the values of the nearest filled pixel (L2).
// An object without points gives a 1 x 1 zero image. INVALID_ARGUMENT for bad params.
[[nodiscard]] absl::StatusOr<cv::Mat> BirdsEyeImage(const ObjectPoints& points,
                                                    const BirdsEyeParams& params = {});

// Writes `image` (from BirdsEyeImage) as an 8-bit PNG for inspection: R = channel 0 scaled
// 0..5 m, G = channel 1 scaled 0..1 m, B = channel 2 scaled 0..90 deg. INTERNAL with the
// path when the write fails.
[[nodiscard]] absl::Status WriteBirdsEyePng(const cv::Mat& image, const std::string& path);

}  // namespace digmap::classify
