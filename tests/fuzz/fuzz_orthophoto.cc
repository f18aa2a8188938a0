// libFuzzer target: an orthophoto upload (RGB, RGBA, palette) onto a small site.
#include <cstddef>
#include <cstdint>
#include <span>

#include "core/io/dem_reader.h"
#include "tests/fuzz/fuzz_site.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  digmap::io::DemReadOptions options;
  options.max_source_cells = digmap::fuzz::kMaxSourceCells;
  options.max_block_bytes = digmap::fuzz::kMaxBlockBytes;
  (void)digmap::io::ReadOrthophotoFromBuffer(std::span(data, size), digmap::fuzz::Site(48),
                                             options);
  return 0;
}
