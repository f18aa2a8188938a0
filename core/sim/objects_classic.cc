// The classic objects: daily placement of the classic shapes, rasterization, ground truth.
#include "core/sim/objects_classic.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>

#include "core/grid/region.h"
#include "core/sim/outline.h"
#include "core/sim/rng.h"
#include "core/sim/sensor.h"
#include "core/sim/shapes.h"
#include "core/sim/terrain.h"

namespace digmap::sim::internal {
namespace {

Surface SurfaceOf(const Shape& s) {
  switch (s.object_class) {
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
  if (s.kind == "site_office" || s.kind == "toilet") return Surface::kBuilding;
  if (s.kind == "bush") return Surface::kVegetation;
  return Surface::kOther;
}

// Per-thread scratch reused across days (fresh pages are expensive).
struct Scratch {
  std::vector<std::int32_t> owner;
  std::vector<std::uint8_t> flags;
  Layer max, min;  // one-band runs: the internal max/min layers
};

Scratch& ThreadScratch() {
  thread_local Scratch s;
  return s;
}

struct Placed {
  Shape shape;
  WorldPoint center;  // local metres
  double yaw = 0.0;
  std::int64_t id = 0;
  bool in_usual_area = true;
  int allow_overlap_with = -1;  // index of a sediment pile it may touch
  // Filled by rasterization.
  int r0 = 0, r1 = -1, c0 = 0, c1 = -1;
  OrientedBox box_local;
};

// The day generator: holds the day's buffers and places/rasterizes objects.
class DayBuilder {
 public:
  DayBuilder(const SimConfig& cfg, const SiteTruth& site, const LayoutData& lay, int day)
      : cfg_(cfg),
        site_(site),
        lay_(lay),
        grid_(site.grid),
        day_(day),
        rows_(grid_.rows),
        cols_(grid_.cols),
        cs_(grid_.cell_size),
        scratch_(ThreadScratch()) {
    local_grid_ = grid_;
    local_grid_.crs.clear();
    local_grid_.origin_x = local_grid_.origin_y = 0.0;
    const std::size_t n = static_cast<std::size_t>(grid_.num_cells());
    scratch_.owner.assign(n, -1);
    scratch_.flags.assign(n, 0);
  }

  // Fills `flight`, reusing its buffers.
  void Build(DayFlight* flight);

 private:
  // Object placement.
  [[nodiscard]] bool Free(const OrientedBox& box, double margin, int allow) const;
  [[nodiscard]] bool InsideSite(const OrientedBox& box, double margin) const;
  [[nodiscard]] OrientedBox BoxOf(const Shape& s, double x, double y, double yaw) const;
  // Rasterizes object `idx` into the offset layers; false when it covers no cell.
  bool Rasterize(int idx);
  bool TryPlace(Placed p);
  // Places `shape` at (x, y, yaw) with a fresh id when its box is inside the site and at
  // least `margin` [m] from every placed object; true when placed.
  bool PlaceIfFree(Shape shape, double x, double y, double yaw, double margin, bool in_usual_area);
  void PlaceStatics();
  void PlaceDaily();
  void PlaceInArea(ObjectClass c, const Rect& area, double heading, int count, Rng& rng);
  void PlaceOutside(ObjectClass c, const Rect& avoid, const Rect& block, int count, Rng& rng);
  void PlaceNoise(const Rect& block, int count, Rng& rng);
  [[nodiscard]] const AreaDef* ActiveArea(int block, ObjectClass c) const;
  [[nodiscard]] double BlockScale(const Rect& block) const;
  void FinishObjects(DayFlight* flight);

  const SimConfig& cfg_;
  const SiteTruth& site_;
  const LayoutData& lay_;
  const SiteGrid& grid_;
  const int day_;
  const int rows_, cols_;
  const double cs_;
  Scratch& scratch_;
  SiteGrid local_grid_;  // the grid in local metres (origin 0, 0)
  Layer max_, min_, mean_, ground_;
  std::vector<std::uint8_t> rgb_;
  std::vector<std::uint8_t> surface_;
  std::vector<Placed> placed_;
  std::vector<std::pair<std::int64_t, float>> blooms_;
  std::int64_t next_id_ = 0;
};

double DayBuilder::BlockScale(const Rect& block) const {
  return std::pow(block.w() * block.h() / 2400.0, 0.6) * cfg_.object_density;
}

OrientedBox DayBuilder::BoxOf(const Shape& s, double x, double y, double yaw) const {
  double u0, u1, v0, v1;
  s.Bounds(&u0, &u1, &v0, &v1);
  const double cu = 0.5 * (u0 + u1), cv = 0.5 * (v0 + v1);
  const double c = std::cos(yaw), sn = std::sin(yaw);
  OrientedBox b;
  b.center = {x + cu * c - cv * sn, y + cu * sn + cv * c};
  b.length = u1 - u0;
  b.width = v1 - v0;
  b.yaw = yaw;
  return b;
}

bool DayBuilder::InsideSite(const OrientedBox& box, double margin) const {
  for (const WorldPoint& p : box.Corners()) {
    if (p.x < margin || p.y < margin || p.x > lay_.width - margin || p.y > lay_.height - margin)
      return false;
  }
  return true;
}

bool DayBuilder::Free(const OrientedBox& box, double margin, int allow) const {
  OrientedBox b = box;
  b.length += 2 * margin;
  b.width += 2 * margin;
  // Local-metre box on a grid with origin 0: visit cells.
  bool free = true;
  ForEachCellInBox(local_grid_, b, [&](CellIndex c) {
    if (!free) return;
    const std::int32_t o = scratch_.owner[static_cast<std::size_t>(c.row) * cols_ + c.col];
    if (o >= 0 && o != allow) free = false;
  });
  return free;
}

bool DayBuilder::Rasterize(int idx) {
  Placed& p = placed_[idx];
  const OrientedBox box = BoxOf(p.shape, p.center.x, p.center.y, p.yaw);
  p.box_local = box;
  double xmin = 1e30, xmax = -1e30, ymin = 1e30, ymax = -1e30;
  for (const WorldPoint& q : box.Corners()) {
    xmin = std::min(xmin, q.x);
    xmax = std::max(xmax, q.x);
    ymin = std::min(ymin, q.y);
    ymax = std::max(ymax, q.y);
  }
  p.c0 = std::max(0, static_cast<int>(std::floor(xmin / cs_)));
  p.c1 = std::min(cols_ - 1, static_cast<int>(std::floor(xmax / cs_)));
  p.r0 = std::max(0, static_cast<int>(std::floor((lay_.height - ymax) / cs_)));
  p.r1 = std::min(rows_ - 1, static_cast<int>(std::floor((lay_.height - ymin) / cs_)));
  const double c = std::cos(p.yaw), s = std::sin(p.yaw);
  const double q = cs_ * 0.25;
  static constexpr double kOff[5][2] = {{0, 0}, {-1, -1}, {1, -1}, {-1, 1}, {1, 1}};
  const bool ortho = !rgb_.empty();
  const auto surface = static_cast<std::uint8_t>(SurfaceOf(p.shape));
  bool any = false;
  for (int r = p.r0; r <= p.r1; ++r) {
    const double y = (rows_ - r - 0.5) * cs_;
    for (int col = p.c0; col <= p.c1; ++col) {
      const double x = (col + 0.5) * cs_;
      float hmax = 0.0f, hmin = std::numeric_limits<float>::infinity(), hsum = 0.0f;
      const std::uint8_t* top_rgb = nullptr;
      for (const auto& o : kOff) {
        const double dx = x + o[0] * q - p.center.x, dy = y + o[1] * q - p.center.y;
        const double u = dx * c + dy * s, v = -dx * s + dy * c;
        const std::uint8_t* rgb = nullptr;
        const float h = p.shape.HeightAt(u, v, &rgb);
        if (h > hmax) {
          hmax = h;
          top_rgb = rgb;
        }
        hmin = std::min(hmin, h);
        hsum += h;
      }
      if (hmax <= 0.0f) continue;
      const std::size_t li = static_cast<std::size_t>(r) * cols_ + col;
      const std::int32_t prev = scratch_.owner[li];
      if (prev >= 0) {
        if (prev != p.allow_overlap_with) continue;
        if (max_.data()[li] >= hmax) continue;  // the other pile is higher here
      }
      scratch_.owner[li] = idx;
      max_.data()[li] = hmax;
      min_.data()[li] = hmin;
      mean_.data()[li] = hsum * 0.2f;
      if (ortho && top_rgb != nullptr) {
        rgb_[3 * li] = top_rgb[0];
        rgb_[3 * li + 1] = top_rgb[1];
        rgb_[3 * li + 2] = top_rgb[2];
        surface_[li] = surface;
      }
      any = true;
    }
  }
  return any;
}

bool DayBuilder::TryPlace(Placed p) {
  placed_.push_back(std::move(p));
  if (!Rasterize(static_cast<int>(placed_.size()) - 1)) {
    placed_.pop_back();
    return false;
  }
  return true;
}

void DayBuilder::PlaceStatics() {
  for (const StaticDef& s : lay_.statics) {
    Placed p;
    p.shape = s.shape;
    p.center = {s.x, s.y};
    p.yaw = s.yaw;
    p.id = s.id;
    const OrientedBox box = BoxOf(p.shape, s.x, s.y, s.yaw);
    if (!InsideSite(box, 0.1) || !Free(box, 0.0, -1)) continue;
    (void)TryPlace(std::move(p));
  }
}

const AreaDef* DayBuilder::ActiveArea(int block, ObjectClass c) const {
  for (const AreaDef& a : lay_.areas) {
    if (a.block == block && a.cls == c && a.first_day <= day_ && day_ <= a.last_day) return &a;
  }
  return nullptr;
}

void DayBuilder::PlaceInArea(ObjectClass cls, const Rect& area, double heading, int count,
                             Rng& rng) {
  const bool rows_of_vehicles = cls == ObjectClass::kDumpTruck ||
                                cls == ObjectClass::kPersonalVehicle ||
                                (cls == ObjectClass::kConstructionVehicle && rng.Bernoulli(0.6));
  int placed = 0;
  int attempts = 0;
  const double max_pile = MaxPileHeight(area);
  const double max_crest = MaxCrestHalfLength(area);
  // Row state.
  bool in_row = false;
  WorldPoint row_pos{0, 0};
  double row_prev_half = 0.0;
  double row_heading = heading;
  while (placed < count && attempts < count * 12 + 10) {
    ++attempts;
    Shape shape = cls == ObjectClass::kSediment
                      ? (rng.Bernoulli(0.6) ? MakeSedimentCone(rng, max_pile)
                                            : MakeSedimentRidge(rng, max_pile, max_crest))
                      : MakeOfClass(cls, rng);
    Placed p;
    p.id = next_id_++;
    double x, y, yaw;
    if (rows_of_vehicles) {
      double u0, u1, v0, v1;
      shape.Bounds(&u0, &u1, &v0, &v1);
      const double half_w = 0.5 * (v1 - v0);
      const double flip = rng.Bernoulli(0.3) ? kPi : 0.0;
      if (!in_row) {
        row_heading = heading + rng.Uniform(-0.25, 0.25);
        x = rng.Uniform(area.x0, area.x1);
        y = rng.Uniform(area.y0, area.y1);
      } else {
        const double gap = rng.Uniform(0.5, 1.0);
        const double step = row_prev_half + gap + half_w;
        x = row_pos.x - std::sin(row_heading) * step;
        y = row_pos.y + std::cos(row_heading) * step;
      }
      yaw = row_heading + flip + rng.Normal() * 0.03;
      const OrientedBox box = BoxOf(shape, x, y, yaw);
      bool ok = InsideSite(box, 0.3) && Free(box, 0.12, -1);
      for (const WorldPoint& q : box.Corners()) ok = ok && area.Contains(q.x, q.y, 0.3);
      if (!ok) {
        in_row = false;
        continue;
      }
      p.shape = std::move(shape);
      p.center = {x, y};
      p.yaw = yaw;
      if (TryPlace(std::move(p))) {
        ++placed;
        in_row = true;
        row_pos = {x, y};
        row_prev_half = half_w;
      }
      continue;
    }
    yaw = rng.Uniform(-kPi, kPi);
    if (cls == ObjectClass::kConstructionMaterial && rng.Bernoulli(0.7)) {
      yaw = heading + kPi / 2 * rng.Int(0, 1) + rng.Normal() * 0.02;
    }
    x = rng.Uniform(area.x0, area.x1);
    y = rng.Uniform(area.y0, area.y1);
    int allow = -1;
    if (cls == ObjectClass::kSediment && placed > 0 && rng.Bernoulli(0.4)) {
      // A pile touching the previous one: bases overlap by 0.3-1.5 m.
      const Placed& prev = placed_.back();
      if (prev.shape.object_class == ObjectClass::kSediment) {
        double pu0, pu1, pv0, pv1, u0, u1, v0, v1;
        prev.shape.Bounds(&pu0, &pu1, &pv0, &pv1);
        shape.Bounds(&u0, &u1, &v0, &v1);
        const double r1 = 0.5 * std::min(pu1 - pu0, pv1 - pv0),
                     r2 = 0.5 * std::min(u1 - u0, v1 - v0);
        const double dir = rng.Uniform(-kPi, kPi);
        const double dist = r1 + r2 - rng.Uniform(0.3, 1.5);
        x = prev.center.x + std::cos(dir) * dist;
        y = prev.center.y + std::sin(dir) * dist;
        allow = static_cast<int>(placed_.size()) - 1;
      }
    }
    const OrientedBox box = BoxOf(shape, x, y, yaw);
    bool ok = InsideSite(box, 0.3) && Free(box, allow >= 0 ? 0.0 : 0.4, allow);
    for (const WorldPoint& q : box.Corners()) ok = ok && area.Contains(q.x, q.y, 1.0);
    if (!ok) continue;
    p.shape = std::move(shape);
    p.center = {x, y};
    p.yaw = yaw;
    p.allow_overlap_with = allow;
    if (TryPlace(std::move(p))) ++placed;
  }
}

bool DayBuilder::PlaceIfFree(Shape shape, double x, double y, double yaw, double margin,
                             bool in_usual_area) {
  const OrientedBox box = BoxOf(shape, x, y, yaw);
  if (!InsideSite(box, 0.3) || !Free(box, margin, -1)) return false;
  Placed p;
  p.shape = std::move(shape);
  p.center = {x, y};
  p.yaw = yaw;
  p.id = next_id_++;
  p.in_usual_area = in_usual_area;
  return TryPlace(std::move(p));
}

void DayBuilder::PlaceOutside(ObjectClass cls, const Rect& avoid, const Rect& block, int count,
                              Rng& rng) {
  int placed = 0;
  for (int attempt = 0; attempt < count * 20 && placed < count; ++attempt) {
    Shape shape = cls == ObjectClass::kSediment
                      ? (rng.Bernoulli(0.6) ? MakeSedimentCone(rng, MaxPileHeight(avoid))
                                            : MakeSedimentRidge(rng, MaxPileHeight(avoid),
                                                                MaxCrestHalfLength(avoid)))
                      : MakeOfClass(cls, rng);
    const double x = rng.Uniform(block.x0, block.x1), y = rng.Uniform(block.y0, block.y1);
    const double yaw = rng.Uniform(-kPi, kPi);
    if (avoid.Contains(x, y, 3.0)) continue;
    if (PlaceIfFree(std::move(shape), x, y, yaw, 0.5, false)) ++placed;
  }
}

void DayBuilder::PlaceNoise(const Rect& block, int count, Rng& rng) {
  int placed = 0;
  for (int attempt = 0; attempt < count * 10 && placed < count; ++attempt) {
    const int which = rng.Weighted(std::array<double, 3>{0.4, 0.25, 0.35});
    Shape shape = which == 0 ? MakePerson(rng) : which == 1 ? MakeBush(rng) : MakeSpike(rng);
    double x = rng.Uniform(block.x0, block.x1), y = rng.Uniform(block.y0, block.y1);
    if (shape.kind == "spike") {  // a single-cell artefact at a cell centre
      x = (std::floor(x / cs_) + 0.5) * cs_;
      y = (std::floor(y / cs_) + 0.5) * cs_;
    }
    const double yaw = rng.Uniform(-kPi, kPi);
    if (PlaceIfFree(std::move(shape), x, y, yaw, 0.3, true)) ++placed;
  }
}

void DayBuilder::PlaceDaily() {
  next_id_ = kDailyIdBase * (day_ + 1);
  Rng day_rng(cfg_.seed, {static_cast<std::uint64_t>(day_), 0x41545950ull});
  // Atypical days: several backhoes in the middle of a block (day 1 always, when there are
  // at least 3 days, so the default site has one).
  const bool atypical = day_ > 0 && (day_rng.Bernoulli(0.2) || (day_ == 1 && cfg_.num_days >= 3));
  struct ClassCount {
    ObjectClass cls;
    double per_block;
  };
  static constexpr ClassCount kCounts[] = {
      {ObjectClass::kSediment, 2.5},        {ObjectClass::kBackhoe, 1.3},
      {ObjectClass::kDumpTruck, 2.6},       {ObjectClass::kConstructionVehicle, 1.5},
      {ObjectClass::kPersonalVehicle, 4.0}, {ObjectClass::kConstructionMaterial, 4.0}};
  const int num_blocks = lay_.blocks_x * lay_.blocks_y;
  for (int block = 0; block < num_blocks; ++block) {
    Rng rng(cfg_.seed,
            {static_cast<std::uint64_t>(day_), static_cast<std::uint64_t>(block), 0x504C4143ull});
    const int bx = block % lay_.blocks_x, by = block / lay_.blocks_x;
    const Rect brect{bx * lay_.block_w, by * lay_.block_h, (bx + 1) * lay_.block_w,
                     (by + 1) * lay_.block_h};
    const double scale = BlockScale(brect);
    if (atypical && block == 0) {
      // Backhoes in the middle: around the road in the centre of the block.
      const Rect middle{brect.x0 + 0.35 * brect.w(), brect.y0 + 0.3 * brect.h(),
                        brect.x0 + 0.65 * brect.w(), brect.y0 + 0.7 * brect.h()};
      const int n = rng.Int(2, 3);
      int placed = 0;
      for (int attempt = 0; attempt < 40 && placed < n; ++attempt) {
        Shape shape = MakeBackhoe(rng);
        const double x = rng.Uniform(middle.x0, middle.x1), y = rng.Uniform(middle.y0, middle.y1);
        const double yaw = rng.Uniform(-kPi, kPi);
        if (PlaceIfFree(std::move(shape), x, y, yaw, 0.5, false)) ++placed;
      }
    }
    for (const ClassCount& cc : kCounts) {
      const AreaDef* area = ActiveArea(block, cc.cls);
      if (area == nullptr) continue;
      const double mean = cc.per_block * scale;
      int n = static_cast<int>(std::lround(mean * rng.Uniform(0.7, 1.3)));
      if (n == 0 && mean > 0.3) n = 1;
      // A few objects stray from their usual area.
      int outside = 0;
      for (int i = 0; i < n; ++i) outside += rng.Bernoulli(0.08) ? 1 : 0;
      PlaceInArea(cc.cls, area->rect, area->row_heading, n - outside, rng);
      PlaceOutside(cc.cls, area->rect, brect, outside, rng);
    }
    PlaceNoise(brect, static_cast<int>(std::lround(6.0 * scale * rng.Uniform(0.7, 1.3))), rng);
    // Puddles (no LiDAR return from water), marked on ground cells.
    const int puddles = rng.Int(0, 2 + static_cast<int>(scale));
    for (int k = 0; k < puddles; ++k) {
      const double px = rng.Uniform(brect.x0, brect.x1), py = rng.Uniform(brect.y0, brect.y1);
      const double rad = rng.Uniform(0.4, 1.8);
      ForEachCellInCircle(local_grid_, WorldPoint{px, py}, rad, [&](CellIndex c) {
        const std::size_t li = static_cast<std::size_t>(c.row) * cols_ + c.col;
        if (scratch_.owner[li] < 0) scratch_.flags[li] |= kFlagPuddle;
      });
    }
  }
}

void DayBuilder::FinishObjects(DayFlight* flight) {
  DayTruth& truth = flight->truth;
  truth.labels.Reset(rows_, cols_, kMissing);
  const double wx = grid_.origin_x, wy = grid_.origin_y;
  for (int idx = 0; idx < static_cast<int>(placed_.size()); ++idx) {
    const Placed& p = placed_[idx];
    TruthObject o;
    o.id = p.id;
    o.object_class = p.shape.object_class;
    o.kind = p.shape.kind;
    o.in_usual_area = p.in_usual_area;
    float hmax = 0.0f;
    for (int r = p.r0; r <= p.r1; ++r) {
      for (int c = p.c0; c <= p.c1; ++c) {
        const std::size_t li = static_cast<std::size_t>(r) * cols_ + c;
        if (scratch_.owner[li] != idx) continue;
        o.cells.push_back({r, c});
        hmax = std::max(hmax, max_.data()[li]);
        truth.labels.data()[li] = static_cast<float>(ToIndex(o.object_class));
      }
    }
    if (o.cells.empty()) continue;
    o.height = hmax;
    o.box = p.box_local;
    o.box.center = {p.box_local.center.x + wx, p.box_local.center.y + wy};
    o.footprint = TraceCellOutline(grid_, o.cells);
    // Occlusion shadow: the LiDAR looks from the nearest east-west flight line; ground cells
    // behind a tall object (away from the line) get no return.
    if (hmax > 1.0f) {
      const double cy = p.center.y;
      const double k = std::round((cy - lay_.flight_offset) / kFlightLineSpacing);
      const double dy = cy - (lay_.flight_offset + k * kFlightLineSpacing);
      const int dir = dy > 0 ? -1 : 1;  // rows grow southward
      const double ratio = std::abs(dy) / kFlightAltitude;
      for (const CellIndex& cell : o.cells) {
        const std::size_t li = static_cast<std::size_t>(cell.row) * cols_ + cell.col;
        const int n = static_cast<int>(max_.data()[li] * ratio / cs_);
        for (int s = 1; s <= n; ++s) {
          const int rr = cell.row + dir * s;
          if (rr < 0 || rr >= rows_) break;
          const std::size_t lj = static_cast<std::size_t>(rr) * cols_ + cell.col;
          if (scratch_.owner[lj] >= 0) continue;
          scratch_.flags[lj] |= kFlagShadow;
        }
      }
    }
    // Blooming: beam footprint and pose error smear object edges into neighbour cells.
    for (const CellIndex& cell : o.cells) {
      const std::size_t li = static_cast<std::size_t>(cell.row) * cols_ + cell.col;
      const float h = max_.data()[li];
      if (h < 0.5f) continue;
      static constexpr int kN[4][2] = {{-1, 0}, {1, 0}, {0, -1}, {0, 1}};
      for (const auto& d : kN) {
        const int rr = cell.row + d[0], cc = cell.col + d[1];
        if (rr < 0 || rr >= rows_ || cc < 0 || cc >= cols_) continue;
        const std::size_t lj = static_cast<std::size_t>(rr) * cols_ + cc;
        if (scratch_.owner[lj] >= 0) continue;
        const std::uint64_t hh =
            HashOf(cfg_.seed, {static_cast<std::uint64_t>(day_), 0x424Cull,
                               li * 4 + static_cast<std::uint64_t>(d[0] + 2 * d[1] + 3)});
        if (UnitFromBits(hh, 0) >= 0.45f) continue;
        blooms_.push_back(
            {static_cast<std::int64_t>(lj), h * (0.55f + 0.4f * UnitFromBits(hh, 1))});
        // Now and then the halo reaches a second cell.
        const int r2 = rr + d[0], c2 = cc + d[1];
        if (UnitFromBits(hh, 2) < 0.3f && r2 >= 0 && r2 < rows_ && c2 >= 0 && c2 < cols_) {
          const std::size_t lk = static_cast<std::size_t>(r2) * cols_ + c2;
          if (scratch_.owner[lk] < 0)
            blooms_.push_back(
                {static_cast<std::int64_t>(lk), h * (0.4f + 0.3f * UnitFromBits(hh, 1))});
        }
      }
    }
    truth.objects.push_back(std::move(o));
  }
}

void DayBuilder::Build(DayFlight* flight) {
  // Reuse the buffers the caller passed in (and, for one band, the thread's scratch).
  auto take = [&](std::string_view name, Layer* dst) {
    if (flight->dem.Has(name)) *dst = std::move(flight->dem.at(name));
  };
  if (cfg_.three_band) {
    take(layers::kMax, &max_);
    take(layers::kMin, &min_);
    take(layers::kMean, &mean_);
  } else {
    take(layers::kElevation, &mean_);
    max_ = std::move(scratch_.max);
    min_ = std::move(scratch_.min);
  }
  ground_ = std::move(flight->truth.ground);
  if (flight->ortho.has_value()) {
    rgb_ = std::move(flight->ortho->rgb);
    surface_ = std::move(flight->ortho->surface);
  }
  flight->date = site_.dates[day_];
  flight->truth.day = day_;
  flight->truth.objects.clear();
  FillClassicDayGround(cfg_, grid_, site_.true_terrain, lay_, day_, &ground_,
                       scratch_.flags.data());
  max_.Reset(rows_, cols_, 0.0f);
  min_.Reset(rows_, cols_, 0.0f);
  mean_.Reset(rows_, cols_, 0.0f);
  if (cfg_.with_ortho) {
    rgb_.assign(static_cast<std::size_t>(rows_) * cols_ * 3, 0);
    surface_.assign(static_cast<std::size_t>(rows_) * cols_, 0);
  } else {
    rgb_.clear();
    surface_.clear();
  }
  PlaceStatics();
  PlaceDaily();
  FinishObjects(flight);
  ClassicSensorIo io;
  io.max = &max_;
  io.min = &min_;
  io.mean = &mean_;
  io.ground = &ground_;
  io.terrain = &site_.true_terrain;
  io.owner = scratch_.owner.data();
  io.flags = scratch_.flags.data();
  io.rgb = &rgb_;
  io.surface = &surface_;
  io.blooms = &blooms_;
  ClassicSensorPass(cfg_, grid_, lay_, day_, io);
  LayeredRaster dem(grid_);
  if (cfg_.three_band) {
    (void)dem.Add(layers::kMax, std::move(max_));
    (void)dem.Add(layers::kMin, std::move(min_));
    (void)dem.Add(layers::kMean, std::move(mean_));
  } else {
    (void)dem.Add(layers::kElevation, std::move(mean_));
    scratch_.max = std::move(max_);
    scratch_.min = std::move(min_);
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

void BuildClassicDay(const SimConfig& cfg, const SiteTruth& site, const LayoutData& lay, int day,
                     DayFlight* flight) {
  DayBuilder builder(cfg, site, lay, day);
  builder.Build(flight);
}

}  // namespace digmap::sim::internal
