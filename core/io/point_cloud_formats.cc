// Pieces shared by the PCD and PLY parsers: sample types, numbers, text headers.
#include "core/io/point_cloud_formats.h"

#include <charconv>
#include <cstring>

#include "absl/strings/str_cat.h"

namespace digmap::io::internal {

const char kLazMessage[] =
    "LAZ (compressed LAS) is not supported: Debian 12 packages no LASzip decompressor "
    "(apt-cache search laszip finds none). Convert it to LAS where one is installed, e.g. "
    "`pdal translate in.laz out.las` (PDAL, conda-forge), `laszip -i in.laz -o out.las` "
    "(LASzip / LAStools), or Python `pip install 'laspy[lazrs]'` and "
    "`laspy.read('in.laz').write('out.las')`, then upload the .las";

int SampleSize(Sample s) {
  switch (s) {
    case Sample::kI8:
    case Sample::kU8:
      return 1;
    case Sample::kI16:
    case Sample::kU16:
      return 2;
    case Sample::kI32:
    case Sample::kU32:
    case Sample::kF32:
      return 4;
    case Sample::kI64:
    case Sample::kU64:
    case Sample::kF64:
      return 8;
  }
  return 1;
}

namespace {
template <typename T>
T Load(const std::uint8_t* p, bool big_endian) {
  std::uint8_t b[sizeof(T)];
  std::memcpy(b, p, sizeof(T));
  if (big_endian) {
    for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
  }
  T v;
  std::memcpy(&v, b, sizeof(T));
  return v;
}
}  // namespace

double ReadSample(const std::uint8_t* p, Sample s, bool be) {
  switch (s) {
    case Sample::kI8:
      return Load<std::int8_t>(p, be);
    case Sample::kU8:
      return Load<std::uint8_t>(p, be);
    case Sample::kI16:
      return Load<std::int16_t>(p, be);
    case Sample::kU16:
      return Load<std::uint16_t>(p, be);
    case Sample::kI32:
      return Load<std::int32_t>(p, be);
    case Sample::kU32:
      return Load<std::uint32_t>(p, be);
    case Sample::kI64:
      return static_cast<double>(Load<std::int64_t>(p, be));
    case Sample::kU64:
      return static_cast<double>(Load<std::uint64_t>(p, be));
    case Sample::kF32:
      return Load<float>(p, be);
    case Sample::kF64:
      return Load<double>(p, be);
  }
  return 0.0;
}

bool ParseNumber(std::string_view text, double* out) {
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), *out);
  return ec == std::errc() && end == text.data() + text.size();
}

absl::StatusOr<TextHeader> SplitHeader(std::span<const std::uint8_t> bytes, std::string_view last,
                                       const std::string& label, std::size_t max_header) {
  TextHeader h;
  const std::size_t limit = std::min(bytes.size(), max_header);
  std::size_t pos = 0;
  while (pos < limit) {
    const void* nl = std::memchr(bytes.data() + pos, '\n', bytes.size() - pos);
    const std::size_t end =
        nl != nullptr
            ? static_cast<std::size_t>(static_cast<const std::uint8_t*>(nl) - bytes.data())
            : bytes.size();
    if (end > limit) break;
    std::string line(reinterpret_cast<const char*>(bytes.data()) + pos, end - pos);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const bool is_last = line.compare(0, last.size(), last.data(), last.size()) == 0;
    h.lines.push_back(std::move(line));
    pos = nl != nullptr ? end + 1 : end;
    if (is_last) {
      h.data_offset = pos;
      return h;
    }
    if (nl == nullptr) break;
  }
  return absl::InvalidArgumentError(absl::StrCat(label, ": header has no '", std::string(last),
                                                 "' line within its first ", max_header, " bytes"));
}

std::vector<std::string_view> Tokens(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    std::size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t' && line[j] != '\r') ++j;
    if (j > i) out.push_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

}  // namespace digmap::io::internal
