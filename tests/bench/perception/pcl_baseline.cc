// The only translation unit of the benchmark that includes PCL.
#include "tests/bench/perception/pcl_baseline.h"

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/segmentation/approximate_progressive_morphological_filter.h>

namespace digmap::bench {

std::vector<std::uint8_t> RunApmf(const Layer& surface, const ApmfParams& params) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  std::vector<std::int64_t> cell_of_point;
  const int rows = surface.rows(), cols = surface.cols();
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const float z = surface.at(r, c);
      if (IsMissing(z)) continue;
      cloud->push_back(pcl::PointXYZ(static_cast<float>((c + 0.5) * params.cell_size),
                                     static_cast<float>((rows - r - 0.5) * params.cell_size), z));
      cell_of_point.push_back(static_cast<std::int64_t>(r) * cols + c);
    }
  }
  pcl::ApproximateProgressiveMorphologicalFilter<pcl::PointXYZ> apmf;
  apmf.setInputCloud(cloud);
  apmf.setCellSize(static_cast<float>(params.cell_size));
  apmf.setBase(2.0f);
  apmf.setExponential(true);
  apmf.setMaxWindowSize(params.max_window_cells);
  apmf.setSlope(params.slope);
  apmf.setInitialDistance(params.initial_distance);
  apmf.setMaxDistance(params.max_distance);
  apmf.setNumberOfThreads(1);
  pcl::Indices ground;
  apmf.extract(ground);
  std::vector<std::uint8_t> mask(static_cast<std::size_t>(rows) * cols, 0);
  for (const auto i : ground) mask[cell_of_point[i]] = 1;
  return mask;
}

}  // namespace digmap::bench
