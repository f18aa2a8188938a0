// Reading and writing node maps: the paper's text file and the compact binary form.
#include "core/reloc/map_file.h"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <vector>

#include "absl/strings/str_cat.h"

namespace digmap::reloc {
namespace {

void AppendShortest(std::string& out, double v) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof(buf), v);
  out.append(buf, r.ptr);
}

void AppendFixed3(std::string& out, double v) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof(buf), v, std::chars_format::fixed, 3);
  out.append(buf, r.ptr);
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

bool ParseDouble(std::string_view s, double& v) {
  s = Trim(s);
  if (s.empty()) return false;
  if (s.front() == '+') s.remove_prefix(1);
  auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(v);
}

absl::Status LineError(int line, std::string_view reason) {
  return absl::InvalidArgumentError(
      absl::StrCat("map file line ", line, ": ", std::string(reason)));
}

struct ParsedLine {
  int line = 0;
  std::string category;
  WorldPoint position;
  std::vector<double> distances;
};

}  // namespace

std::string ExportMapText(const NodeMap& map) {
  std::string out;
  const auto& nodes = map.nodes();
  out.reserve(nodes.size() * (40 + nodes.size() * 9));
  for (const EnvironmentNode& a : nodes) {
    out += map.CategoryName(a.category);
    out += ", ";
    AppendShortest(out, a.position.x);
    out += ", ";
    AppendShortest(out, a.position.y);
    out += ':';
    for (std::size_t j = 0; j < nodes.size(); ++j) {
      out += j == 0 ? " " : ", ";
      const EnvironmentNode& b = nodes[j];
      AppendFixed3(out, std::hypot(a.position.x - b.position.x, a.position.y - b.position.y));
    }
    out += '\n';
  }
  return out;
}

absl::StatusOr<NodeMap> ImportMapText(std::string_view text, const MapImportParams& params) {
  if (!(params.distance_tolerance_m >= 0.0)) {
    return absl::InvalidArgumentError("distance_tolerance_m must be >= 0");
  }
  std::vector<ParsedLine> lines;
  int line_no = 0;
  while (!text.empty()) {
    ++line_no;
    const std::size_t eol = text.find('\n');
    std::string_view raw = text.substr(0, eol);
    text = eol == std::string_view::npos ? std::string_view() : text.substr(eol + 1);
    const std::string_view line = Trim(raw);
    if (line.empty() || line.front() == '#') continue;
    const std::size_t colon = line.find(':');
    if (colon == std::string_view::npos || line.find(':', colon + 1) != std::string_view::npos) {
      return LineError(line_no, "expected exactly one ':' as in 'Category, x, y: d1, ..., dn'");
    }
    ParsedLine p;
    p.line = line_no;
    std::string_view head = line.substr(0, colon);
    std::vector<std::string_view> fields;
    for (;;) {
      const std::size_t comma = head.find(',');
      fields.push_back(Trim(head.substr(0, comma)));
      if (comma == std::string_view::npos) break;
      head = head.substr(comma + 1);
    }
    if (fields.size() != 3) {
      return LineError(line_no, absl::StrCat("expected 'Category, x, y' before ':', got ",
                                             fields.size(), " field(s)"));
    }
    if (!IsValidCategoryName(fields[0])) {
      return LineError(line_no, absl::StrCat("bad category name '", std::string(fields[0]), "'"));
    }
    p.category = std::string(fields[0]);
    if (!ParseDouble(fields[1], p.position.x)) {
      return LineError(line_no,
                       absl::StrCat("x '", std::string(fields[1]), "' is not a finite number"));
    }
    if (!ParseDouble(fields[2], p.position.y)) {
      return LineError(line_no,
                       absl::StrCat("y '", std::string(fields[2]), "' is not a finite number"));
    }
    std::string_view rest = Trim(line.substr(colon + 1));
    int k = 0;
    while (!rest.empty()) {
      ++k;
      const std::size_t comma = rest.find(',');
      const std::string_view field = rest.substr(0, comma);
      double d = 0.0;
      if (!ParseDouble(field, d)) {
        return LineError(line_no, absl::StrCat("distance d", k, " '", std::string(Trim(field)),
                                               "' is not a finite number"));
      }
      if (d < 0.0) return LineError(line_no, absl::StrCat("distance d", k, " is negative"));
      p.distances.push_back(d);
      if (comma == std::string_view::npos) break;
      rest = rest.substr(comma + 1);
      if (Trim(rest).empty()) {
        return LineError(line_no, absl::StrCat("distance d", k + 1, " is empty"));
      }
    }
    lines.push_back(std::move(p));
  }
  if (lines.empty()) return absl::InvalidArgumentError("map file has no nodes");
  const std::size_t n = lines.size();
  const double tol = params.distance_tolerance_m;
  for (std::size_t i = 0; i < n; ++i) {
    const ParsedLine& a = lines[i];
    if (a.distances.size() != n) {
      return LineError(a.line, absl::StrCat("has ", a.distances.size(), " distances, expected ", n,
                                            " (one per node)"));
    }
    if (std::abs(a.distances[i]) > tol) {
      return LineError(a.line, absl::StrCat("diagonal distance d", i + 1, " = ", a.distances[i],
                                            ", expected 0"));
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    const ParsedLine& a = lines[i];
    for (std::size_t j = i + 1; j < n; ++j) {
      const ParsedLine& b = lines[j];
      if (std::abs(a.distances[j] - b.distances[i]) > tol) {
        return LineError(b.line, absl::StrCat("distance d", i + 1, " = ", b.distances[i],
                                              " differs from line ", a.line, "'s d", j + 1, " = ",
                                              a.distances[j], " (matrix not symmetric)"));
      }
      const double geo = std::hypot(a.position.x - b.position.x, a.position.y - b.position.y);
      if (std::abs(a.distances[j] - geo) > tol) {
        return LineError(a.line, absl::StrCat("distance d", j + 1, " = ", a.distances[j],
                                              " disagrees with the positions of lines ", a.line,
                                              " and ", b.line, " (", geo, " m apart)"));
      }
    }
  }
  NodeMap map;
  for (const ParsedLine& p : lines) {
    if (absl::Status st = map.AddNode(p.category, p.position); !st.ok()) {
      return LineError(p.line, std::string(st.message()));
    }
  }
  return map;
}

namespace {

template <typename T>
void PutLe(std::string& out, T v) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) std::reverse(b, b + sizeof(T));
  out.append(reinterpret_cast<const char*>(b), sizeof(T));
}

class Reader {
 public:
  explicit Reader(std::string_view s) : s_(s) {}
  template <typename T>
  bool Get(T& v) {
    if (s_.size() - pos_ < sizeof(T)) return false;
    unsigned char b[sizeof(T)];
    std::memcpy(b, s_.data() + pos_, sizeof(T));
    if constexpr (std::endian::native == std::endian::big) std::reverse(b, b + sizeof(T));
    std::memcpy(&v, b, sizeof(T));
    pos_ += sizeof(T);
    return true;
  }
  bool GetBytes(std::size_t n, std::string_view& v) {
    if (s_.size() - pos_ < n) return false;
    v = s_.substr(pos_, n);
    pos_ += n;
    return true;
  }
  [[nodiscard]] std::size_t pos() const { return pos_; }
  [[nodiscard]] bool done() const { return pos_ == s_.size(); }

 private:
  std::string_view s_;
  std::size_t pos_ = 0;
};

constexpr char kMagic[4] = {'D', 'G', 'R', 'M'};
constexpr std::uint8_t kVersion = 1;

absl::Status BinError(std::size_t offset, std::string_view reason) {
  return absl::InvalidArgumentError(
      absl::StrCat("binary node map at byte ", offset, ": ", std::string(reason)));
}

}  // namespace

std::string EncodeMapBinary(const NodeMap& map) {
  std::string out;
  out.reserve(16 + map.categories().size() * 24 + map.size() * 18);
  out.append(kMagic, 4);
  PutLe<std::uint8_t>(out, kVersion);
  PutLe<std::uint16_t>(out, static_cast<std::uint16_t>(map.categories().size()));
  for (const std::string& c : map.categories()) {
    PutLe<std::uint8_t>(out, static_cast<std::uint8_t>(c.size()));
    out += c;
  }
  PutLe<std::uint32_t>(out, static_cast<std::uint32_t>(map.size()));
  for (const EnvironmentNode& n : map.nodes()) {
    PutLe<std::uint16_t>(out, n.category);
    PutLe<double>(out, n.position.x);
    PutLe<double>(out, n.position.y);
  }
  return out;
}

absl::StatusOr<NodeMap> DecodeMapBinary(std::string_view bytes) {
  Reader r(bytes);
  std::string_view magic;
  if (!r.GetBytes(4, magic) || magic != std::string_view(kMagic, 4)) {
    return BinError(0, "missing 'DGRM' magic");
  }
  std::uint8_t version = 0;
  if (!r.Get(version)) return BinError(r.pos(), "truncated before the version");
  if (version != kVersion) return BinError(4, absl::StrCat("unknown version ", version));
  std::uint16_t num_categories = 0;
  if (!r.Get(num_categories)) return BinError(r.pos(), "truncated before the category count");
  NodeMap map;
  for (int i = 0; i < num_categories; ++i) {
    std::uint8_t len = 0;
    std::string_view name;
    const std::size_t at = r.pos();
    if (!r.Get(len) || !r.GetBytes(len, name)) return BinError(at, "truncated category name");
    auto id = map.InternCategory(name);
    if (!id.ok() || *id != i) {
      return BinError(at, absl::StrCat("bad or repeated category name '", std::string(name), "'"));
    }
  }
  std::uint32_t num_nodes = 0;
  if (!r.Get(num_nodes)) return BinError(r.pos(), "truncated before the node count");
  if ((bytes.size() - r.pos()) / 18 < num_nodes) {
    return BinError(r.pos(), absl::StrCat("truncated: ", num_nodes, " nodes need ",
                                          std::uint64_t{num_nodes} * 18, " bytes"));
  }
  for (std::uint32_t i = 0; i < num_nodes; ++i) {
    const std::size_t at = r.pos();
    std::uint16_t cat = 0;
    WorldPoint p;
    if (!r.Get(cat) || !r.Get(p.x) || !r.Get(p.y)) return BinError(at, "truncated node");
    if (cat >= num_categories) {
      return BinError(at, absl::StrCat("node ", i, " has category id ", cat, " out of range"));
    }
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) {
      return BinError(at, absl::StrCat("node ", i, " has a non-finite position"));
    }
    map.AddNode(cat, p);
  }
  if (!r.done()) return BinError(r.pos(), "trailing bytes");
  return map;
}

}  // namespace digmap::reloc
