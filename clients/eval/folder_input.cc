// Reads digmap-sim folders: site.json grid, GeoTIFF DEMs and day truth JSON (cells as runs).
#include "clients/eval/folder_input.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/common/object_class.h"
#include "core/io/dem_reader.h"

namespace digmap::eval {
namespace {

absl::StatusOr<std::string> ReadText(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return absl::NotFoundError(absl::StrCat("cannot open '", path, "'"));
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// Position just after `"key":` (and spaces) at or after `from`; npos when absent.
std::size_t ValueAt(const std::string& s, const std::string& key, std::size_t from) {
  const std::string k = absl::StrCat("\"", key, "\":");
  std::size_t p = s.find(k, from);
  if (p == std::string::npos) return p;
  p += k.size();
  while (p < s.size() && (s[p] == ' ' || s[p] == '\n')) ++p;
  return p;
}

bool Number(const std::string& s, const std::string& key, std::size_t from, double* out) {
  const std::size_t p = ValueAt(s, key, from);
  if (p == std::string::npos) return false;
  char* end = nullptr;
  *out = std::strtod(s.c_str() + p, &end);
  return end != s.c_str() + p;
}

bool String(const std::string& s, const std::string& key, std::size_t from, std::string* out) {
  const std::size_t p = ValueAt(s, key, from);
  if (p == std::string::npos || s[p] != '"') return false;
  const std::size_t q = s.find('"', p + 1);
  if (q == std::string::npos) return false;
  *out = s.substr(p + 1, q - p - 1);
  return true;
}

absl::StatusOr<pipeline::FlightTruth> ParseTruth(const std::string& s, const std::string& path) {
  pipeline::FlightTruth truth;
  std::size_t from = ValueAt(s, "objects", 0);
  if (from == std::string::npos) {
    return absl::InvalidArgumentError(absl::StrCat("'", path, "' has no objects"));
  }
  while (true) {
    const std::size_t rle = ValueAt(s, "cells_rle", from);
    if (rle == std::string::npos) break;
    // The object's class is the last "class" before its cells.
    const std::size_t cls = s.rfind("\"class\":", rle);
    std::string name;
    if (cls == std::string::npos || cls < from || !String(s, "class", cls, &name)) {
      return absl::InvalidArgumentError(absl::StrCat("'", path, "': object without class"));
    }
    const std::optional<ObjectClass> c = ObjectClassFromName(name);
    if (!c) return absl::InvalidArgumentError(absl::StrCat("'", path, "': class '", name, "'"));
    pipeline::LabelledObject o;
    o.object_class = *c;
    // [[row, first, last], ...]
    std::size_t p = rle;
    if (p >= s.size() || s[p] != '[') {
      return absl::InvalidArgumentError(absl::StrCat("'", path, "': bad cells_rle"));
    }
    ++p;
    while (p < s.size()) {
      while (p < s.size() && (s[p] == ' ' || s[p] == ',' || s[p] == '\n')) ++p;
      if (p >= s.size() || s[p] == ']') break;
      if (s[p] != '[') return absl::InvalidArgumentError(absl::StrCat("'", path, "': bad run"));
      char* end = nullptr;
      const long r = std::strtol(s.c_str() + p + 1, &end, 10);
      const long a = std::strtol(end + 1, &end, 10);
      const long b = std::strtol(end + 1, &end, 10);
      for (long col = a; col <= b; ++col) {
        o.cells.push_back({static_cast<int>(r), static_cast<int>(col)});
      }
      p = s.find(']', static_cast<std::size_t>(end - s.c_str()));
      if (p == std::string::npos) break;
      ++p;
    }
    from = p;
    if (!o.cells.empty()) truth.objects.push_back(std::move(o));
  }
  return truth;
}

}  // namespace

absl::StatusOr<FolderFlights> ReadFolder(const std::string& dir) {
  absl::StatusOr<std::string> site = ReadText(dir + "/site.json");
  if (!site.ok()) return site.status();
  FolderFlights out;
  const std::size_t g = ValueAt(*site, "grid", 0);
  double rows = 0, cols = 0;
  if (g == std::string::npos || !String(*site, "crs", g, &out.grid.crs) ||
      !Number(*site, "origin_x", g, &out.grid.origin_x) ||
      !Number(*site, "origin_y", g, &out.grid.origin_y) ||
      !Number(*site, "cell_size", g, &out.grid.cell_size) || !Number(*site, "rows", g, &rows) ||
      !Number(*site, "cols", g, &cols)) {
    return absl::InvalidArgumentError(absl::StrCat("'", dir, "/site.json' has no usable grid"));
  }
  out.grid.rows = static_cast<int>(rows);
  out.grid.cols = static_cast<int>(cols);
  if (absl::Status st = out.grid.Validate(); !st.ok()) return st;
  for (int d = 0;; ++d) {
    const std::string stem = absl::StrFormat("%s/day_%02d", dir, d);
    if (!std::filesystem::exists(stem + ".tif")) break;
    absl::StatusOr<LayeredRaster> dem = io::ReadDem(stem + ".tif", out.grid);
    if (!dem.ok()) return dem.status();
    absl::StatusOr<std::string> text = ReadText(stem + "_truth.json");
    if (!text.ok()) return text.status();
    absl::StatusOr<pipeline::FlightTruth> truth = ParseTruth(*text, stem + "_truth.json");
    if (!truth.ok()) return truth.status();
    Layer true_ground;
    if (std::filesystem::exists(stem + "_ground.tif")) {
      absl::StatusOr<LayeredRaster> g = io::ReadDem(stem + "_ground.tif", out.grid);
      if (!g.ok()) return g.status();
      const std::vector<std::string> names = g->LayerNames();
      if (names.size() != 1) {
        return absl::InvalidArgumentError(absl::StrCat("'", stem, "_ground.tif' is not 1 band"));
      }
      true_ground = std::move(g->at(names[0]));
    }
    out.dems.push_back(*std::move(dem));
    out.truths.push_back(*std::move(truth));
    out.true_grounds.push_back(std::move(true_ground));
  }
  if (out.dems.empty()) return absl::NotFoundError(absl::StrCat("no day_00.tif in '", dir, "'"));
  return out;
}

}  // namespace digmap::eval
