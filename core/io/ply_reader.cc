// PLY (Stanford): ascii, binary_little_endian and binary_big_endian; the vertex element's
// x, y, z; other elements skipped; the CRS from a "comment crs ..." line (digmap's export).
#include <algorithm>
#include <string>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/io/point_cloud_formats.h"

namespace digmap::io::internal {
namespace {

struct PlyProperty {
  std::string name;
  Sample type = Sample::kF32;
  bool is_list = false;
  Sample count_type = Sample::kU8;  // lists only
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> props;
};

absl::StatusOr<Sample> PlyType(std::string_view name, const std::string& label) {
  static const std::pair<const char*, Sample> kTypes[] = {
      {"char", Sample::kI8},     {"int8", Sample::kI8},     {"uchar", Sample::kU8},
      {"uint8", Sample::kU8},    {"short", Sample::kI16},   {"int16", Sample::kI16},
      {"ushort", Sample::kU16},  {"uint16", Sample::kU16},  {"int", Sample::kI32},
      {"int32", Sample::kI32},   {"uint", Sample::kU32},    {"uint32", Sample::kU32},
      {"float", Sample::kF32},   {"float32", Sample::kF32}, {"double", Sample::kF64},
      {"float64", Sample::kF64},
  };
  for (const auto& [n, s] : kTypes)
    if (name == n) return s;
  return absl::InvalidArgumentError(
      absl::StrCat(label, ": PLY property type '", std::string(name.substr(0, 20)), "' unknown"));
}

enum class PlyFormat { kAscii, kLittle, kBig };

// Skips one binary record of `e` at `pos`; false when it runs past `size`.
bool SkipBinaryRecord(const PlyElement& e, const std::uint8_t* data, std::size_t size,
                      bool big_endian, std::size_t* pos) {
  for (const PlyProperty& p : e.props) {
    if (!p.is_list) {
      *pos += SampleSize(p.type);
      if (*pos > size) return false;
      continue;
    }
    const std::size_t cs = SampleSize(p.count_type);
    if (*pos + cs > size) return false;
    const double n = ReadSample(data + *pos, p.count_type, big_endian);
    *pos += cs;
    if (!(n >= 0) || n > static_cast<double>(size)) return false;
    const std::size_t bytes = static_cast<std::size_t>(n) * SampleSize(p.type);
    if (bytes > size - *pos) return false;
    *pos += bytes;
  }
  return true;
}

}  // namespace

absl::Status ReadPly(std::span<const std::uint8_t> bytes, const std::string& label,
                     std::int64_t max_points, PointSink& sink) {
  if (bytes.empty()) return absl::InvalidArgumentError(absl::StrCat(label, ": empty file"));
  if (bytes.size() < 4 || std::string_view(reinterpret_cast<const char*>(bytes.data()), 3) != "ply")
    return absl::InvalidArgumentError(absl::StrCat(label, ": not a PLY file"));
  DIGMAP_ASSIGN_OR_RETURN(TextHeader header, SplitHeader(bytes, "end_header", label));
  std::vector<PlyElement> elements;
  std::string crs;
  bool has_format = false;
  PlyFormat format = PlyFormat::kAscii;
  for (std::size_t li = 1; li < header.lines.size(); ++li) {
    const std::string& line = header.lines[li];
    const auto t = Tokens(line);
    if (t.empty()) continue;
    if (t[0] == "comment") {
      // "comment crs EPSG:6677" (or "comment crs: ...").
      if (t.size() >= 3 && (t[1] == "crs" || t[1] == "crs:" || t[1] == "CRS" || t[1] == "CRS:"))
        crs = std::string(absl::StripAsciiWhitespace(
            line.substr(static_cast<std::size_t>(t[2].data() - line.data()))));
      continue;
    }
    if (t[0] == "obj_info" || t[0] == "end_header") continue;
    if (t[0] == "format") {
      if (t.size() != 3) return absl::InvalidArgumentError(absl::StrCat(label, ": bad PLY format"));
      if (t[1] == "ascii") {
        format = PlyFormat::kAscii;
      } else if (t[1] == "binary_little_endian") {
        format = PlyFormat::kLittle;
      } else if (t[1] == "binary_big_endian") {
        format = PlyFormat::kBig;
      } else {
        return absl::InvalidArgumentError(
            absl::StrCat(label, ": PLY format '", std::string(t[1].substr(0, 30)), "' unknown"));
      }
      has_format = true;
    } else if (t[0] == "element") {
      std::uint64_t n = 0;
      if (t.size() != 3 || !absl::SimpleAtoi(absl::string_view(t[2].data(), t[2].size()), &n))
        return absl::InvalidArgumentError(absl::StrCat(label, ": bad PLY element line"));
      if (elements.size() >= 64)
        return absl::InvalidArgumentError(absl::StrCat(label, ": more than 64 PLY elements"));
      elements.push_back({std::string(t[1]), n, {}});
    } else if (t[0] == "property") {
      if (elements.empty() || elements.back().props.size() >= 1024)
        return absl::InvalidArgumentError(absl::StrCat(label, ": bad PLY property line"));
      PlyProperty p;
      if (t.size() == 5 && t[1] == "list") {
        p.is_list = true;
        DIGMAP_ASSIGN_OR_RETURN(p.count_type, PlyType(t[2], label));
        DIGMAP_ASSIGN_OR_RETURN(p.type, PlyType(t[3], label));
        p.name = std::string(t[4]);
      } else if (t.size() == 3) {
        DIGMAP_ASSIGN_OR_RETURN(p.type, PlyType(t[1], label));
        p.name = std::string(t[2]);
      } else {
        return absl::InvalidArgumentError(absl::StrCat(label, ": bad PLY property line"));
      }
      elements.back().props.push_back(std::move(p));
    } else {
      return absl::InvalidArgumentError(absl::StrCat(label, ": unknown PLY header keyword '",
                                                     std::string(t[0].substr(0, 30)), "'"));
    }
  }
  if (!has_format) return absl::InvalidArgumentError(absl::StrCat(label, ": PLY has no format"));
  std::size_t vi = elements.size();
  for (std::size_t i = 0; i < elements.size(); ++i)
    if (elements[i].name == "vertex") {
      vi = i;
      break;
    }
  if (vi == elements.size())
    return absl::InvalidArgumentError(absl::StrCat(label, ": PLY has no vertex element"));
  const PlyElement& vertex = elements[vi];
  int axis[3] = {-1, -1, -1};
  for (std::size_t p = 0; p < vertex.props.size(); ++p) {
    for (int a = 0; a < 3; ++a)
      if (vertex.props[p].name == std::string(1, static_cast<char>('x' + a)) && axis[a] < 0)
        axis[a] = static_cast<int>(p);
  }
  for (int a = 0; a < 3; ++a) {
    if (axis[a] < 0 || vertex.props[axis[a]].is_list)
      return absl::InvalidArgumentError(absl::StrCat(label, ": PLY vertex lacks x/y/z"));
  }
  const std::uint64_t points = vertex.count;
  if (points == 0) return absl::InvalidArgumentError(absl::StrCat(label, ": PLY has no points"));
  if (points > static_cast<std::uint64_t>(max_points)) {
    return absl::ResourceExhaustedError(
        absl::StrCat(label, ": ", points, " points exceed max_points ", max_points));
  }
  const std::uint8_t* data = bytes.data() + header.data_offset;
  const std::size_t size = bytes.size() - header.data_offset;
  auto truncated = [&](const PlyElement& e) {
    return absl::InvalidArgumentError(absl::StrCat(label, ": PLY truncated in element '", e.name,
                                                   "' (", e.count, " declared, ", size,
                                                   " bytes of data)"));
  };
  if (format == PlyFormat::kAscii) {
    // One line per record, each value at least one character and a separator.
    for (std::size_t i = 0; i <= vi; ++i) {
      if (elements[i].count > (size + 1) / 2) return truncated(elements[i]);
    }
    if (points > (size + 1) / (2 * vertex.props.size())) return truncated(vertex);
    std::string_view text(reinterpret_cast<const char*>(data), size);
    auto next_line = [&]() -> std::string_view {
      while (!text.empty()) {
        const std::size_t nl = text.find('\n');
        const std::string_view line = text.substr(0, nl);
        text = nl == std::string_view::npos ? std::string_view() : text.substr(nl + 1);
        if (!Tokens(line).empty()) return line;
      }
      return {};
    };
    for (std::size_t i = 0; i < vi; ++i) {
      for (std::uint64_t r = 0; r < elements[i].count; ++r)
        if (next_line().empty()) return truncated(elements[i]);
    }
    DIGMAP_RETURN_IF_ERROR(sink.Begin({crs, points}));
    PointBatcher out(sink);
    const bool simple = std::none_of(vertex.props.begin(), vertex.props.end(),
                                     [](const PlyProperty& p) { return p.is_list; });
    for (std::uint64_t r = 0; r < points; ++r) {
      const std::string_view line = next_line();
      if (line.empty()) return truncated(vertex);
      const auto t = Tokens(line);
      if (simple && t.size() != vertex.props.size()) {
        return absl::InvalidArgumentError(absl::StrCat(label, ": PLY vertex ", r + 1, " has ",
                                                       t.size(), " values, not ",
                                                       vertex.props.size()));
      }
      // Token index of each property (lists take 1 + n tokens).
      double v[3] = {0, 0, 0};
      std::size_t k = 0;
      for (std::size_t p = 0; p < vertex.props.size(); ++p) {
        if (k >= t.size()) return truncated(vertex);
        if (vertex.props[p].is_list) {
          double n = 0;
          if (!ParseNumber(t[k], &n) || !(n >= 0) || n > static_cast<double>(t.size()))
            return absl::InvalidArgumentError(
                absl::StrCat(label, ": PLY vertex ", r + 1, ": bad list"));
          k += 1 + static_cast<std::size_t>(n);
          continue;
        }
        for (int a = 0; a < 3; ++a) {
          if (static_cast<int>(p) == axis[a] && !ParseNumber(t[k], &v[a]))
            return absl::InvalidArgumentError(
                absl::StrCat(label, ": PLY vertex ", r + 1, ": bad number"));
        }
        ++k;
      }
      DIGMAP_RETURN_IF_ERROR(out.Push(v[0], v[1], v[2]));
    }
    return out.Flush();
  }
  const bool big = format == PlyFormat::kBig;
  std::size_t pos = 0;
  for (std::size_t i = 0; i < vi; ++i) {
    const PlyElement& e = elements[i];
    // Each record takes at least one byte (props >= 1) or none (an element without props).
    if (e.props.empty()) continue;
    if (e.count > size - pos) return truncated(e);
    for (std::uint64_t r = 0; r < e.count; ++r)
      if (!SkipBinaryRecord(e, data, size, big, &pos)) return truncated(e);
  }
  std::size_t offsets[3] = {0, 0, 0}, record = 0;
  bool fixed = true;
  for (std::size_t p = 0; p < vertex.props.size(); ++p) {
    for (int a = 0; a < 3; ++a)
      if (static_cast<int>(p) == axis[a]) offsets[a] = record;
    if (vertex.props[p].is_list) fixed = false;
    record +=
        SampleSize(vertex.props[p].is_list ? vertex.props[p].count_type : vertex.props[p].type);
  }
  if (points > (size - pos) / record) return truncated(vertex);  // a lower bound per record
  DIGMAP_RETURN_IF_ERROR(sink.Begin({crs, points}));
  PointBatcher out(sink);
  for (std::uint64_t r = 0; r < points; ++r) {
    const std::uint8_t* p = data + pos;
    if (!fixed) {
      // Offsets of x/y/z move with the lists before them: walk the record.
      std::size_t q = pos;
      double v[3] = {0, 0, 0};
      for (std::size_t k = 0; k < vertex.props.size(); ++k) {
        const PlyProperty& prop = vertex.props[k];
        if (prop.is_list) {
          PlyElement one{"", 1, {prop}};
          if (!SkipBinaryRecord(one, data, size, big, &q)) return truncated(vertex);
          continue;
        }
        if (q + SampleSize(prop.type) > size) return truncated(vertex);
        for (int a = 0; a < 3; ++a)
          if (static_cast<int>(k) == axis[a]) v[a] = ReadSample(data + q, prop.type, big);
        q += SampleSize(prop.type);
      }
      pos = q;
      DIGMAP_RETURN_IF_ERROR(out.Push(v[0], v[1], v[2]));
      continue;
    }
    DIGMAP_RETURN_IF_ERROR(out.Push(ReadSample(p + offsets[0], vertex.props[axis[0]].type, big),
                                    ReadSample(p + offsets[1], vertex.props[axis[1]].type, big),
                                    ReadSample(p + offsets[2], vertex.props[axis[2]].type, big)));
    pos += record;
  }
  return out.Flush();
}

}  // namespace digmap::io::internal
