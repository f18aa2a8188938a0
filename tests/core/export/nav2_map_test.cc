// nav2 map_server exports, read back by a loader that follows nav2_map_server's map_io
// rules (loadMapYaml + loadMapFromFile, negate 0): resolution, origin, and the
// OccupancyGrid value of known cells at known world positions.
#include "core/export/nav2_map.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "export_scene.h"

namespace digmap::exporting {
namespace {

// What nav2's map_server publishes: OccupancyGrid data, row 0 = the southern row.
struct LoadedMap {
  std::string image;
  std::string mode;
  double resolution = 0.0;
  double origin[3] = {0, 0, 0};
  int negate = -1;
  double occupied_thresh = -1.0, free_thresh = -1.0;
  int width = 0, height = 0;
  std::vector<std::int8_t> data;

  // The cell containing world point (x, y) of the map frame, as nav2's Costmap2D::worldToMap.
  [[nodiscard]] std::int8_t At(double x, double y) const {
    const int mx = static_cast<int>(std::floor((x - origin[0]) / resolution));
    const int my = static_cast<int>(std::floor((y - origin[1]) / resolution));
    EXPECT_TRUE(mx >= 0 && mx < width && my >= 0 && my < height) << x << ", " << y;
    return data[static_cast<std::size_t>(my) * width + mx];
  }
};

std::string Unquote(absl::string_view v) {
  v = absl::StripAsciiWhitespace(v);
  if (v.size() >= 2 && v.front() == '"' && v.back() == '"') v = v.substr(1, v.size() - 2);
  return std::string(v);
}

// The flat "key: value" YAML that map_server reads (comments skipped).
std::map<std::string, std::string> ParseYaml(const std::string& text) {
  std::map<std::string, std::string> kv;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    if (line.empty() || line[0] == '#') continue;
    const std::size_t colon = line.find(':');
    if (colon == absl::string_view::npos) continue;
    kv[std::string(line.substr(0, colon))] =
        std::string(absl::StripAsciiWhitespace(line.substr(colon + 1)));
  }
  return kv;
}

LoadedMap Load(const std::string& yaml_path) {
  std::stringstream text;
  text << std::ifstream(yaml_path).rdbuf();
  auto kv = ParseYaml(text.str());
  LoadedMap m;
  m.image = Unquote(kv["image"]);
  m.mode = kv.count("mode") ? kv["mode"] : "trinary";
  EXPECT_TRUE(absl::SimpleAtod(kv["resolution"], &m.resolution));
  std::string origin = kv["origin"];
  EXPECT_EQ(origin.front(), '[');
  std::vector<std::string> parts = absl::StrSplit(origin.substr(1, origin.size() - 2), ',');
  EXPECT_EQ(parts.size(), 3u);
  for (int i = 0; i < 3 && i < static_cast<int>(parts.size()); ++i)
    EXPECT_TRUE(absl::SimpleAtod(absl::StripAsciiWhitespace(parts[i]), &m.origin[i]));
  EXPECT_TRUE(absl::SimpleAtoi(kv["negate"], &m.negate));
  EXPECT_TRUE(absl::SimpleAtod(kv["occupied_thresh"], &m.occupied_thresh));
  EXPECT_TRUE(absl::SimpleAtod(kv["free_thresh"], &m.free_thresh));

  // The image, relative to the YAML's folder: binary PGM (P5), maxval 255.
  const std::string dir = yaml_path.substr(0, yaml_path.find_last_of('/') + 1);
  std::ifstream pgm(dir + m.image, std::ios::binary);
  EXPECT_TRUE(pgm.good()) << dir + m.image;
  std::string magic;
  pgm >> magic;
  EXPECT_EQ(magic, "P5");
  auto next_int = [&pgm] {
    pgm >> std::ws;
    while (pgm.peek() == '#') {
      std::string comment;
      std::getline(pgm, comment);
      pgm >> std::ws;
    }
    int v = 0;
    pgm >> v;
    return v;
  };
  m.width = next_int();
  m.height = next_int();
  EXPECT_EQ(next_int(), 255);
  pgm.get();  // the single whitespace before the pixels
  std::vector<unsigned char> pixels(static_cast<std::size_t>(m.width) * m.height);
  pgm.read(reinterpret_cast<char*>(pixels.data()), static_cast<std::streamsize>(pixels.size()));
  EXPECT_EQ(pgm.gcount(), static_cast<std::streamsize>(pixels.size()));
  EXPECT_EQ(pgm.get(), EOF);

  m.data.resize(pixels.size());
  for (int y = 0; y < m.height; ++y) {
    for (int x = 0; x < m.width; ++x) {
      const double shade = pixels[static_cast<std::size_t>(y) * m.width + x] / 255.0;
      const double occ = m.negate ? shade : 1.0 - shade;
      std::int8_t cell;
      if (m.occupied_thresh < occ) {
        cell = 100;
      } else if (occ < m.free_thresh) {
        cell = 0;
      } else if (m.mode == "trinary") {
        cell = -1;
      } else {
        cell = static_cast<std::int8_t>(
            std::rint((occ - m.free_thresh) / (m.occupied_thresh - m.free_thresh) * 100.0));
      }
      m.data[static_cast<std::size_t>(m.width) * (m.height - y - 1) + x] = cell;
    }
  }
  return m;
}

// Cells of `want` whose value the loaded map does not give at their world centre.
int Mismatches(const LoadedMap& m, const OccupancyMap& want) {
  int n = 0;
  for (int r = 0; r < want.grid.rows; ++r)
    for (int c = 0; c < want.grid.cols; ++c) {
      const WorldPoint q = want.grid.CellCenter({r, c});
      n += m.At(q.x, q.y) == want.at({r, c}) ? 0 : 1;
    }
  return n;
}

const testing::ExportScene& Scene() {
  static const auto* s = new testing::ExportScene(testing::BuildExportScene());
  return *s;
}

TEST(Nav2MapTest, CostmapOccupancyLoadsWithObstaclesAtTheirWorldPositions) {
  const testing::ExportScene& s = Scene();
  ASSERT_NE(s.costmap, nullptr);
  auto occ = OccupancyFromCostmap(*s.costmap, &s.known);
  ASSERT_TRUE(occ.ok()) << occ.status();
  const std::string yaml = ::testing::TempDir() + "/site_map.yaml";
  ASSERT_TRUE(WriteNav2Map(*occ, yaml).ok());
  const LoadedMap m = Load(yaml);
  EXPECT_EQ(m.image, "site_map.pgm");
  EXPECT_EQ(m.mode, "trinary");
  EXPECT_EQ(m.width, s.grid.cols);
  EXPECT_EQ(m.height, s.grid.rows);
  EXPECT_DOUBLE_EQ(m.resolution, 0.25);
  EXPECT_DOUBLE_EQ(m.origin[0], s.grid.origin_x);  // the south-west corner
  EXPECT_DOUBLE_EQ(m.origin[1], s.grid.origin_y);
  EXPECT_DOUBLE_EQ(m.origin[2], 0.0);
  // The lone obstacle cell, at its world centre; its neighbours are free (no inflation).
  const WorldPoint p = s.grid.CellCenter(s.object_cell);
  EXPECT_EQ(m.At(p.x, p.y), 100);
  EXPECT_EQ(m.At(p.x + 0.25, p.y), 0);
  EXPECT_EQ(m.At(p.x, p.y - 0.25), 0);
  // The northern edge is image row 0: the unflown north-east corner is unknown.
  EXPECT_EQ(
      m.At(s.grid.origin_x + s.grid.width_m() - 0.1, s.grid.origin_y + s.grid.height_m() - 0.1),
      -1);
  EXPECT_EQ(m.At(s.grid.origin_x + 0.1, s.grid.origin_y + 0.1), 0);
  EXPECT_EQ(Mismatches(m, *occ), 0);  // cell for cell

  // Inflated: the neighbour within the 1.25 m inflation radius is occupied too.
  auto inflated = OccupancyFromCostmap(*s.costmap, &s.known, /*inflated=*/true);
  ASSERT_TRUE(inflated.ok());
  ASSERT_TRUE(WriteNav2Map(*inflated, ::testing::TempDir() + "/site_lethal.yaml").ok());
  EXPECT_EQ(Load(::testing::TempDir() + "/site_lethal.yaml").At(p.x + 1.0, p.y), 100);
}

TEST(Nav2MapTest, WindowAndFrameOriginShiftTheOrigin) {
  const testing::ExportScene& s = Scene();
  auto occ = OccupancyFromCostmap(*s.costmap, &s.known);
  ASSERT_TRUE(occ.ok());
  Nav2MapOptions o;
  o.window = CellWindow{140, 30, 20, 25};  // holds the obstacle cell (150, 40)
  o.frame_origin = WorldPoint{381000.0, 3951000.0};
  const std::string yaml = ::testing::TempDir() + "/window.yaml";
  ASSERT_TRUE(WriteNav2Map(*occ, yaml, o).ok());
  const LoadedMap m = Load(yaml);
  EXPECT_EQ(m.width, 25);
  EXPECT_EQ(m.height, 20);
  // South-west corner of the window in map-frame coordinates: col 30, row 159 (southern).
  EXPECT_DOUBLE_EQ(m.origin[0], 30 * 0.25);
  EXPECT_DOUBLE_EQ(m.origin[1], (200 - 160) * 0.25);
  const WorldPoint p = s.grid.CellCenter(s.object_cell);
  EXPECT_EQ(m.At(p.x - 381000.0, p.y - 3951000.0), 100);
  EXPECT_EQ(m.At(p.x - 381000.0 - 0.25, p.y - 3951000.0), 0);
}

TEST(Nav2MapTest, KeepoutAndSpeedMasksFromTheFusedFields) {
  const testing::ExportScene& s = Scene();
  FilterMaskParams params;
  auto keepout = KeepoutMask(s.semantic, params);
  ASSERT_TRUE(keepout.ok()) << keepout.status();
  const std::string kyaml = ::testing::TempDir() + "/keepout_mask.yaml";
  ASSERT_TRUE(WriteNav2Map(*keepout, kyaml, Nav2MaskOptions(Nav2Mask::kKeepout)).ok());
  const LoadedMap k = Load(kyaml);
  EXPECT_EQ(k.mode, "trinary");
  // Sediment ring (0.8) is kept out, its hole (0) and the open ground are not.
  const WorldPoint ring = s.grid.CellCenter({125, 155}), hole = s.grid.CellCenter({145, 175});
  EXPECT_EQ(k.At(ring.x, ring.y), 100);
  EXPECT_EQ(k.At(hole.x, hole.y), 0);
  // The truck area is 0.5 at its ends and 0.9 in the middle: kept out from 0.5 on.
  const WorldPoint truck_mid = s.grid.CellCenter({80, 120}), open = s.grid.CellCenter({5, 5});
  EXPECT_EQ(k.At(truck_mid.x, truck_mid.y), 100);
  EXPECT_EQ(k.At(open.x, open.y), 0);

  auto speed = SpeedMask(s.semantic, params);
  ASSERT_TRUE(speed.ok()) << speed.status();
  const std::string syaml = ::testing::TempDir() + "/speed_mask.yaml";
  ASSERT_TRUE(WriteNav2Map(*speed, syaml, Nav2MaskOptions(Nav2Mask::kSpeedPercent)).ok());
  const LoadedMap v = Load(syaml);
  EXPECT_EQ(v.mode, "scale");
  EXPECT_EQ(v.At(open.x, open.y), 0);  // no limit
  // F = 0.8: 60 - 40 * (0.8 - 0.2) / 0.8 = 30 percent.
  EXPECT_EQ(v.At(ring.x, ring.y), 30);
  // F = 0.9 at the truck area's middle: 60 - 40 * 0.7 / 0.8 = 25.
  EXPECT_EQ(v.At(truck_mid.x, truck_mid.y), 25);
  EXPECT_EQ(Mismatches(v, *speed), 0);

  const std::string info = CostmapFilterInfoParams(Nav2Mask::kSpeedPercent, "/speed_filter_mask",
                                                   "/costmap_filter_info");
  EXPECT_NE(info.find("type: 1"), std::string::npos);
  EXPECT_NE(info.find("base: 0.0"), std::string::npos);
  EXPECT_NE(info.find("multiplier: 1.0"), std::string::npos);
  EXPECT_NE(info.find("mask_topic: \"/speed_filter_mask\""), std::string::npos);
}

TEST(Nav2MapTest, EveryValueSurvivesBothModes) {
  SiteGrid g = plan::testing::Grid(3, 101);
  OccupancyMap m{g, std::vector<std::int8_t>(static_cast<std::size_t>(g.num_cells()), 0)};
  for (int c = 0; c < 101; ++c) {
    m.data[static_cast<std::size_t>(c)] = static_cast<std::int8_t>(c);  // north row: 0..100
    m.data[101 + static_cast<std::size_t>(c)] = static_cast<std::int8_t>(100 - c);
    m.data[202 + static_cast<std::size_t>(c)] = c % 3 == 0 ? -1 : (c % 3 == 1 ? 0 : 100);
  }
  // Scale mode: all of 0..100 (no unknown allowed).
  OccupancyMap scale = m;
  for (int c = 0; c < 101; ++c) scale.data[202 + static_cast<std::size_t>(c)] = 50;
  ASSERT_TRUE(WriteNav2Map(scale, ::testing::TempDir() + "/scale.yaml",
                           Nav2MaskOptions(Nav2Mask::kSpeedPercent))
                  .ok());
  const LoadedMap s = Load(::testing::TempDir() + "/scale.yaml");
  for (int c = 0; c < 101; ++c) {
    EXPECT_EQ(s.data[2 * 101 + static_cast<std::size_t>(c)], c) << c;  // ROS row 2 = north
    EXPECT_EQ(s.data[101 + static_cast<std::size_t>(c)], 100 - c) << c;
  }
  // Trinary: -1 / 0 / 100 exactly.
  ASSERT_TRUE(WriteNav2Map(m, ::testing::TempDir() + "/trinary.yaml").ok());
  const LoadedMap t = Load(::testing::TempDir() + "/trinary.yaml");
  for (int c = 0; c < 101; ++c) EXPECT_EQ(t.data[static_cast<std::size_t>(c)], m.data[202 + c]);

  EXPECT_EQ(EncodeNav2Map(m, "x.pgm", Nav2MaskOptions(Nav2Mask::kSpeedPercent)).status().code(),
            absl::StatusCode::kInvalidArgument);  // unknown in scale mode
  Nav2MapOptions bad;
  bad.free_thresh = 0.7;
  EXPECT_EQ(EncodeNav2Map(m, "x.pgm", bad).status().code(), absl::StatusCode::kInvalidArgument);
  Nav2MapOptions outside;
  outside.window = CellWindow{0, 100, 1, 5};
  EXPECT_EQ(EncodeNav2Map(m, "x.pgm", outside).status().code(), absl::StatusCode::kInvalidArgument);
  OccupancyMap wrong = m;
  wrong.data[5] = 101;
  EXPECT_EQ(EncodeNav2Map(wrong, "x.pgm").status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace digmap::exporting
