// Composition of the semantic-map picture.
#include "core/render/site_image.h"

#include <cmath>
#include <opencv2/imgproc.hpp>

namespace digmap::render {

cv::Mat RenderSiteImage(const SiteImage& in, std::int64_t max_pixels) {
  const SiteGrid& grid = *in.grid;
  cv::Mat img = Hillshade(*in.elevation, grid.cell_size);
  if (in.surface && in.surface->rows() == img.rows && in.surface->cols() == img.cols) {
    // Sand (BGR 90, 190, 230) over the hillshade, 35% opaque: the shading stays readable.
    constexpr float kAlpha = 0.35f;
    const float tint[3] = {90.0f, 190.0f, 230.0f};
    for (int r = 0; r < img.rows; ++r) {
      const float* surface = in.surface->row_ptr(r);
      cv::Vec3b* px = img.ptr<cv::Vec3b>(r);
      for (int c = 0; c < img.cols; ++c) {
        if (surface[c] != in.road_class) continue;
        for (int k = 0; k < 3; ++k) {
          px[c][k] = cv::saturate_cast<std::uint8_t>((1.0f - kAlpha) * px[c][k] + kAlpha * tint[k]);
        }
      }
    }
  }
  for (const auto& r : in.regions) {
    DrawPolygon(img, grid, r.outline, ClassColor(r.object_class), -1, in.region_alpha);
  }
  for (const auto& r : in.regions) DrawPolygon(img, grid, r.outline, ClassColor(r.object_class), 1);
  if (in.detections) {
    for (const auto& d : *in.detections) {
      DrawPolygon(img, grid, d.box.ToPolygon(), ClassColor(d.object_class), 1);
    }
  }
  // Lines scale with the picture so they stay visible after shrinking.
  const double shrink = std::sqrt(static_cast<double>(max_pixels) /
                                  std::max<double>(1.0, static_cast<double>(img.total())));
  const int scale = shrink < 1.0 ? static_cast<int>(std::ceil(1.0 / shrink)) : 1;
  for (const auto& p : in.paths) DrawPath(img, grid, p.points, p.color, p.thickness * scale);
  for (const auto& pose : in.poses) DrawPose(img, grid, pose, {255, 255, 255}, 2 * scale);
  if (shrink < 1.0) {
    cv::Mat small;
    cv::resize(img, small, cv::Size(), shrink, shrink, cv::INTER_AREA);
    img = small;
  }
  if (in.legend) {
    int y = 14;
    for (ObjectClass c : kAllObjectClasses) {
      const Rgb col = ClassColor(c);
      cv::rectangle(img, cv::Rect(6, y - 9, 10, 10), cv::Scalar(col.b, col.g, col.r), cv::FILLED);
      cv::putText(img, std::string(ObjectClassName(c)), cv::Point(20, y), cv::FONT_HERSHEY_SIMPLEX,
                  0.4, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
      y += 14;
    }
    for (const auto& p : in.paths) {
      if (p.label.empty()) continue;
      cv::line(img, cv::Point(6, y - 4), cv::Point(16, y - 4),
               cv::Scalar(p.color.b, p.color.g, p.color.r), 2);
      cv::putText(img, p.label, cv::Point(20, y), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                  cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
      y += 14;
    }
  }
  return img;
}

}  // namespace digmap::render
