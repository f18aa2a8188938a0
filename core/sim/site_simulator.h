// Deterministic simulator of a construction site flown daily: DEMs plus ground truth.
#pragma once

#include <climits>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/common/object_class.h"
#include "core/common/surface_class.h"
#include "core/grid/geometry.h"
#include "core/grid/layer.h"
#include "core/grid/raster.h"
#include "core/grid/site_grid.h"

namespace digmap::sim {

// What to simulate. Everything is deterministic for a given config (seed included).
struct SimConfig {
  std::uint64_t seed = 1;
  std::string crs = "EPSG:6691";  // JGD2011 / UTM zone 54N (the default origin is in Tokyo)
  double origin_x = 381000.0;     // lower-left corner [m]
  double origin_y = 3951000.0;    // lower-left corner [m]
  double cell_size = 0.25;        // [m]
  double width_m = 60.0;          // east-west extent [m]
  double height_m = 40.0;         // north-south extent [m]
  int num_days = 2;
  // 0 = main layout; 1 = hold-out layout (different areas); 2 = randomized layout (zones as
  // rotated rectangles and polygons, roads, entrance, pit, fill, material yard, parking, drawn
  // from the seed).
  int layout = 0;
  bool three_band = true;                 // max/min/mean with alternate-row format; false = 1 band
  bool with_ortho = false;                // also render an RGB orthophoto
  double object_density = 1.0;            // scales the number of objects per day
  std::string first_date = "2026-04-01";  // date of day 0 (ISO); one flight per ~2 days

  // Families (clients/sim/README.md lists what each draws). 0 = the classic simulator on that
  // axis; with every family 0 and layout 0 or 1 the output is byte-identical to the classic
  // simulator's. Each family draws its parameters per site and per day from wide ranges; the
  // families differ systematically, so that one can be held out.
  int object_family = 0;   // 0 classic, 1 compact (sharp-edged), 2 heavy (rounded), 3 mixed
                           // (faceted): kinds, sizes, construction style, poses, placement
  int terrain_family = 0;  // 0 classic, 1-3: relief, haul roads, earthworks changing daily
  int sensor_family = 0;   // 0 classic per-cell sensor, 1-3: line-scanning airborne LiDAR
                           // (platform, scan, density, noise, product conventions)

  // Sensor overrides: when set, they win over the sensor family's draw. Every one but
  // one_band needs sensor_family >= 1 (INVALID_ARGUMENT otherwise).
  enum class OddRows : std::uint8_t {
    kNone,     // every row carries max / min / mean (3 bands)
    kNearest,  // odd rows: the return nearest to the cell centre, in all three bands
    kMean,     // odd rows: the mean of the returns, in all three bands (the paper's format)
  };
  std::optional<double> density_pts_m2;  // pulses per m^2 on flat ground in [1, 1000]
  std::optional<double> range_noise_m;   // 1-sigma range noise along the ray [m], in [0, 0.2]
  std::optional<bool> one_band;          // true: 1 band ("elevation"); false: 3 bands.
                                         // three_band = false also means 1 band.
  std::optional<OddRows> odd_rows;       // alternate-row format of the 3-band product
  std::optional<bool> gap_fill;          // NaN cells filled by interpolation (an interpolated
                                         // product, as exported by photogrammetry software)

  [[nodiscard]] absl::Status Validate() const;

  static SimConfig Tiny();     // 60 x 40 m, 2 days: unit tests (well under a second)
  static SimConfig Default();  // 200 x 150 m, 6 days: demo, pipeline tests, eval
  static SimConfig Large();    // 1000 x 1000 m, 30 days: benchmarks
};

// One object as placed by the simulator.
struct TruthObject {
  std::int64_t id = 0;  // unique within the site, stable across days for static things
  ObjectClass object_class = ObjectClass::kNoise;
  std::string kind;              // finer type: "bulldozer", "kei_truck", "pallet_row", ...
  OrientedBox box;               // footprint box in world coordinates
  Polygon footprint;             // outline of the cells it covers (world coordinates)
  std::vector<CellIndex> cells;  // cells whose max height is raised by this object
  float height = 0.0f;           // max height above true local ground [m]
  bool in_usual_area = true;     // false for objects deliberately placed outside their area
                                 // (always true for noise, which has no usual area)
  std::string pose;              // family objects: ';'-separated key=value pose ("slew=35;
                                 // front=dig", "bed=raised;raise=42"); empty for classic ones
};

// Where a class usually is. Valid on days [first_day, last_day] (the change event moves one
// area after day k: the old area ends at k, the new one starts at k + 1).
struct UsualArea {
  ObjectClass object_class = ObjectClass::kNoise;
  Polygon polygon;
  int first_day = 0;
  int last_day = INT_MAX;
};

// A fixed landmark usable by relocalization (area centres, site office, toilets, poles...).
// SiteTruth::landmarks lists the centres of the usual areas valid on the last day
// (category = ObjectClassName of the area's class), then every "site_office", "toilet" and
// "pole".
struct Landmark {
  std::string category;  // an ObjectClassName() or "site_office", "toilet", "pole", ...
  WorldPoint position;
};

struct Pose2D {
  WorldPoint position;
  double yaw = 0.0;  // [rad], counter-clockwise from east
};

// The stated range of a class's max height above local ground [m]: every TruthObject of the
// class has min <= height <= max (the simulator's shapes are built to stay inside it). This
// one is the classic simulator's (every family 0).
struct HeightRange {
  float min = 0.0f;
  float max = 0.0f;
};
[[nodiscard]] HeightRange ClassHeightRange(ObjectClass c);
// The range for a site of `config`'s families: the union of the object family's kinds'
// ranges, widened for seating on uneven ground and cell-centre sampling of small objects
// (min - 0.6 m, at least 0.5 m; max + 0.35 m); noise reaches
// 61 m with a sensor family (airborne artefacts). The classic range when every family is 0.
[[nodiscard]] HeightRange ClassHeightRange(ObjectClass c, const SimConfig& config);

struct SiteTruth {
  SiteGrid grid;
  std::vector<UsualArea> areas;
  std::vector<Landmark> landmarks;
  Pose2D entrance;                 // where vehicles enter, heading into the site
  std::vector<std::string> dates;  // ISO date of each day's flight
  int change_day = -1;             // the area change happens after this day (-1: none)
  Layer true_terrain;              // bare-earth height without objects or noise [m]
  // Added: the site roads (centrelines, world coordinates) and their width. The drive follows
  // roads[0] from the entrance.
  std::vector<std::vector<WorldPoint>> roads;
  double road_width = 6.0;  // [m]
};

struct DayTruth {
  int day = 0;
  std::vector<TruthObject> objects;
  Layer labels;  // ObjectClass index per cell (as float), NaN where no object
  Layer ground;  // true ground of that day: bare earth, no objects [m]
  // How TruthObject::cells are defined. false (the classic simulator): the cells whose max
  // height is raised by the object (users filter them by DEM top - ground > 0.5 m). true (any
  // family >= 1 or layout 2): the cells whose true surface at the cell centre (highest of
  // ground and objects) is more than 0.5 m above `ground` and belongs to the object, whatever
  // the sensor saw there; sensor artefacts (kind "multipath", "flying_point") are the cells
  // whose DEM they raised more than 0.5 m above `ground`.
  bool cells_are_true_surface = false;
};

// What an orthophoto cell shows (truth for the colour+depth pixel classifier).
using Surface = SurfaceClass;

// An RGB orthophoto on the site grid, row-major, 3 bytes per cell (r, g, b).
struct Orthophoto {
  int rows = 0;
  int cols = 0;
  std::vector<std::uint8_t> rgb;
  std::vector<std::uint8_t> surface;  // rows x cols Surface values
};

struct DayFlight {
  std::string date;
  LayeredRaster dem;  // layers "max", "min", "mean" (three_band) or "elevation" (1 band);
                      // NaN where no return. three_band: odd rows carry only one value,
                      // stored in all three layers (the paper's alternate-row format).
  std::optional<Orthophoto> ortho;
  DayTruth truth;
};

// One step of a vehicle drive along the site roads. A landmark is on the left when the
// cross product heading x (landmark - position) is positive, on the right when negative.
struct DriveStep {
  Pose2D pose;                 // true pose
  double odom_forward = 0.0;   // motion since the previous step, in the previous pose's frame
  double odom_left = 0.0;      // [m]
  double odom_yaw = 0.0;       // [rad]
  int left_landmark = -1;      // index into SiteTruth::landmarks of the nearest landmark on
  double left_distance = 0.0;  // the vehicle's left (within max range), -1 if none; [m]
  int right_landmark = -1;     // same on the right
  double right_distance = 0.0;
};

// The simulated site (see clients/sim/README.md for a picture in words):
// - Layout: the site is cut into blocks of about 200 x 150 m (one block for Tiny and
//   Default, 5 x 7 for Large). Each block has an east-west road (6 m, gravel, with ruts) and
//   usual areas north of it (personal vehicles, material yard, construction vehicles, plus a
//   free zone, the site office with two toilets and an embankment) and south of it (dump
//   trucks, backhoes beside an excavation pit, sediment piles). Poles stand along the roads.
//   Blocks other than the first are mirrored / rearranged at random; layout 1 mirrors the
//   whole arrangement (the hold-out site). The change event: in block 0 the material yard
//   moves into the free zone after change_day (= num_days / 2 - 1; -1 for one day).
// - Terrain: 20-60 m elevation, a grade of up to 1.5 %, undulation of a few decimetres,
//   pits (1.5-3 m deep, flanks 17-22 deg, deepening by 2-5 cm a day) and embankments
//   (1-2.5 m, flanks 17-22 deg); every slope < 30 deg. Daily ground = terrain + mud (+-2.5
//   cm, new every day) + ruts along the roads (3-9 cm, changing daily) + pit progress.
// - Objects: composed solids (see shapes.h) with yaw; vehicles park in rows 0.5-1 m apart;
//   about 8 % of the objects stand outside their usual area (in_usual_area = false); on
//   atypical days (day 1 when num_days >= 3, and ~20 % of the others) 2-3 extra backhoes
//   work in the middle of block 0. Static objects (office, toilets, poles, fences) keep
//   their ids (< 1e6) every day; daily objects get ids (day + 1) * 1e6 + k.
// - Sensor: 3 cm range noise; max/min/mean from five sub-samples per cell (edges mix object
//   and ground); halo cells beside object edges (beam footprint, strip misregistration),
//   which is what merges vehicles parked 0.5 m apart into one cluster; occlusion shadows
//   (no return) on the far side of tall objects from the nearest east-west flight line
//   (60 m altitude, 40 m spacing); 0.3 % scattered dropouts, puddles and a ragged 0.3-2 m
//   band of dropouts along the site border.
//
// Families (SimConfig::object_family, terrain_family, sensor_family, layout 2) replace the
// parts above (clients/sim/README.md lists what each draws): objects of other kinds and
// styles seated on a plane fitted to the ground (core/sim/objects.h, solids.h, placement.h),
// terrain with daily earthworks (terrain.h), a line-scanning LiDAR ray-cast against the true
// surface (sensor.h), randomized layouts (layout.h); the truth is then the true surface
// (DayTruth::cells_are_true_surface). With every family 0 and layout 0 or 1 the output is
// the classic simulator's, byte for byte.
//
// Deterministic: every result depends only on the config. Thread-safe: Day() and Drive()
// may run concurrently (each thread keeps its own scratch buffers, reused across days).
// Cost: Tiny ~5 ms per day, Default ~40 ms, Large ~2-4 s and ~450 MB per day (classic);
// with families see clients/sim/README.md (line-scan sensor: ~0.2 us per pulse).
class SiteSimulator {
 public:
  // INVALID_ARGUMENT for a bad config.
  [[nodiscard]] static absl::StatusOr<SiteSimulator> Create(const SimConfig& config);

  [[nodiscard]] const SimConfig& config() const { return config_; }
  [[nodiscard]] const SiteTruth& site() const { return site_; }

  // Day `day` in [0, num_days): the DEM, optional orthophoto and its ground truth.
  // OUT_OF_RANGE for a bad day. Deterministic: the same day twice gives equal results.
  [[nodiscard]] absl::StatusOr<DayFlight> Day(int day) const;

  // Added: Day() into `*flight`, reusing its buffers (from an earlier call with the same
  // config) so no fresh memory is touched: about 2x faster on large sites. The result is
  // identical to Day(day). OUT_OF_RANGE for a bad day, INVALID_ARGUMENT for null.
  [[nodiscard]] absl::Status DayInto(int day, DayFlight* flight) const;

  // A drive from the entrance along the site roads, a step every `step_m` metres, observing
  // landmarks up to `max_range_m` to the left and right.
  [[nodiscard]] std::vector<DriveStep> Drive(double step_m = 2.0, double max_range_m = 60.0) const;

 private:
  SiteSimulator() = default;
  SimConfig config_;
  SiteTruth site_;
  // Implementation state (layout, static objects, terrain) lives here.
  struct Layout;
  std::shared_ptr<const Layout> layout_;
};

}  // namespace digmap::sim
