// A day of the family simulator: seating, true-surface rasters, truth, sensor, orthophoto.
#include "core/sim/family_day.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string_view>
#include <utility>

#include "core/grid/region.h"
#include "core/sim/objects_classic.h"
#include "core/sim/outline.h"
#include "core/sim/rng.h"
#include "core/sim/sensor.h"
#include "core/sim/solids.h"

namespace digmap::sim::internal {
namespace {

// A model seated on the day's ground: its pose and the plane z = z0 + gx (x - x) + gy (y - y).
struct Seated {
  const Instance* in = nullptr;
  Model model;
  double x = 0, y = 0, c = 1, s = 0;
  double z0 = 0, gx = 0, gy = 0;
};

struct FamilyScratch {
  std::vector<float> cell_top;          // highest object top at each cell centre [m]
  std::vector<std::int32_t> cell_own;   // its object, -1 none
  std::vector<float> fine_top;          // highest object top at each fine sample (cell / 2)
  std::vector<std::uint16_t> fine_own;  // its object + 1, 0 none
  std::vector<std::uint8_t> flags;
  std::vector<std::int32_t> owner;  // classic sensor: object per cell (raised cells)
  Layer max, min, mean;
};

FamilyScratch& Scratch() {
  thread_local FamilyScratch s;
  return s;
}

Surface SurfaceOfModel(const Model& m) {
  switch (m.object_class) {
    case ObjectClass::kBackhoe:
    case ObjectClass::kDumpTruck:
    case ObjectClass::kConstructionVehicle:
    case ObjectClass::kPersonalVehicle:
      return Surface::kVehicle;
    case ObjectClass::kConstructionMaterial:
      return Surface::kMaterial;
    case ObjectClass::kSediment:
      return Surface::kSediment;
    case ObjectClass::kNoise:
      break;
  }
  if (m.kind == "site_office" || m.kind == "toilet") return Surface::kBuilding;
  if (m.kind == "bush") return Surface::kVegetation;
  return Surface::kOther;
}

class FamilyDay {
 public:
  FamilyDay(const SimConfig& cfg, const SiteTruth& site, const LayoutData& lay,
            const FamilySite& fs, int day)
      : cfg_(cfg),
        site_(site),
        lay_(lay),
        fs_(fs),
        grid_(site.grid),
        day_(day),
        rows_(grid_.rows),
        cols_(grid_.cols),
        cs_(grid_.cell_size),
        sc_(Scratch()) {}

  void Build(DayFlight* flight);

 private:
  [[nodiscard]] float GroundBilinear(double x, double y) const {
    return GroundAt(ground_, cs_, x, y);
  }
  void FillGround();
  void Puddles();
  void Seat();
  void Rasterize();
  void Truth(DayFlight* flight);
  void ClassicSensor();
  void Ortho();

  const SimConfig& cfg_;
  const SiteTruth& site_;
  const LayoutData& lay_;
  const FamilySite& fs_;
  const SiteGrid& grid_;
  const int day_;
  const int rows_, cols_;
  const double cs_;
  FamilyScratch& sc_;
  Layer ground_, max_, min_, mean_;
  std::vector<std::uint8_t> rgb_, surface_;
  std::vector<Seated> objects_;
  std::vector<std::vector<CellIndex>> cells_;  // truth cells per object
};

void FamilyDay::FillGround() {
  sc_.flags.assign(static_cast<std::size_t>(grid_.num_cells()), 0);
  if (cfg_.terrain_family == 0) {
    FillClassicDayGround(cfg_, grid_, site_.true_terrain, lay_, day_, &ground_, sc_.flags.data());
  } else {
    FillFamilyDayGround(cfg_, grid_, site_.true_terrain, lay_, fs_.terrain, day_, &ground_,
                        sc_.flags.data());
  }
}

void FamilyDay::Puddles() {
  const int num_blocks = lay_.blocks_x * lay_.blocks_y;
  SiteGrid local = grid_;
  local.crs.clear();
  local.origin_x = local.origin_y = 0.0;
  for (int block = 0; block < num_blocks; ++block) {
    Rng rng(cfg_.seed,
            {static_cast<std::uint64_t>(day_), static_cast<std::uint64_t>(block), 0x50554444ull});
    const int bx = block % lay_.blocks_x, by = block / lay_.blocks_x;
    const int n = rng.Int(0, 4);
    for (int k = 0; k < n; ++k) {
      const double px = rng.Uniform(bx * lay_.block_w, (bx + 1) * lay_.block_w);
      const double py = rng.Uniform(by * lay_.block_h, (by + 1) * lay_.block_h);
      const double rad = rng.Uniform(0.4, 2.5);
      ForEachCellInCircle(local, WorldPoint{px, py}, rad, [&](CellIndex c) {
        sc_.flags[static_cast<std::size_t>(c.row) * cols_ + c.col] |= kFlagPuddle;
      });
    }
  }
}

void FamilyDay::Seat() {
  const std::vector<Instance>& plan = fs_.plan[day_];
  objects_.clear();
  objects_.reserve(plan.size());
  for (const Instance& in : plan) {
    Seated o;
    o.in = &in;
    o.model = InstanceModel(cfg_, lay_, in);
    o.x = in.x, o.y = in.y, o.c = std::cos(in.yaw), o.s = std::sin(in.yaw);
    const OrientedBox box = FootprintBox(o.model, in.x, in.y, in.yaw);
    const SeatPlane p = FitSeat(ground_, cs_, box, in.x, in.y, !o.model.is_pile);
    o.z0 = p.z0, o.gx = p.gx, o.gy = p.gy;
    objects_.push_back(std::move(o));
  }
}

// The true surface: per solid, over its bounding box, at each cell centre and at the four
// fine samples of the cell (+-cs/4), the highest object top and its object.
void FamilyDay::Rasterize() {
  const std::size_t n = static_cast<std::size_t>(grid_.num_cells());
  sc_.cell_top.assign(n, kNoTop);
  sc_.cell_own.assign(n, -1);
  sc_.fine_top.assign(4 * n, kNoTop);
  sc_.fine_own.assign(4 * n, 0);
  const int fcols = 2 * cols_;
  const double q = 0.25 * cs_;
  static constexpr double kOff[4][2] = {{-1, 1}, {1, 1}, {-1, -1}, {1, -1}};  // NW NE SW SE
  // Fine owners are 16 bit: at most 65534 objects a day are rasterized.
  const int num = std::min(static_cast<int>(objects_.size()), 65534);
  for (int idx = 0; idx < num; ++idx) {
    const Seated& o = objects_[idx];
    for (const Solid& solid : o.model.solids) {
      double u0, u1, v0, v1;
      solid.Bounds(&u0, &u1, &v0, &v1);
      double xmin = 1e30, xmax = -1e30, ymin = 1e30, ymax = -1e30;
      for (double u : {u0, u1}) {
        for (double v : {v0, v1}) {
          const double x = o.x + u * o.c - v * o.s, y = o.y + u * o.s + v * o.c;
          xmin = std::min(xmin, x), xmax = std::max(xmax, x);
          ymin = std::min(ymin, y), ymax = std::max(ymax, y);
        }
      }
      const int c0 = std::max(0, static_cast<int>(std::floor(xmin / cs_)));
      const int c1 = std::min(cols_ - 1, static_cast<int>(std::floor(xmax / cs_)));
      const int r0 = std::max(0, static_cast<int>(std::floor((lay_.height - ymax) / cs_)));
      const int r1 = std::min(rows_ - 1, static_cast<int>(std::floor((lay_.height - ymin) / cs_)));
      for (int r = r0; r <= r1; ++r) {
        const double yc = (rows_ - r - 0.5) * cs_;
        for (int c = c0; c <= c1; ++c) {
          const double xc = (c + 0.5) * cs_;
          const std::size_t li = static_cast<std::size_t>(r) * cols_ + c;
          for (int k = -1; k < 4; ++k) {
            const double x = k < 0 ? xc : xc + kOff[k][0] * q;
            const double y = k < 0 ? yc : yc + kOff[k][1] * q;
            const double dx = x - o.x, dy = y - o.y;
            const double u = dx * o.c + dy * o.s, v = -dx * o.s + dy * o.c;
            const float h = solid.Top(u, v);
            if (h == kNoTop) continue;
            const float top = static_cast<float>(o.z0 + o.gx * dx + o.gy * dy) + h;
            if (k < 0) {
              if (top > sc_.cell_top[li]) {
                sc_.cell_top[li] = top;
                sc_.cell_own[li] = idx;
              }
            } else {
              const std::size_t fi =
                  static_cast<std::size_t>(2 * r + (k >> 1)) * fcols + 2 * c + (k & 1);
              if (top > sc_.fine_top[fi]) {
                sc_.fine_top[fi] = top;
                sc_.fine_own[fi] = static_cast<std::uint16_t>(idx + 1);
              }
            }
          }
        }
      }
    }
  }
}

void FamilyDay::Truth(DayFlight* flight) {
  DayTruth& truth = flight->truth;
  truth.labels.Reset(rows_, cols_, kMissing);
  truth.cells_are_true_surface = true;
  cells_.assign(objects_.size(), {});
  std::vector<float> hmax(objects_.size(), 0.0f);
  const float* g = ground_.data();
  for (int r = 0; r < rows_; ++r) {
    for (int c = 0; c < cols_; ++c) {
      const std::size_t li = static_cast<std::size_t>(r) * cols_ + c;
      const int o = sc_.cell_own[li];
      if (o < 0) continue;
      const float above = sc_.cell_top[li] - g[li];
      if (!(above > 0.5f)) continue;
      cells_[o].push_back({r, c});
      hmax[o] = std::max(hmax[o], above);
    }
  }
  const double wx = grid_.origin_x, wy = grid_.origin_y;
  for (std::size_t i = 0; i < objects_.size(); ++i) {
    if (cells_[i].empty()) continue;
    const Seated& s = objects_[i];
    TruthObject o;
    o.id = s.in->id;
    o.object_class = s.model.object_class;
    o.kind = s.model.kind;
    o.pose = s.model.pose;
    o.in_usual_area = s.in->in_usual_area;
    o.height = hmax[i];
    o.box = FootprintBox(s.model, s.x, s.y, s.in->yaw);
    o.box.center = {o.box.center.x + wx, o.box.center.y + wy};
    o.cells = cells_[i];
    o.footprint = TraceCellOutline(grid_, o.cells);
    for (const CellIndex& c : o.cells)
      truth.labels.at(c) = static_cast<float>(ToIndex(o.object_class));
    truth.objects.push_back(std::move(o));
  }
}

// The classic sensor on the family objects: per cell the max / min / mean object height above
// the cell's ground of five sub-samples (centre and the four fine samples), halos beside
// object edges and occlusion shadows as in the classic simulator.
void FamilyDay::ClassicSensor() {
  const std::size_t n = static_cast<std::size_t>(grid_.num_cells());
  max_.Reset(rows_, cols_, 0.0f);
  min_.Reset(rows_, cols_, 0.0f);
  mean_.Reset(rows_, cols_, 0.0f);
  sc_.owner.assign(n, -1);
  const int fcols = 2 * cols_;
  const float* g = ground_.data();
  for (int r = 0; r < rows_; ++r) {
    for (int c = 0; c < cols_; ++c) {
      const std::size_t li = static_cast<std::size_t>(r) * cols_ + c;
      float hs[5];
      int own = -1;
      float best = 0.0f;
      auto sample = [&](float top, int o) {
        const float h = o >= 0 ? std::max(0.0f, top - g[li]) : 0.0f;
        if (h > best) best = h, own = o;
        return h;
      };
      hs[0] = sample(sc_.cell_top[li], sc_.cell_own[li]);
      for (int k = 0; k < 4; ++k) {
        const std::size_t fi = static_cast<std::size_t>(2 * r + (k >> 1)) * fcols + 2 * c + (k & 1);
        hs[k + 1] = sample(sc_.fine_top[fi], static_cast<int>(sc_.fine_own[fi]) - 1);
      }
      if (own < 0) continue;
      float mx = 0.0f, mn = 1e9f, sum = 0.0f;
      for (float h : hs) mx = std::max(mx, h), mn = std::min(mn, h), sum += h;
      max_.data()[li] = mx;
      min_.data()[li] = mn;
      mean_.data()[li] = sum * 0.2f;
      sc_.owner[li] = own;
    }
  }
  // Shadows from the nearest east-west flight line and halos (blooms) at object edges.
  std::vector<std::pair<std::int64_t, float>> blooms;
  for (int r = 0; r < rows_; ++r) {
    for (int c = 0; c < cols_; ++c) {
      const std::size_t li = static_cast<std::size_t>(r) * cols_ + c;
      const int o = sc_.owner[li];
      if (o < 0) continue;
      const float h = max_.data()[li];
      if (h > 1.0f) {
        const double cy = objects_[o].y;
        const double k = std::round((cy - lay_.flight_offset) / kFlightLineSpacing);
        const double dy = cy - (lay_.flight_offset + k * kFlightLineSpacing);
        const int dir = dy > 0 ? -1 : 1;
        const int steps = static_cast<int>(h * std::abs(dy) / kFlightAltitude / cs_);
        for (int s = 1; s <= steps; ++s) {
          const int rr = r + dir * s;
          if (rr < 0 || rr >= rows_) break;
          const std::size_t lj = static_cast<std::size_t>(rr) * cols_ + c;
          if (sc_.owner[lj] < 0) sc_.flags[lj] |= kFlagShadow;
        }
      }
      if (h < 0.5f) continue;
      static constexpr int kN[4][2] = {{-1, 0}, {1, 0}, {0, -1}, {0, 1}};
      for (const auto& d : kN) {
        const int rr = r + d[0], cc = c + d[1];
        if (rr < 0 || rr >= rows_ || cc < 0 || cc >= cols_) continue;
        const std::size_t lj = static_cast<std::size_t>(rr) * cols_ + cc;
        if (sc_.owner[lj] >= 0) continue;
        const std::uint64_t hh =
            HashOf(cfg_.seed, {static_cast<std::uint64_t>(day_), 0x424C46ull,
                               li * 4 + static_cast<std::uint64_t>(d[0] + 2 * d[1] + 3)});
        if (UnitFromBits(hh, 0) >= 0.45f) continue;
        blooms.push_back({static_cast<std::int64_t>(lj), h * (0.55f + 0.4f * UnitFromBits(hh, 1))});
      }
    }
  }
  ClassicSensorIo io;
  io.max = &max_;
  io.min = &min_;
  io.mean = &mean_;
  io.ground = &ground_;
  io.terrain = &site_.true_terrain;
  io.owner = sc_.owner.data();
  io.flags = sc_.flags.data();
  io.rgb = &rgb_;
  io.surface = &surface_;
  io.blooms = &blooms;
  ClassicSensorPass(cfg_, grid_, lay_, day_, io);
}

// Object colours of the orthophoto: the top solid at each cell centre (ground cells are
// coloured by the sensor pass).
void FamilyDay::Ortho() {
  const float* g = ground_.data();
  for (int r = 0; r < rows_; ++r) {
    const double y = (rows_ - r - 0.5) * cs_;
    for (int c = 0; c < cols_; ++c) {
      const std::size_t li = static_cast<std::size_t>(r) * cols_ + c;
      const int o = sc_.cell_own[li];
      if (o < 0 || !(sc_.cell_top[li] > g[li] + 0.05f)) continue;
      const Seated& s = objects_[o];
      const double dx = (c + 0.5) * cs_ - s.x, dy = y - s.y;
      int solid = -1;
      (void)s.model.Top(dx * s.c + dy * s.s, -dx * s.s + dy * s.c, &solid);
      if (solid < 0) continue;
      const auto& col = s.model.solids[solid].rgb;
      rgb_[3 * li] = col[0], rgb_[3 * li + 1] = col[1], rgb_[3 * li + 2] = col[2];
      surface_[li] = static_cast<std::uint8_t>(SurfaceOfModel(s.model));
    }
  }
}

void FamilyDay::Build(DayFlight* flight) {
  LidarParams lidar;
  if (cfg_.sensor_family != 0) lidar = DrawLidarParams(cfg_, lay_, day_);
  const bool three = cfg_.sensor_family != 0 ? !lidar.one_band : cfg_.three_band;
  auto take = [&](std::string_view name, Layer* dst) {
    if (flight->dem.Has(name)) *dst = std::move(flight->dem.at(name));
  };
  take(layers::kMax, &max_);
  take(layers::kMin, &min_);
  take(layers::kMean, &mean_);
  take(layers::kElevation, &mean_);
  if (max_.empty()) max_ = std::move(sc_.max);
  if (min_.empty()) min_ = std::move(sc_.min);
  ground_ = std::move(flight->truth.ground);
  if (flight->ortho.has_value()) {
    rgb_ = std::move(flight->ortho->rgb);
    surface_ = std::move(flight->ortho->surface);
  }
  flight->date = site_.dates[day_];
  flight->truth.day = day_;
  flight->truth.objects.clear();
  if (cfg_.with_ortho) {
    rgb_.assign(static_cast<std::size_t>(rows_) * cols_ * 3, 0);
    surface_.assign(static_cast<std::size_t>(rows_) * cols_, 0);
  } else {
    rgb_.clear();
    surface_.clear();
  }
  FillGround();
  Puddles();
  Seat();
  Rasterize();
  Truth(flight);
  if (cfg_.sensor_family == 0) {
    ClassicSensor();
  } else {
    LidarInput in;
    in.grid = &grid_;
    in.ground = &ground_;
    in.fine_top = sc_.fine_top.data();
    in.fine_own = sc_.fine_own.data();
    in.flags = sc_.flags.data();
    for (const Seated& s : objects_) in.dropout.push_back(s.model.dropout);
    LidarOutput out;
    out.max = &max_;
    out.min = &min_;
    out.mean = &mean_;
    RunLidar(lidar, in, &out);
    // Airborne artefacts that raised a cell more than 0.5 m: noise objects of their own.
    std::int64_t id = kDailyIdBase * (day_ + 1) + 900000;
    for (const TruthObject& o : flight->truth.objects) id = std::max(id, o.id + 1);
    for (const LidarArtefact& a : out.artefacts) {
      const std::size_t li = static_cast<std::size_t>(a.cell.row) * cols_ + a.cell.col;
      if (!std::isnan(flight->truth.labels.data()[li])) continue;
      TruthObject o;
      o.id = id++;
      o.object_class = ObjectClass::kNoise;
      o.kind = a.multipath ? "multipath" : "flying_point";
      o.height = a.height;
      o.cells = {a.cell};
      const WorldPoint p = grid_.CellCenter(a.cell);
      o.box.center = p;
      o.box.length = o.box.width = cs_;
      o.footprint = TraceCellOutline(grid_, o.cells);
      flight->truth.labels.data()[li] = static_cast<float>(ToIndex(ObjectClass::kNoise));
      flight->truth.objects.push_back(std::move(o));
    }
    if (cfg_.with_ortho)
      RenderOrthoGround(cfg_, grid_, lay_, day_, ground_, site_.true_terrain, sc_.flags.data(),
                        sc_.cell_own.data(), &rgb_, &surface_);
  }
  if (cfg_.with_ortho) Ortho();
  LayeredRaster dem(grid_);
  if (three) {
    (void)dem.Add(layers::kMax, std::move(max_));
    (void)dem.Add(layers::kMin, std::move(min_));
    (void)dem.Add(layers::kMean, std::move(mean_));
  } else {
    (void)dem.Add(layers::kElevation, std::move(mean_));
    sc_.max = std::move(max_);
    sc_.min = std::move(min_);
  }
  flight->dem = std::move(dem);
  if (cfg_.with_ortho) {
    flight->ortho = Orthophoto{rows_, cols_, std::move(rgb_), std::move(surface_)};
  } else {
    flight->ortho.reset();
  }
  flight->truth.ground = std::move(ground_);
}

}  // namespace

float GroundAt(const Layer& ground, double cell_size, double x, double y) {
  const int rows = ground.rows(), cols = ground.cols();
  const double fx = x / cell_size - 0.5, fy = rows - y / cell_size - 0.5;
  const int c0 = std::clamp(static_cast<int>(std::floor(fx)), 0, cols - 1);
  const int r0 = std::clamp(static_cast<int>(std::floor(fy)), 0, rows - 1);
  const int c1 = std::min(c0 + 1, cols - 1), r1 = std::min(r0 + 1, rows - 1);
  const float tx = static_cast<float>(std::clamp(fx - c0, 0.0, 1.0));
  const float ty = static_cast<float>(std::clamp(fy - r0, 0.0, 1.0));
  const float* g = ground.data();
  const float a = g[r0 * cols + c0] + (g[r0 * cols + c1] - g[r0 * cols + c0]) * tx;
  const float b = g[r1 * cols + c0] + (g[r1 * cols + c1] - g[r1 * cols + c0]) * tx;
  return a + (b - a) * ty;
}

SeatPlane FitSeat(const Layer& ground, double cell_size, const OrientedBox& box, double x, double y,
                  bool rigid) {
  const double width = ground.cols() * cell_size, height = ground.rows() * cell_size;
  const double step = std::max(cell_size, std::sqrt(box.length * box.width / 400.0));
  const int nu = std::max(1, static_cast<int>(box.length / step)),
            nv = std::max(1, static_cast<int>(box.width / step));
  const double bc = std::cos(box.yaw), bs = std::sin(box.yaw);
  struct P {
    double dx, dy, z;
  };
  std::vector<P> pts;
  double sw = 0, sx = 0, sy = 0, sz = 0, sxx = 0, sxy = 0, syy = 0, sxz = 0, syz = 0;
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      const double u = ((i + 0.5) / nu - 0.5) * box.length, v = ((j + 0.5) / nv - 0.5) * box.width;
      const double px = box.center.x + u * bc - v * bs, py = box.center.y + u * bs + v * bc;
      if (px < 0 || py < 0 || px >= width || py >= height) continue;
      const double z = GroundAt(ground, cell_size, px, py);
      const double dx = px - x, dy = py - y;
      pts.push_back({dx, dy, z});
      sw += 1, sx += dx, sy += dy, sz += z, sxx += dx * dx, sxy += dx * dy, syy += dy * dy;
      sxz += dx * z, syz += dy * z;
    }
  }
  SeatPlane p;
  if (pts.empty()) {
    p.z0 = GroundAt(ground, cell_size, std::clamp(x, 0.0, width), std::clamp(y, 0.0, height));
    return p;
  }
  const double mx = sx / sw, my = sy / sw, mz = sz / sw;
  const double cxx = sxx / sw - mx * mx, cxy = sxy / sw - mx * my, cyy = syy / sw - my * my;
  const double cxz = sxz / sw - mx * mz, cyz = syz / sw - my * mz;
  const double det = cxx * cyy - cxy * cxy;
  if (pts.size() >= 6 && det > 1e-9) {
    p.gx = (cxz * cyy - cyz * cxy) / det;
    p.gy = (cyz * cxx - cxz * cxy) / det;
  }
  p.z0 = mz - p.gx * mx - p.gy * my;
  if (rigid) {
    std::vector<double> res;
    res.reserve(pts.size());
    for (const P& q : pts) res.push_back(q.z - (p.z0 + p.gx * q.dx + p.gy * q.dy));
    const std::size_t k = res.size() * 9 / 10;
    std::nth_element(res.begin(), res.begin() + static_cast<std::ptrdiff_t>(k), res.end());
    p.z0 += std::clamp(res[k], 0.0, 0.15);
  }
  return p;
}

void BuildFamilyDay(const SimConfig& cfg, const SiteTruth& site, const LayoutData& lay,
                    const FamilySite& fs, int day, DayFlight* flight) {
  FamilyDay d(cfg, site, lay, fs, day);
  d.Build(flight);
}

}  // namespace digmap::sim::internal
