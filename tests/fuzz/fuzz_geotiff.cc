// libFuzzer target: a GeoTIFF DEM upload onto a small site (GTiff driver, warps, checks).
#include <cstddef>
#include <cstdint>
#include <span>

#include "core/io/dem_reader.h"
#include "tests/fuzz/fuzz_site.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  digmap::io::DemReadOptions options;
  options.max_source_cells = digmap::fuzz::kMaxSourceCells;
  options.max_block_bytes = digmap::fuzz::kMaxBlockBytes;
  (void)digmap::io::ReadDemFromBuffer(std::span(data, size), digmap::fuzz::Site(64), options);
  return 0;
}
