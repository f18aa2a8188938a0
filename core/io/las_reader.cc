// LAS 1.2-1.4 (ASPRS), uncompressed, point formats 0-10; the CRS from its GeoTIFF-key or WKT
// variable-length record.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/io/point_cloud_formats.h"

namespace digmap::io::internal {
namespace {

template <typename T>
T Le(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));  // LAS is little-endian; so are the supported hosts
  return v;
}

// Minimum record length of LAS point formats 0-10.
constexpr int kLasMinRecord[11] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};

// The CRS from the VLRs between the header and the points: OGC WKT (record 2112) or the
// GeoKeyDirectory's ProjectedCSTypeGeoKey / GeographicTypeGeoKey (record 34735) as "EPSG:n".
std::string LasCrs(std::span<const std::uint8_t> bytes, std::size_t header_size,
                   std::uint32_t num_vlrs, std::size_t data_offset) {
  std::string epsg;
  std::size_t pos = header_size;
  for (std::uint32_t i = 0; i < num_vlrs && i < 1024; ++i) {
    if (pos + 54 > data_offset || pos + 54 > bytes.size()) break;
    const std::uint8_t* v = bytes.data() + pos;
    const std::string user(reinterpret_cast<const char*>(v + 2),
                           strnlen(reinterpret_cast<const char*>(v + 2), 16));
    const std::uint16_t record = Le<std::uint16_t>(v + 18);
    const std::uint16_t length = Le<std::uint16_t>(v + 20);
    const std::size_t body = pos + 54;
    if (body + length > bytes.size()) break;
    if (user == "LASF_Projection" && record == 2112 && length > 0) {
      const char* w = reinterpret_cast<const char*>(bytes.data() + body);
      return std::string(w, strnlen(w, length));
    }
    if (user == "LASF_Projection" && record == 34735 && length >= 8) {
      const std::uint8_t* k = bytes.data() + body;
      const std::uint16_t keys = Le<std::uint16_t>(k + 6);
      for (std::uint16_t j = 0; j < keys && 8 + 8 * (j + 1) <= length; ++j) {
        const std::uint8_t* e = k + 8 + 8 * j;
        const std::uint16_t id = Le<std::uint16_t>(e), location = Le<std::uint16_t>(e + 2);
        const std::uint16_t value = Le<std::uint16_t>(e + 6);
        if (location == 0 && value > 0 && value < 32767 &&
            (id == 3072 || (id == 2048 && epsg.empty())))
          epsg = absl::StrCat("EPSG:", value);
      }
    }
    pos = body + length;
  }
  return epsg;
}

}  // namespace

absl::Status ReadLas(std::span<const std::uint8_t> bytes, const std::string& label,
                     std::int64_t max_points, PointSink& sink) {
  if (bytes.empty()) return absl::InvalidArgumentError(absl::StrCat(label, ": empty file"));
  std::uint8_t h[375] = {};
  const std::size_t head = std::min<std::size_t>(375, bytes.size());
  if (head < 227 || std::memcmp(bytes.data(), "LASF", 4) != 0)
    return absl::InvalidArgumentError(absl::StrCat(label, ": not a LAS file"));
  std::memcpy(h, bytes.data(), head);
  const int major = h[24], minor = h[25];
  const std::uint8_t format_byte = h[104];
  if (format_byte & 0xC0) return absl::UnimplementedError(absl::StrCat(label, ": ", kLazMessage));
  if (major != 1 || minor < 2 || minor > 4) {
    return absl::UnimplementedError(
        absl::StrCat(label, ": LAS ", major, ".", minor, " not supported (1.2-1.4 are)"));
  }
  const std::uint16_t header_size = Le<std::uint16_t>(h + 94);
  const std::uint32_t data_offset = Le<std::uint32_t>(h + 96);
  const std::uint32_t num_vlrs = Le<std::uint32_t>(h + 100);
  const std::uint16_t record_len = Le<std::uint16_t>(h + 105);
  std::uint64_t count = Le<std::uint32_t>(h + 107);
  const int format = format_byte & 0x3F;
  if (format > 10)
    return absl::InvalidArgumentError(absl::StrCat(label, ": unknown LAS point format ", format));
  if (record_len < kLasMinRecord[format]) {
    return absl::InvalidArgumentError(absl::StrCat(label, ": record length ", record_len,
                                                   " too short for point format ", format));
  }
  if (minor == 4) {
    if (header_size < 375 || head < 375)
      return absl::InvalidArgumentError(absl::StrCat(label, ": LAS 1.4 header truncated"));
    const std::uint64_t count14 = Le<std::uint64_t>(h + 247);
    if (count14 != 0 || format >= 6) count = count14;
  }
  const double sx = Le<double>(h + 131), sy = Le<double>(h + 139), sz = Le<double>(h + 147);
  const double ox = Le<double>(h + 155), oy = Le<double>(h + 163), oz = Le<double>(h + 171);
  if (!(sx != 0 && sy != 0 && sz != 0) || !std::isfinite(sx + sy + sz + ox + oy + oz))
    return absl::InvalidArgumentError(absl::StrCat(label, ": bad LAS scale/offset"));
  if (count == 0) return absl::InvalidArgumentError(absl::StrCat(label, ": LAS has no points"));
  if (data_offset < header_size || data_offset > bytes.size() ||
      (bytes.size() - data_offset) / record_len < count) {
    return absl::InvalidArgumentError(absl::StrCat(label, ": LAS point data truncated (", count,
                                                   " points of ", record_len, " bytes announced)"));
  }
  if (count > static_cast<std::uint64_t>(max_points)) {
    return absl::ResourceExhaustedError(
        absl::StrCat(label, ": ", count, " points exceed max_points ", max_points));
  }
  DIGMAP_RETURN_IF_ERROR(sink.Begin({LasCrs(bytes, header_size, num_vlrs, data_offset), count}));
  PointBatcher out(sink);
  const std::uint8_t* base = bytes.data() + data_offset;
  for (std::uint64_t i = 0; i < count; ++i) {
    const std::uint8_t* p = base + i * record_len;
    DIGMAP_RETURN_IF_ERROR(out.Push(Le<std::int32_t>(p) * sx + ox,
                                    Le<std::int32_t>(p + 4) * sy + oy,
                                    Le<std::int32_t>(p + 8) * sz + oz));
  }
  return out.Flush();
}

}  // namespace digmap::io::internal
