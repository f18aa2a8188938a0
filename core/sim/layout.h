// Site layout: usual areas, roads, pits, embankments and fixed objects (internal to digmap::sim).
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include "core/common/object_class.h"
#include "core/grid/site_grid.h"
#include "core/sim/shapes.h"
#include "core/sim/site_simulator.h"

namespace digmap::sim::internal {

constexpr double kPi = 3.14159265358979323846;
constexpr double kFlightAltitude = 60.0;     // [m] above ground (classic sensor)
constexpr double kFlightLineSpacing = 40.0;  // [m], east-west lines (classic sensor)
constexpr double kRoadWidth = 6.0;           // [m]

// Cell flags of a day's scratch.
constexpr std::uint8_t kFlagShadow = 1;
constexpr std::uint8_t kFlagPuddle = 2;
constexpr std::uint8_t kFlagRoad = 4;

// A rectangle in local metres (relative to the grid origin, y north).
struct Rect {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  [[nodiscard]] double w() const { return x1 - x0; }
  [[nodiscard]] double h() const { return y1 - y0; }
  [[nodiscard]] double cx() const { return 0.5 * (x0 + x1); }
  [[nodiscard]] double cy() const { return 0.5 * (y0 + y1); }
  [[nodiscard]] bool Contains(double x, double y, double margin = 0.0) const {
    return x >= x0 - margin && x <= x1 + margin && y >= y0 - margin && y <= y1 + margin;
  }
};

struct AreaDef {
  ObjectClass cls = ObjectClass::kNoise;
  Rect rect;
  int block = 0;
  int first_day = 0;
  int last_day = std::numeric_limits<int>::max();
  double row_heading = 0.0;  // heading of vehicles parked in rows [rad]
  // Randomized layouts: the area as a rotated rectangle (centre, yaw, half extents; `rect` is
  // its bounding box) and, when not empty, a polygon inside it (local metres).
  double cx = 0, cy = 0, yaw = 0, hl = 0, hw = 0;
  std::vector<WorldPoint> poly;
};

// The frame of an area (its rotated rectangle; the rect itself on the classic layouts).
struct AreaFrame {
  double cx = 0, cy = 0, yaw = 0, hl = 0, hw = 0;
};
[[nodiscard]] AreaFrame FrameOf(const AreaDef& a);
// Whether local (x, y) is inside the area (its polygon when it has one) grown by `margin`.
[[nodiscard]] bool AreaContains(const AreaDef& a, double x, double y, double margin = 0.0);

struct StaticDef {
  Shape shape;
  double x = 0, y = 0, yaw = 0;  // local metres
  std::int64_t id = 0;
};

struct PitDef {
  Rect rect;            // outer rim
  double depth0 = 2.0;  // [m] on day 0
  double rate = 0.03;   // [m/day] excavation progress
  double max_depth = 3.0;
  double tan_side = 0.4;
};

struct EmbankmentDef {
  Rect rect;
  double height = 1.5;
  double tan_side = 0.4;
};

// Sediment piles scale with their area (a pile fits inside it).
[[nodiscard]] double MaxPileHeight(const Rect& area);
[[nodiscard]] double MaxCrestHalfLength(const Rect& area);

// Depth of a pit at local (x, y) for bottom depth `depth` [m] (>= 0 inside the rim).
[[nodiscard]] double PitDepth(const PitDef& p, double depth, double x, double y);
[[nodiscard]] double EmbankmentHeight(const EmbankmentDef& e, double x, double y);

struct LayoutData {
  double width = 0, height = 0;  // [m]
  int blocks_x = 1, blocks_y = 1;
  double block_w = 0, block_h = 0;
  std::vector<AreaDef> areas;
  std::vector<Rect> free_zones;  // per block: where atypical objects go / the area moves to
  std::vector<StaticDef> statics;
  std::vector<PitDef> pits;
  std::vector<EmbankmentDef> embankments;
  std::vector<std::vector<WorldPoint>> roads;  // local metres
  std::vector<WorldPoint> route;               // local metres, from the entrance
  double flight_offset = 0.0;                  // y of the first flight line [m]
  std::vector<double> edge_phase;              // edge dropout modulation
  int change_day = -1;
  // Randomized layouts: fill areas and regraded strips (rotated rectangles, local metres) and
  // the pits' rotated frames (pits[k].rect is the bounding box).
  std::vector<AreaFrame> fills, strips, pit_frames;
  std::vector<AreaFrame> next_pits;  // the pit dug after change_day
  double road_width = kRoadWidth;    // [m]
};

// The classic layout (layouts 0 and 1): blocks of about 200 x 150 m with an east-west road,
// the usual areas north and south of it, one pit and one embankment per block, the office,
// toilets, poles and the entrance fences. Deterministic for (seed, layout).
void BuildClassicLayout(const SimConfig& cfg, const SiteGrid& grid, LayoutData* lay);

// The randomized layout (layout 2): per block of about 200 x 150 m a bent trunk road (the
// blocks' roads joined into a serpentine route from the entrance), an optional branch road,
// and zones as rotated rectangles (some cut into polygons) placed at random without overlap:
// parking with the site office and toilets, material yard, construction vehicles, dump
// trucks, backhoes beside a pit, sediment, a pit, a fill, a regraded strip, a free zone (the
// material yard moves there after change_day) and the pit dug after the change day. Road
// width 5-10 m. Deterministic for the seed.
void BuildRandomLayout(const SimConfig& cfg, const SiteGrid& grid, LayoutData* lay);

}  // namespace digmap::sim::internal
