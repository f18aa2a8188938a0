// Drawing primitives for site pictures: hillshade, class colours, polygons, paths, poses.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "absl/status/statusor.h"
#include "core/common/object_class.h"
#include "core/grid/geometry.h"
#include "core/grid/layer.h"
#include "core/grid/site_grid.h"

namespace digmap::render {

struct Rgb {
  std::uint8_t r = 0;
  std::uint8_t g = 0;
  std::uint8_t b = 0;
};

// The paper's Fig. 1 palette: sediment brown, backhoe yellow, dump truck red, construction
// vehicle orange, personal vehicle blue, construction material purple, noise grey.
[[nodiscard]] Rgb ClassColor(ObjectClass c);

// Grey hillshade of `height` (azimuth 315 deg, altitude 45 deg), CV_8UC3 BGR with one pixel
// per cell (row 0 = north). NaN cells are black. `cell_size` [m] scales the slopes.
[[nodiscard]] cv::Mat Hillshade(const Layer& height, double cell_size);

// Polygon outline (`thickness` >= 1 pixels) or filled (`thickness` < 0) in world coordinates.
// `alpha` < 1 blends a fill with the image underneath.
void DrawPolygon(cv::Mat& image, const SiteGrid& grid, const Polygon& polygon, Rgb color,
                 int thickness, double alpha = 1.0);

// Cells blended with `color` at `alpha`.
void DrawCells(cv::Mat& image, const std::vector<CellIndex>& cells, Rgb color, double alpha);

// A polyline through world points.
void DrawPath(cv::Mat& image, const SiteGrid& grid, const std::vector<WorldPoint>& path, Rgb color,
              int thickness);

// A vehicle footprint (oriented box outline) with a heading tick.
void DrawPose(cv::Mat& image, const SiteGrid& grid, const OrientedBox& footprint, Rgb color,
              int thickness);

// A text label at a world position.
void DrawLabel(cv::Mat& image, const SiteGrid& grid, WorldPoint at, const std::string& text,
               Rgb color, double scale = 0.4);

// PNG encoding. INTERNAL when OpenCV fails, INVALID_ARGUMENT for an empty image.
[[nodiscard]] absl::StatusOr<std::vector<std::uint8_t>> EncodePng(const cv::Mat& image);
[[nodiscard]] absl::Status WritePng(const cv::Mat& image, const std::string& path);

// Pixel position of a world point (column, row), sub-pixel.
[[nodiscard]] cv::Point2d ToPixel(const SiteGrid& grid, WorldPoint p);

}  // namespace digmap::render
