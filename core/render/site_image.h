// The semantic-map picture: hillshade of a DEM, class regions, detections, poses and paths.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/common/object_class.h"
#include "core/grid/geometry.h"
#include "core/grid/layer.h"
#include "core/grid/site_grid.h"
#include "core/objects/detection.h"
#include "core/render/render.h"

namespace digmap::render {

struct ClassRegion {
  ObjectClass object_class = ObjectClass::kNoise;
  Polygon outline;
};

struct DrawnPath {
  std::vector<WorldPoint> points;
  Rgb color{0, 230, 80};
  int thickness = 2;
  std::string label;
};

struct SiteImage {
  const SiteGrid* grid = nullptr;    // required
  const Layer* elevation = nullptr;  // required: hillshaded background (NaN black)
  const Layer* surface = nullptr;    // optional: surface classes; road_class cells tinted sand
  float road_class = 1.0f;
  std::vector<ClassRegion> regions;                    // filled translucent, outlined
  const std::vector<Detection>* detections = nullptr;  // boxes in class colours
  std::vector<OrientedBox> poses;                      // suggested vehicle poses (white)
  std::vector<DrawnPath> paths;
  double region_alpha = 0.35;
  bool legend = true;
};

// Renders at one pixel per cell, then shrinks (area interpolation) so that
// width x height <= max_pixels. Returns CV_8UC3 BGR.
[[nodiscard]] cv::Mat RenderSiteImage(const SiteImage& image, std::int64_t max_pixels = 16 << 20);

}  // namespace digmap::render
