// PCD (PCL's format, v0.5-0.7): ascii, binary and binary_compressed (LZF) data.
#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/io/point_cloud_formats.h"

namespace digmap::io::internal {
namespace {

struct PcdField {
  std::string name;
  Sample type = Sample::kF32;
  int size = 4;
  int count = 1;
  std::size_t offset = 0;  // in a binary record
  std::size_t token = 0;   // index of its first value in an ascii record
};

absl::StatusOr<Sample> PcdType(char type, int size, const std::string& label) {
  switch (type) {
    case 'F':
      if (size == 4) return Sample::kF32;
      if (size == 8) return Sample::kF64;
      break;
    case 'I':
      if (size == 1) return Sample::kI8;
      if (size == 2) return Sample::kI16;
      if (size == 4) return Sample::kI32;
      if (size == 8) return Sample::kI64;
      break;
    case 'U':
      if (size == 1) return Sample::kU8;
      if (size == 2) return Sample::kU16;
      if (size == 4) return Sample::kU32;
      if (size == 8) return Sample::kU64;
      break;
    default:
      break;
  }
  return absl::InvalidArgumentError(
      absl::StrCat(label, ": PCD field type ", std::string(1, type), size, " unknown"));
}

// LZF decompression (liblzf's format, as PCL writes binary_compressed). False on any
// malformed input; never writes past `out`'s size.
bool LzfDecompress(const std::uint8_t* in, std::size_t in_len, std::uint8_t* out,
                   std::size_t out_len) {
  std::size_t ip = 0, op = 0;
  while (ip < in_len) {
    const unsigned ctrl = in[ip++];
    if (ctrl < 32) {  // literal run of ctrl + 1 bytes
      const std::size_t len = ctrl + 1;
      if (ip + len > in_len || op + len > out_len) return false;
      std::memcpy(out + op, in + ip, len);
      ip += len;
      op += len;
    } else {  // back reference
      std::size_t len = ctrl >> 5;
      if (len == 7) {
        if (ip >= in_len) return false;
        len += in[ip++];
      }
      len += 2;
      if (ip >= in_len) return false;
      const std::size_t back = ((ctrl & 0x1f) << 8) + in[ip++] + 1;
      if (back > op || op + len > out_len) return false;
      for (std::size_t i = 0; i < len; ++i, ++op) out[op] = out[op - back];  // may overlap
    }
  }
  return op == out_len;
}

}  // namespace

absl::Status ReadPcd(std::span<const std::uint8_t> bytes, const std::string& label,
                     std::int64_t max_points, PointSink& sink) {
  if (bytes.empty()) return absl::InvalidArgumentError(absl::StrCat(label, ": empty file"));
  DIGMAP_ASSIGN_OR_RETURN(TextHeader header, SplitHeader(bytes, "DATA", label));
  std::vector<PcdField> fields;
  std::vector<int> sizes, counts;
  std::vector<char> types;
  std::uint64_t width = 0, height = 1, points = 0;
  bool has_points = false, has_width = false;
  std::string data;
  for (const std::string& line : header.lines) {
    const auto t = Tokens(line);
    if (t.empty() || t[0].front() == '#') continue;
    const std::string key = absl::AsciiStrToUpper(std::string(t[0]));
    auto numbers = [&](std::vector<int>& out) -> absl::Status {
      out.clear();
      for (std::size_t i = 1; i < t.size(); ++i) {
        int v = 0;
        if (!absl::SimpleAtoi(absl::string_view(t[i].data(), t[i].size()), &v) || v < 1 ||
            v > 1 << 20)
          return absl::InvalidArgumentError(absl::StrCat(label, ": bad PCD ", key, " value"));
        out.push_back(v);
      }
      return absl::OkStatus();
    };
    auto count = [&](std::uint64_t* out) -> absl::Status {
      if (t.size() != 2 || !absl::SimpleAtoi(absl::string_view(t[1].data(), t[1].size()), out))
        return absl::InvalidArgumentError(absl::StrCat(label, ": bad PCD ", key, " line"));
      return absl::OkStatus();
    };
    if (key == "FIELDS" || key == "COLUMNS") {
      fields.clear();
      if (t.size() > 1025)
        return absl::InvalidArgumentError(absl::StrCat(label, ": more than 1024 PCD fields"));
      for (std::size_t i = 1; i < t.size(); ++i) fields.push_back({std::string(t[i])});
    } else if (key == "SIZE") {
      DIGMAP_RETURN_IF_ERROR(numbers(sizes));
    } else if (key == "COUNT") {
      DIGMAP_RETURN_IF_ERROR(numbers(counts));
    } else if (key == "TYPE") {
      types.clear();
      for (std::size_t i = 1; i < t.size(); ++i) {
        if (t[i].size() != 1)
          return absl::InvalidArgumentError(absl::StrCat(label, ": bad PCD TYPE value"));
        types.push_back(static_cast<char>(std::toupper(static_cast<unsigned char>(t[i][0]))));
      }
    } else if (key == "WIDTH") {
      DIGMAP_RETURN_IF_ERROR(count(&width));
      has_width = true;
    } else if (key == "HEIGHT") {
      DIGMAP_RETURN_IF_ERROR(count(&height));
    } else if (key == "POINTS") {
      DIGMAP_RETURN_IF_ERROR(count(&points));
      has_points = true;
    } else if (key == "DATA") {
      data = t.size() >= 2 ? absl::AsciiStrToLower(std::string(t[1])) : "";
    }
  }
  if (fields.empty()) return absl::InvalidArgumentError(absl::StrCat(label, ": PCD has no FIELDS"));
  if (sizes.size() != fields.size() || types.size() != fields.size())
    return absl::InvalidArgumentError(
        absl::StrCat(label, ": PCD SIZE/TYPE do not match FIELDS (", fields.size(), " fields)"));
  if (counts.empty()) counts.assign(fields.size(), 1);
  if (counts.size() != fields.size())
    return absl::InvalidArgumentError(absl::StrCat(label, ": PCD COUNT does not match FIELDS"));
  if (!has_width && !has_points)
    return absl::InvalidArgumentError(absl::StrCat(label, ": PCD has neither WIDTH nor POINTS"));
  if (!has_points) points = width * height;
  if (has_width && (height == 0 || width > points || width * height != points)) {
    return absl::InvalidArgumentError(absl::StrCat(label, ": PCD WIDTH x HEIGHT (", width, " x ",
                                                   height, ") differs from POINTS ", points));
  }
  std::size_t step = 0, tokens = 0;
  const PcdField* xyz[3] = {nullptr, nullptr, nullptr};
  for (std::size_t i = 0; i < fields.size(); ++i) {
    PcdField& f = fields[i];
    DIGMAP_ASSIGN_OR_RETURN(f.type, PcdType(types[i], sizes[i], label));
    f.size = sizes[i];
    f.count = counts[i];
    f.offset = step;
    f.token = tokens;
    step += static_cast<std::size_t>(f.size) * f.count;
    tokens += f.count;
    for (int a = 0; a < 3; ++a) {
      if (f.name == std::string(1, static_cast<char>('x' + a)) && xyz[a] == nullptr) xyz[a] = &f;
    }
  }
  for (const PcdField* f : xyz) {
    if (f == nullptr || f->count != 1)
      return absl::InvalidArgumentError(absl::StrCat(label, ": PCD lacks x/y/z fields"));
  }
  if (points == 0) return absl::InvalidArgumentError(absl::StrCat(label, ": PCD has no points"));
  if (points > static_cast<std::uint64_t>(max_points)) {
    return absl::ResourceExhaustedError(
        absl::StrCat(label, ": ", points, " points exceed max_points ", max_points));
  }
  const std::span<const std::uint8_t> body = bytes.subspan(header.data_offset);
  DIGMAP_RETURN_IF_ERROR(sink.Begin({"", points}));
  PointBatcher out(sink);
  if (data == "ascii") {
    // Each value takes at least one character and one separator.
    if (points > (body.size() + 1) / (2 * tokens)) {
      return absl::InvalidArgumentError(absl::StrCat(label, ": PCD declares ", points,
                                                     " points but has only ", body.size(),
                                                     " bytes of ascii data"));
    }
    std::string_view text(reinterpret_cast<const char*>(body.data()), body.size());
    std::uint64_t done = 0;
    while (done < points && !text.empty()) {
      const std::size_t nl = text.find('\n');
      const std::string_view line = text.substr(0, nl);
      text = nl == std::string_view::npos ? std::string_view() : text.substr(nl + 1);
      const auto t = Tokens(line);
      if (t.empty()) continue;
      if (t.size() != tokens) {
        return absl::InvalidArgumentError(absl::StrCat(label, ": PCD point ", done + 1, " has ",
                                                       t.size(), " values, not ", tokens));
      }
      double v[3];
      for (int a = 0; a < 3; ++a) {
        if (!ParseNumber(t[xyz[a]->token], &v[a])) {
          return absl::InvalidArgumentError(
              absl::StrCat(label, ": PCD point ", done + 1, ": bad number"));
        }
      }
      DIGMAP_RETURN_IF_ERROR(out.Push(v[0], v[1], v[2]));
      ++done;
    }
    if (done < points) {
      return absl::InvalidArgumentError(
          absl::StrCat(label, ": PCD truncated: ", done, " of ", points, " points"));
    }
    return out.Flush();
  }
  if (data == "binary") {
    if (points > body.size() / step) {
      return absl::InvalidArgumentError(absl::StrCat(label, ": PCD truncated: ", points,
                                                     " points of ", step, " bytes declared, ",
                                                     body.size(), " bytes present"));
    }
    for (std::uint64_t i = 0; i < points; ++i) {
      const std::uint8_t* p = body.data() + i * step;
      DIGMAP_RETURN_IF_ERROR(out.Push(ReadSample(p + xyz[0]->offset, xyz[0]->type),
                                      ReadSample(p + xyz[1]->offset, xyz[1]->type),
                                      ReadSample(p + xyz[2]->offset, xyz[2]->type)));
    }
    return out.Flush();
  }
  if (data == "binary_compressed") {
    if (body.size() < 8)
      return absl::InvalidArgumentError(absl::StrCat(label, ": PCD compressed data truncated"));
    std::uint32_t packed = 0, unpacked = 0;
    std::memcpy(&packed, body.data(), 4);
    std::memcpy(&unpacked, body.data() + 4, 4);
    // LZF expands at most 264 bytes per 3-byte back reference: 88:1.
    if (packed > body.size() - 8 || unpacked % step != 0 || unpacked / step != points ||
        unpacked > static_cast<std::uint64_t>(packed) * 88 + 64) {
      return absl::InvalidArgumentError(absl::StrCat(
          label, ": PCD compressed sizes (", packed, " -> ", unpacked, " bytes) do not fit ",
          points, " points of ", step, " bytes in ", body.size(), " bytes present"));
    }
    std::vector<std::uint8_t> soa(unpacked);
    if (!LzfDecompress(body.data() + 8, packed, soa.data(), soa.size()))
      return absl::InvalidArgumentError(absl::StrCat(label, ": PCD compressed data is corrupt"));
    // Field-major: field f's values for all points lie together, after the earlier fields'.
    std::size_t base[3];
    for (int a = 0; a < 3; ++a) base[a] = xyz[a]->offset * points;
    for (std::uint64_t i = 0; i < points; ++i) {
      DIGMAP_RETURN_IF_ERROR(
          out.Push(ReadSample(soa.data() + base[0] + i * xyz[0]->size, xyz[0]->type),
                   ReadSample(soa.data() + base[1] + i * xyz[1]->size, xyz[1]->type),
                   ReadSample(soa.data() + base[2] + i * xyz[2]->size, xyz[2]->type)));
    }
    return out.Flush();
  }
  return absl::InvalidArgumentError(absl::StrCat(label, ": PCD DATA '", data.substr(0, 40),
                                                 "' unknown (ascii, binary, binary_compressed)"));
}

}  // namespace digmap::io::internal
