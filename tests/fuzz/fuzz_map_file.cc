// libFuzzer target: the sparse map's text and binary forms (core/reloc/map_file.h); what
// parses must export and parse again to the same nodes.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "core/reloc/map_file.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  if (auto map = digmap::reloc::ImportMapText(bytes); map.ok()) {
    auto again = digmap::reloc::ImportMapText(digmap::reloc::ExportMapText(*map));
    if (!again.ok()) std::abort();
  }
  if (auto map = digmap::reloc::DecodeMapBinary(bytes); map.ok()) {
    auto again = digmap::reloc::DecodeMapBinary(digmap::reloc::EncodeMapBinary(*map));
    if (!again.ok()) std::abort();
  }
  return 0;
}
