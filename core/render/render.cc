// Drawing primitives (OpenCV).
#include "core/render/render.h"

#include <cmath>
#include <fstream>
#include <numbers>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace digmap::render {
namespace {

cv::Scalar Bgr(Rgb c) { return cv::Scalar(c.b, c.g, c.r); }

// Fixed-point shift for sub-pixel drawing.
constexpr int kShift = 4;
constexpr double kScale = 1 << kShift;

cv::Point Fixed(cv::Point2d p) {
  return {static_cast<int>(std::lround(p.x * kScale)), static_cast<int>(std::lround(p.y * kScale))};
}

std::vector<cv::Point> FixedPolyline(const SiteGrid& grid, const std::vector<WorldPoint>& pts) {
  std::vector<cv::Point> out;
  out.reserve(pts.size());
  for (const auto& p : pts) out.push_back(Fixed(ToPixel(grid, p)));
  return out;
}

}  // namespace

Rgb ClassColor(ObjectClass c) {
  switch (c) {
    case ObjectClass::kSediment: return {160, 100, 40};
    case ObjectClass::kBackhoe: return {250, 210, 0};
    case ObjectClass::kDumpTruck: return {230, 30, 30};
    case ObjectClass::kConstructionVehicle: return {255, 130, 0};
    case ObjectClass::kPersonalVehicle: return {40, 110, 240};
    case ObjectClass::kConstructionMaterial: return {150, 60, 200};
    case ObjectClass::kNoise: return {150, 150, 150};
  }
  return {255, 255, 255};
}

cv::Point2d ToPixel(const SiteGrid& grid, WorldPoint p) {
  // Pixel (0, 0)'s top-left corner is the north-west grid corner; centres at +0.5.
  const double col = (p.x - grid.origin_x) / grid.cell_size - 0.5;
  const double row = (grid.origin_y + grid.rows * grid.cell_size - p.y) / grid.cell_size - 0.5;
  return {col, row};
}

cv::Mat Hillshade(const Layer& height, double cell_size) {
  const int rows = height.rows(), cols = height.cols();
  cv::Mat out(rows, cols, CV_8UC3, cv::Scalar(0, 0, 0));
  const double zenith = (90.0 - 45.0) * std::numbers::pi / 180.0;
  const double azimuth = (360.0 - 315.0 + 90.0) * std::numbers::pi / 180.0;  // math convention
  auto h = [&](int r, int c, float fallback) {
    r = std::clamp(r, 0, rows - 1);
    c = std::clamp(c, 0, cols - 1);
    const float v = height.at(r, c);
    return std::isnan(v) ? fallback : v;
  };
  for (int r = 0; r < rows; ++r) {
    auto* px = out.ptr<cv::Vec3b>(r);
    for (int c = 0; c < cols; ++c) {
      const float z = height.at(r, c);
      if (std::isnan(z)) continue;
      const double dzdx = (h(r, c + 1, z) - h(r, c - 1, z)) / (2.0 * cell_size);
      // ESRI convention: dz/dy grows with the row index (southwards).
      const double dzdy = (h(r + 1, c, z) - h(r - 1, c, z)) / (2.0 * cell_size);
      const double slope = std::atan(std::hypot(dzdx, dzdy));
      const double aspect = std::atan2(dzdy, -dzdx);
      double shade = std::cos(zenith) * std::cos(slope) +
                     std::sin(zenith) * std::sin(slope) * std::cos(azimuth - aspect);
      const auto v = static_cast<std::uint8_t>(std::clamp(40.0 + 215.0 * shade, 0.0, 255.0));
      px[c] = cv::Vec3b(v, v, v);
    }
  }
  return out;
}

void DrawPolygon(cv::Mat& image, const SiteGrid& grid, const Polygon& polygon, Rgb color,
                 int thickness, double alpha) {
  if (polygon.size() < 2) return;
  const std::vector<std::vector<cv::Point>> pts = {FixedPolyline(grid, polygon)};
  if (thickness < 0) {
    if (alpha >= 1.0) {
      cv::fillPoly(image, pts, Bgr(color), cv::LINE_AA, kShift);
    } else {
      // Blend only inside the polygon's bounding box: whole-image blends made large
      // previews quadratic in the number of polygons.
      const cv::Rect box = cv::boundingRect(pts[0]);
      const cv::Rect px(box.x >> kShift, box.y >> kShift, (box.width >> kShift) + 2,
                        (box.height >> kShift) + 2);
      const cv::Rect roi = px & cv::Rect(0, 0, image.cols, image.rows);
      if (roi.empty()) return;
      cv::Mat view = image(roi);
      cv::Mat overlay = view.clone();
      std::vector<std::vector<cv::Point>> local = pts;
      for (auto& p : local[0]) p -= cv::Point(roi.x << kShift, roi.y << kShift);
      cv::fillPoly(overlay, local, Bgr(color), cv::LINE_AA, kShift);
      cv::addWeighted(overlay, alpha, view, 1.0 - alpha, 0.0, view);
    }
  } else {
    cv::polylines(image, pts, true, Bgr(color), thickness, cv::LINE_AA, kShift);
  }
}

void DrawCells(cv::Mat& image, const std::vector<CellIndex>& cells, Rgb color, double alpha) {
  const cv::Vec3d c(color.b, color.g, color.r);
  for (const auto& cell : cells) {
    if (cell.row < 0 || cell.row >= image.rows || cell.col < 0 || cell.col >= image.cols) continue;
    auto& px = image.at<cv::Vec3b>(cell.row, cell.col);
    for (int k = 0; k < 3; ++k) {
      px[k] = static_cast<std::uint8_t>(std::lround((1.0 - alpha) * px[k] + alpha * c[k]));
    }
  }
}

void DrawPath(cv::Mat& image, const SiteGrid& grid, const std::vector<WorldPoint>& path, Rgb color,
              int thickness) {
  if (path.size() < 2) return;
  const std::vector<std::vector<cv::Point>> pts = {FixedPolyline(grid, path)};
  cv::polylines(image, pts, false, Bgr(color), thickness, cv::LINE_AA, kShift);
}

void DrawPose(cv::Mat& image, const SiteGrid& grid, const OrientedBox& footprint, Rgb color,
              int thickness) {
  DrawPolygon(image, grid, footprint.ToPolygon(), color, thickness);
  const WorldPoint nose{footprint.center.x + 0.5 * footprint.length * std::cos(footprint.yaw),
                        footprint.center.y + 0.5 * footprint.length * std::sin(footprint.yaw)};
  cv::line(image, Fixed(ToPixel(grid, footprint.center)), Fixed(ToPixel(grid, nose)), Bgr(color),
           thickness, cv::LINE_AA, kShift);
}

void DrawLabel(cv::Mat& image, const SiteGrid& grid, WorldPoint at, const std::string& text,
               Rgb color, double scale) {
  const cv::Point2d p = ToPixel(grid, at);
  cv::putText(image, text, cv::Point(static_cast<int>(p.x), static_cast<int>(p.y)),
              cv::FONT_HERSHEY_SIMPLEX, scale, Bgr(color), 1, cv::LINE_AA);
}

absl::StatusOr<std::vector<std::uint8_t>> EncodePng(const cv::Mat& image) {
  if (image.empty()) return absl::InvalidArgumentError("cannot encode an empty image");
  std::vector<std::uint8_t> bytes;
  try {
    if (!cv::imencode(".png", image, bytes)) return absl::InternalError("PNG encoding failed");
  } catch (const cv::Exception& e) {
    return absl::InternalError(std::string("PNG encoding failed: ") + e.what());
  }
  return bytes;
}

absl::Status WritePng(const cv::Mat& image, const std::string& path) {
  auto bytes = EncodePng(image);
  if (!bytes.ok()) return bytes.status();
  std::ofstream out(path, std::ios::binary);
  if (!out.write(reinterpret_cast<const char*>(bytes->data()), static_cast<std::streamsize>(bytes->size()))) {
    return absl::UnavailableError("cannot write '" + path + "'");
  }
  return absl::OkStatus();
}

}  // namespace digmap::render
