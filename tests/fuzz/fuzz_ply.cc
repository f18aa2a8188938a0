// libFuzzer target: a PLY point-cloud upload rasterized onto a small site.
#include <cstddef>
#include <cstdint>
#include <span>

#include "core/io/point_cloud.h"
#include "tests/fuzz/fuzz_site.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  digmap::io::PointCloudOptions options;
  options.max_points = digmap::fuzz::kMaxPoints;
  options.min_site_coverage = 0.0;
  (void)digmap::io::ReadPointCloudFromBuffer(
      std::span(data, size), digmap::io::PointCloudFormat::kPly, digmap::fuzz::Site(32), options);
  return 0;
}
