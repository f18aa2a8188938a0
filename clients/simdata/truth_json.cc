// JSON / CSV text for the simulator's ground truth (hand-written, no JSON library).
#include "clients/simdata/truth_json.h"

#include <algorithm>
#include <climits>
#include <fstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace digmap::exporting {
namespace {

std::string Quote(const std::string& s) {
  std::string out = "\"";
  for (char ch : s) {
    switch (ch) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      default:
        if (static_cast<unsigned char>(ch) < 0x20) {
          out += absl::StrFormat("\\u%04x", ch);
        } else {
          out += ch;
        }
    }
  }
  return out + "\"";
}

std::string Num(double v, int digits = 3) {
  if (!std::isfinite(v)) return "null";
  return absl::StrFormat("%.*f", digits, v);
}

std::string Point(const WorldPoint& p) { return absl::StrCat("[", Num(p.x), ", ", Num(p.y), "]"); }

std::string Points(const std::vector<WorldPoint>& pts) {
  std::string s = "[";
  for (std::size_t i = 0; i < pts.size(); ++i) absl::StrAppend(&s, i ? ", " : "", Point(pts[i]));
  return s + "]";
}

std::string ClassName(ObjectClass c) { return std::string(ObjectClassName(c)); }

}  // namespace

std::string SiteJson(const sim::SimConfig& config, const sim::SiteTruth& site) {
  const SiteGrid& g = site.grid;
  std::string s = "{\n  \"format\": \"digmap-sim-site/1\",\n";
  absl::StrAppend(&s, "  \"config\": {\"seed\": ", config.seed, ", \"layout\": ", config.layout,
                  ", \"num_days\": ", config.num_days, ", \"width_m\": ", Num(config.width_m),
                  ", \"height_m\": ", Num(config.height_m),
                  ", \"three_band\": ", config.three_band ? "true" : "false",
                  ", \"object_density\": ", Num(config.object_density), "},\n");
  const auto gt = g.GeoTransform();
  absl::StrAppend(&s, "  \"grid\": {\"crs\": ", Quote(g.crs), ", \"origin_x\": ", Num(g.origin_x),
                  ", \"origin_y\": ", Num(g.origin_y), ", \"cell_size\": ", Num(g.cell_size, 6),
                  ", \"rows\": ", g.rows, ", \"cols\": ", g.cols, ", \"geotransform\": [");
  for (int i = 0; i < 6; ++i) absl::StrAppend(&s, i ? ", " : "", Num(gt[i], 6));
  absl::StrAppend(&s, "]},\n");
  absl::StrAppend(&s, "  \"entrance\": {\"x\": ", Num(site.entrance.position.x),
                  ", \"y\": ", Num(site.entrance.position.y),
                  ", \"yaw\": ", Num(site.entrance.yaw, 6), "},\n");
  s += "  \"dates\": [";
  for (std::size_t i = 0; i < site.dates.size(); ++i)
    absl::StrAppend(&s, i ? ", " : "", Quote(site.dates[i]));
  absl::StrAppend(&s, "],\n  \"change_day\": ", site.change_day, ",\n");
  absl::StrAppend(&s, "  \"road_width\": ", Num(site.road_width), ",\n  \"roads\": [");
  for (std::size_t i = 0; i < site.roads.size(); ++i)
    absl::StrAppend(&s, i ? ", " : "", Points(site.roads[i]));
  s += "],\n  \"areas\": [\n";
  for (std::size_t i = 0; i < site.areas.size(); ++i) {
    const sim::UsualArea& a = site.areas[i];
    absl::StrAppend(
        &s, "    {\"class\": ", Quote(ClassName(a.object_class)), ", \"first_day\": ", a.first_day,
        ", \"last_day\": ", a.last_day == INT_MAX ? std::string("null") : absl::StrCat(a.last_day),
        ", \"polygon\": ", Points(a.polygon), "}", i + 1 < site.areas.size() ? "," : "", "\n");
  }
  s += "  ],\n  \"landmarks\": [\n";
  for (std::size_t i = 0; i < site.landmarks.size(); ++i) {
    const sim::Landmark& l = site.landmarks[i];
    absl::StrAppend(&s, "    {\"index\": ", i, ", \"category\": ", Quote(l.category),
                    ", \"x\": ", Num(l.position.x), ", \"y\": ", Num(l.position.y), "}",
                    i + 1 < site.landmarks.size() ? "," : "", "\n");
  }
  s += "  ],\n  \"class_height_ranges\": {";
  for (int i = 0; i < kNumObjectClasses; ++i) {
    const ObjectClass c = kAllObjectClasses[i];
    const sim::HeightRange r = sim::ClassHeightRange(c);
    absl::StrAppend(&s, i ? ", " : "", Quote(ClassName(c)), ": [", Num(r.min, 2), ", ",
                    Num(r.max, 2), "]");
  }
  s += "}\n}\n";
  return s;
}

std::string DayTruthJson(const sim::DayTruth& truth, const std::string& date) {
  std::string s = absl::StrCat("{\n  \"format\": \"digmap-sim-day/1\",\n  \"day\": ", truth.day,
                               ",\n  \"date\": ", Quote(date), ",\n  \"objects\": [\n");
  for (std::size_t i = 0; i < truth.objects.size(); ++i) {
    const sim::TruthObject& o = truth.objects[i];
    absl::StrAppend(&s, "    {\"id\": ", o.id, ", \"class\": ", Quote(ClassName(o.object_class)),
                    ", \"kind\": ", Quote(o.kind),
                    ", \"in_usual_area\": ", o.in_usual_area ? "true" : "false",
                    ", \"height\": ", Num(o.height), ", \"box\": {\"cx\": ", Num(o.box.center.x),
                    ", \"cy\": ", Num(o.box.center.y), ", \"length\": ", Num(o.box.length),
                    ", \"width\": ", Num(o.box.width), ", \"yaw\": ", Num(o.box.yaw, 6),
                    "}, \"footprint\": ", Points(o.footprint), ", \"num_cells\": ", o.cells.size(),
                    ", \"cells_rle\": [");
    std::vector<CellIndex> cells = o.cells;
    std::sort(cells.begin(), cells.end(), [](const CellIndex& a, const CellIndex& b) {
      return a.row != b.row ? a.row < b.row : a.col < b.col;
    });
    bool first = true;
    for (std::size_t k = 0; k < cells.size();) {
      std::size_t e = k;
      while (e + 1 < cells.size() && cells[e + 1].row == cells[k].row &&
             cells[e + 1].col == cells[e].col + 1)
        ++e;
      absl::StrAppend(&s, first ? "" : ", ", "[", cells[k].row, ", ", cells[k].col, ", ",
                      cells[e].col, "]");
      first = false;
      k = e + 1;
    }
    absl::StrAppend(&s, "]}", i + 1 < truth.objects.size() ? "," : "", "\n");
  }
  s += "  ]\n}\n";
  return s;
}

std::string DriveCsv(const std::vector<sim::DriveStep>& steps,
                     const std::vector<sim::Landmark>& landmarks) {
  std::string s =
      "step,x,y,yaw,odom_forward,odom_left,odom_yaw,left_landmark,left_category,left_distance,"
      "right_landmark,right_category,right_distance\n";
  auto cat = [&](int i) {
    return i >= 0 && i < static_cast<int>(landmarks.size()) ? landmarks[i].category : std::string();
  };
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const sim::DriveStep& st = steps[i];
    absl::StrAppend(&s, i, ",", Num(st.pose.position.x), ",", Num(st.pose.position.y), ",",
                    Num(st.pose.yaw, 6), ",", Num(st.odom_forward, 4), ",", Num(st.odom_left, 4),
                    ",", Num(st.odom_yaw, 6), ",", st.left_landmark, ",", cat(st.left_landmark),
                    ",", Num(st.left_distance), ",", st.right_landmark, ",", cat(st.right_landmark),
                    ",", Num(st.right_distance), "\n");
  }
  return s;
}

absl::Status WriteTextFile(const std::string& path, const std::string& content) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return absl::InternalError(absl::StrCat("cannot open '", path, "' for writing"));
  out.write(content.data(), static_cast<std::streamsize>(content.size()));
  out.close();
  if (!out) return absl::InternalError(absl::StrCat("cannot write '", path, "'"));
  return absl::OkStatus();
}

}  // namespace digmap::exporting
