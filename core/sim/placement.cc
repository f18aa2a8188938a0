// Object placement of the family simulator: styles per family, counts, persistence.
#include "core/sim/placement.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <unordered_map>

#include "core/sim/objects_classic.h"
#include "core/sim/rng.h"

namespace digmap::sim::internal {
namespace {

constexpr std::int64_t kStaticTag = -5;

// Oriented boxes overlap (separating axis test), each grown by `margin` / 2.
bool Overlap(const OrientedBox& a, const OrientedBox& b, double margin) {
  const double dx = b.center.x - a.center.x, dy = b.center.y - a.center.y;
  const double ha[2] = {0.5 * (a.length + margin), 0.5 * (a.width + margin)};
  const double hb[2] = {0.5 * (b.length + margin), 0.5 * (b.width + margin)};
  const double ca = std::cos(a.yaw), sa = std::sin(a.yaw), cb = std::cos(b.yaw),
               sb = std::sin(b.yaw);
  const double axes[4][2] = {{ca, sa}, {-sa, ca}, {cb, sb}, {-sb, cb}};
  for (const auto& ax : axes) {
    const double ra =
        ha[0] * std::abs(ax[0] * ca + ax[1] * sa) + ha[1] * std::abs(-ax[0] * sa + ax[1] * ca);
    const double rb =
        hb[0] * std::abs(ax[0] * cb + ax[1] * sb) + hb[1] * std::abs(-ax[0] * sb + ax[1] * cb);
    if (std::abs(dx * ax[0] + dy * ax[1]) > ra + rb) return false;
  }
  return true;
}

OrientedBox BoxOfFrame(const AreaFrame& f, double grow = 0.0) {
  OrientedBox b;
  b.center = {f.cx, f.cy};
  b.length = 2.0 * f.hl + 2.0 * grow;
  b.width = 2.0 * f.hw + 2.0 * grow;
  b.yaw = f.yaw;
  return b;
}

// Boxes in 8 m buckets.
class Occupancy {
 public:
  struct Entry {
    OrientedBox box;
    std::int64_t tag;  // >= 0 object index; < 0 keep-out (kTag*)
  };
  static constexpr std::int64_t kRoad = -2, kPit = -3, kFill = -4;

  void Clear() {
    buckets_.clear();
    entries_.clear();
  }
  void Add(const OrientedBox& box, std::int64_t tag) {
    const int idx = static_cast<int>(entries_.size());
    entries_.push_back({box, tag});
    ForBuckets(box, 0.0, [&](std::int64_t key) { buckets_[key].push_back(idx); });
  }
  // No entry overlaps `box` grown by `margin`, except keep-outs allowed by `allow` and the
  // object `ignore`.
  [[nodiscard]] bool Free(const OrientedBox& box, double margin, std::uint8_t allow,
                          std::int64_t ignore = -100) const {
    bool free = true;
    ForBuckets(box, margin, [&](std::int64_t key) {
      if (!free) return;
      auto it = buckets_.find(key);
      if (it == buckets_.end()) return;
      for (int i : it->second) {
        const Entry& e = entries_[i];
        if (e.tag == ignore) continue;
        if (e.tag == kRoad && (allow & kAllowRoad)) continue;
        if (e.tag == kPit && (allow & kAllowPit)) continue;
        if (e.tag == kFill && (allow & kAllowFill)) continue;
        if (Overlap(box, e.box, e.tag >= 0 || e.tag == kStaticTag ? margin : 0.0)) {
          free = false;
          return;
        }
      }
    });
    return free;
  }

 private:
  template <typename Fn>
  void ForBuckets(const OrientedBox& box, double margin, Fn&& fn) const {
    const double r = 0.5 * std::hypot(box.length, box.width) + margin;
    const int x0 = static_cast<int>(std::floor((box.center.x - r) / 8.0));
    const int x1 = static_cast<int>(std::floor((box.center.x + r) / 8.0));
    const int y0 = static_cast<int>(std::floor((box.center.y - r) / 8.0));
    const int y1 = static_cast<int>(std::floor((box.center.y + r) / 8.0));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) fn((static_cast<std::int64_t>(y) << 32) ^ (x & 0xFFFFFFFF));
  }
  std::unordered_map<std::int64_t, std::vector<int>> buckets_;
  std::vector<Entry> entries_;
};

// Placement conventions of an object family.
struct FamilyStyle {
  double gap_lo, gap_hi;      // between vehicles in a row [m]
  double outside;             // share of objects outside their usual area
  double cover_scale;         // scales the share of an area covered by its objects
  double aisle_lo, aisle_hi;  // between rows [m]
  // Style weights: rows, angled, herringbone, scatter, cluster, grid, queue.
  std::array<double, 7> vehicles, machines, material;
  double pile_touch;   // share of piles dumped touching the previous one
  double rim, in_pit;  // shares of excavators at a pit rim / in a pit
  double people_near;  // probability of people beside a machine
  double noise_per_m2;
};

enum Style { kRows, kAngled, kHerringbone, kScatter, kCluster, kGrid, kQueue };

FamilyStyle StyleOf(int family) {
  switch (family) {
    case 0:
      return {0.5,
              1.0,
              0.08,
              0.8,
              1.0,
              4.0,
              {1, 0, 0, 0, 0, 0, 0},
              {0.6, 0, 0, 0.4, 0, 0, 0},
              {0, 0, 0, 0.7, 0, 0.3, 0},
              0.4,
              0.0,
              0.0,
              0.0,
              2e-4};
    case 1:
      return {0.3,
              0.9,
              0.05,
              1.2,
              0.8,
              3.0,
              {0.8, 0.1, 0, 0.1, 0, 0, 0},
              {0.5, 0, 0, 0.3, 0.2, 0, 0.2},
              {0, 0, 0, 0.1, 0.2, 0.7, 0},
              0.3,
              0.3,
              0.1,
              0.25,
              3e-4};
    case 2:
      return {0.8,
              1.5,
              0.1,
              0.8,
              2.0,
              8.0,
              {0.2, 0.5, 0.3, 0, 0, 0, 0},
              {0.2, 0, 0, 0.6, 0.2, 0, 0.5},
              {0.5, 0, 0, 0.3, 0, 0.2, 0},
              0.5,
              0.5,
              0.3,
              0.2,
              1.5e-4};
    default:
      return {0.3,
              1.5,
              0.15,
              1.0,
              1.0,
              6.0,
              {0.4, 0.3, 0, 0.3, 0, 0, 0},
              {0.2, 0, 0, 0.3, 0.5, 0, 0.3},
              {0, 0, 0, 0.2, 0.5, 0.3, 0},
              0.6,
              0.4,
              0.2,
              0.3,
              2.5e-4};
  }
}

double ClassicPersist(ObjectClass c) {
  switch (c) {
    case ObjectClass::kSediment:
    case ObjectClass::kConstructionMaterial:
      return 0.85;
    case ObjectClass::kBackhoe:
      return 0.55;
    case ObjectClass::kDumpTruck:
      return 0.15;
    case ObjectClass::kConstructionVehicle:
      return 0.5;
    case ObjectClass::kPersonalVehicle:
      return 0.45;
    case ObjectClass::kNoise:
      break;
  }
  return 0.3;
}

class Planner {
 public:
  Planner(const SimConfig& cfg, const LayoutData& lay,
          const std::vector<std::vector<EarthworkState>>& works)
      : cfg_(cfg), lay_(lay), works_(works), fam_(cfg.object_family), style_(StyleOf(fam_)) {}

  std::vector<std::vector<Instance>> Run() {
    std::vector<std::vector<Instance>> days(cfg_.num_days);
    for (int d = 0; d < cfg_.num_days; ++d) {
      day_ = d;
      out_ = &days[d];
      next_id_ = kDailyIdBase * (d + 1);
      occ_.Clear();
      boxes_.clear();
      AddKeepOuts();
      AddStatics();
      if (d > 0) Persist(days[d - 1]);
      PlaceDay();
    }
    return days;
  }

 private:
  // ---- helpers
  Model ModelOf(const Instance& in) const { return InstanceModel(cfg_, lay_, in); }

  // Tries to add `in` (its model `m`): inside the site, free of other objects by `margin`.
  bool TryAdd(Instance in, const Model& m, double margin, std::int64_t ignore = -100) {
    const OrientedBox box = FootprintBox(m, in.x, in.y, in.yaw);
    for (const WorldPoint& p : box.Corners())
      if (p.x < 0.4 || p.y < 0.4 || p.x > lay_.width - 0.4 || p.y > lay_.height - 0.4) return false;
    if (!occ_.Free(box, margin, in.allow, ignore)) return false;
    occ_.Add(box, static_cast<std::int64_t>(out_->size()));
    boxes_.push_back(box);
    out_->push_back(in);
    return true;
  }

  Instance NewInstance(ObjectClass c, const KindSpec* kind, std::uint64_t salt) {
    Instance in;
    in.id = next_id_++;
    in.object_class = c;
    in.kind = kind;
    in.seed = HashOf(cfg_.seed, {static_cast<std::uint64_t>(day_), salt,
                                 static_cast<std::uint64_t>(in.id), 0x494E5354ull});
    return in;
  }

  const KindSpec* DrawKind(ObjectClass c, Rng& rng) const {
    if (fam_ == 0) return nullptr;
    const auto kinds = FamilyKinds(fam_, c);
    std::vector<double> w;
    for (const auto& k : kinds) w.push_back(k.second);
    return kinds[rng.Weighted(w)].first;
  }

  void AddKeepOuts() {
    const double half = 0.5 * lay_.road_width + 0.3;
    for (const auto& road : lay_.roads) {
      for (std::size_t k = 0; k + 1 < road.size(); ++k) {
        const WorldPoint a = road[k], b = road[k + 1];
        OrientedBox box;
        box.center = {0.5 * (a.x + b.x), 0.5 * (a.y + b.y)};
        box.length = std::hypot(b.x - a.x, b.y - a.y) + 2 * half;
        box.width = 2 * half;
        box.yaw = std::atan2(b.y - a.y, b.x - a.x);
        occ_.Add(box, Occupancy::kRoad);
      }
    }
    for (const EarthworkState& w : works_[day_]) {
      occ_.Add(BoxOfFrame(w.outer, 0.5),
               w.type == EarthworkState::Type::kPit ? Occupancy::kPit : Occupancy::kFill);
    }
  }

  void AddStatics() {
    for (std::size_t i = 0; i < lay_.statics.size(); ++i) {
      const StaticDef& s = lay_.statics[i];
      Instance in;
      in.id = s.id;
      in.object_class = s.shape.object_class;
      in.static_index = static_cast<int>(i);
      in.x = s.x, in.y = s.y, in.yaw = s.yaw;
      in.allow = kAllowRoad | kAllowPit | kAllowFill;
      const Model m = ModelOf(in);
      const OrientedBox box = FootprintBox(m, in.x, in.y, in.yaw);
      occ_.Add(box, kStaticTag);
      boxes_.push_back(box);
      out_->push_back(in);
    }
  }

  void Persist(const std::vector<Instance>& prev) {
    for (const Instance& in : prev) {
      if (in.static_index >= 0) continue;
      const double p = in.kind != nullptr ? in.kind->persist : ClassicPersist(in.object_class);
      const std::uint64_t h = HashOf(in.seed, {static_cast<std::uint64_t>(day_), 0x50455253ull});
      if (UnitFromBits(h, 0) >= p) continue;
      // Objects of a class with usual areas stay only while their area does (a moved yard
      // takes its material along).
      if (in.in_usual_area && in.object_class != ObjectClass::kNoise) {
        bool inside = false;
        for (const AreaDef* a : ActiveAreas())
          inside |= a->cls == in.object_class && AreaContains(*a, in.x, in.y, 1.0);
        const bool has_area =
            std::any_of(lay_.areas.begin(), lay_.areas.end(),
                        [&](const AreaDef& a) { return a.cls == in.object_class; });
        if (has_area && !inside) continue;
      }
      (void)TryAdd(in, ModelOf(in), 0.05);
    }
  }

  // Active areas of the day.
  std::vector<const AreaDef*> ActiveAreas() const {
    std::vector<const AreaDef*> out;
    for (const AreaDef& a : lay_.areas)
      if (a.first_day <= day_ && day_ <= a.last_day) out.push_back(&a);
    return out;
  }

  Rect BlockRect(int block) const {
    const int bx = block % lay_.blocks_x, by = block / lay_.blocks_x;
    return Rect{bx * lay_.block_w, by * lay_.block_h, (bx + 1) * lay_.block_w,
                (by + 1) * lay_.block_h};
  }

  double CoveredIn(const AreaDef& a) const {
    double s = 0.0;
    for (std::size_t i = 0; i < out_->size(); ++i) {
      const Instance& in = (*out_)[i];
      if (in.static_index >= 0 || !AreaContains(a, in.x, in.y)) continue;
      s += boxes_[i].length * boxes_[i].width;
    }
    return s;
  }

  // Local point of area frame coordinates (u along yaw, v across).
  static WorldPoint AreaPoint(const AreaFrame& f, double u, double v) {
    const double c = std::cos(f.yaw), s = std::sin(f.yaw);
    return {f.cx + u * c - v * s, f.cy + u * s + v * c};
  }

  bool BoxInArea(const AreaDef& a, const OrientedBox& box, double margin) const {
    for (const WorldPoint& p : box.Corners())
      if (!AreaContains(a, p.x, p.y, margin)) return false;
    return AreaContains(a, box.center.x, box.center.y);
  }

  // ---- the day
  void PlaceDay() {
    Rng rng(cfg_.seed, {static_cast<std::uint64_t>(day_), 0x504C414Eull});
    const std::vector<const AreaDef*> areas = ActiveAreas();
    int ai = 0;
    for (const AreaDef* a : areas) PlaceArea(*a, ai++);
    // Atypical days: machines working where they usually are not.
    const int num_blocks = lay_.blocks_x * lay_.blocks_y;
    if (day_ > 0 && rng.Bernoulli(0.2)) {
      const Rect b = BlockRect(rng.Int(0, num_blocks - 1));
      const int n = rng.Int(2, 3);
      for (int k = 0, placed = 0; k < 40 && placed < n; ++k) {
        Instance in = NewInstance(ObjectClass::kBackhoe, DrawKind(ObjectClass::kBackhoe, rng), 91);
        in.x = rng.Uniform(b.x0 + 0.3 * b.w(), b.x0 + 0.7 * b.w());
        in.y = rng.Uniform(b.y0 + 0.3 * b.h(), b.y0 + 0.7 * b.h());
        in.yaw = rng.Uniform(-kPi, kPi);
        in.in_usual_area = false;
        if (TryAdd(in, ModelOf(in), 0.5)) ++placed;
      }
    }
    for (int block = 0; block < num_blocks; ++block) PlaceNoise(BlockRect(block), block);
  }

  void PlaceArea(const AreaDef& a, int ai) {
    Rng rng(cfg_.seed,
            {static_cast<std::uint64_t>(day_), static_cast<std::uint64_t>(ai), 0x41524541ull});
    const AreaFrame f = FrameOf(a);
    const double area = 4.0 * f.hl * f.hw;
    // Share of the area its objects cover, by class (parking lots fill up, a backhoe area
    // holds a few machines), scaled by the family.
    double lo = 0.2, hi = 0.5;
    switch (a.cls) {
      case ObjectClass::kPersonalVehicle:
        lo = 0.3, hi = 0.7;
        break;
      case ObjectClass::kDumpTruck:
        lo = 0.15, hi = 0.45;
        break;
      case ObjectClass::kBackhoe:
        lo = 0.03, hi = 0.12;
        break;
      case ObjectClass::kConstructionVehicle:
        lo = 0.1, hi = 0.3;
        break;
      case ObjectClass::kConstructionMaterial:
        lo = 0.12, hi = 0.35;
        break;
      default:
        break;
    }
    const double target =
        area * rng.Uniform(lo, hi) * style_.cover_scale * std::min(cfg_.object_density, 3.0);
    double covered = CoveredIn(a);
    const std::size_t before = out_->size();
    switch (a.cls) {
      case ObjectClass::kSediment:
        PlacePiles(a, f, target, covered, rng);
        break;
      case ObjectClass::kBackhoe:
        PlaceExcavators(a, f, target, covered, rng);
        break;
      case ObjectClass::kPersonalVehicle:
        PlaceStyled(a, f, target, covered, rng, style_.vehicles);
        break;
      case ObjectClass::kDumpTruck:
      case ObjectClass::kConstructionVehicle:
        PlaceStyled(a, f, target, covered, rng, style_.machines);
        break;
      case ObjectClass::kConstructionMaterial:
        PlaceStyled(a, f, target, covered, rng, style_.material);
        break;
      case ObjectClass::kNoise:
        break;
    }
    // A share goes outside the area, anywhere in its block.
    const std::size_t placed = out_->size() - before;
    int outside = 0;
    for (std::size_t i = 0; i < placed; ++i) outside += rng.Bernoulli(style_.outside) ? 1 : 0;
    const Rect b = BlockRect(a.block);
    for (int k = 0, done = 0; k < outside * 25 && done < outside; ++k) {
      Instance in = NewInstance(a.cls, DrawKind(a.cls, rng), 77);
      in.x = rng.Uniform(b.x0, b.x1), in.y = rng.Uniform(b.y0, b.y1);
      if (AreaContains(a, in.x, in.y, 3.0)) continue;
      in.yaw = rng.Uniform(-kPi, kPi);
      in.in_usual_area = false;
      in.hint.max_radius = 4.0;
      in.max_pile_height = 2.0;
      if (TryAdd(in, ModelOf(in), 0.5)) ++done;
    }
  }

  void PlacePiles(const AreaDef& a, const AreaFrame& f, double target, double covered, Rng& rng) {
    const double max_r = 0.45 * std::min(f.hl, f.hw) + 0.15 * std::max(f.hl, f.hw);
    const double max_h = std::clamp(0.45 * 2.0 * std::min(f.hl, f.hw) * 0.466, 1.0, 3.5);
    int prev = -1;
    for (int k = 0; k < 60 && covered < target; ++k) {
      Instance in = NewInstance(ObjectClass::kSediment, DrawKind(ObjectClass::kSediment, rng), 11);
      in.hint.max_radius = max_r * rng.Uniform(0.4, 1.0);
      in.max_pile_height = max_h;
      in.yaw = rng.Uniform(-kPi, kPi);
      const Model m = ModelOf(in);
      std::int64_t ignore = -100;
      if (prev >= 0 && rng.Bernoulli(style_.pile_touch)) {
        // Dumped touching the previous pile: bases overlap by 0.3-1.5 m.
        const OrientedBox& pb = boxes_[prev];
        const double r1 = 0.25 * (pb.length + pb.width);
        const double r2 = 0.25 * ((m.fu1 - m.fu0) + (m.fv1 - m.fv0));
        const double dir = rng.Uniform(-kPi, kPi), dist = r1 + r2 - rng.Uniform(0.3, 1.5);
        in.x = pb.center.x + std::cos(dir) * dist;
        in.y = pb.center.y + std::sin(dir) * dist;
        ignore = prev;
      } else {
        const WorldPoint p = AreaPoint(f, rng.Uniform(-f.hl, f.hl), rng.Uniform(-f.hw, f.hw));
        in.x = p.x, in.y = p.y;
      }
      const OrientedBox box = FootprintBox(m, in.x, in.y, in.yaw);
      if (!BoxInArea(a, box, 1.5)) continue;
      if (TryAdd(in, m, ignore >= 0 ? 0.0 : 0.4, ignore)) {
        covered += box.length * box.width;
        prev = static_cast<int>(out_->size()) - 1;
      }
    }
  }

  void PlaceExcavators(const AreaDef& a, const AreaFrame& f, double target, double covered,
                       Rng& rng) {
    // At a pit rim (reaching down into it) or in the pit, for the pits of the area's block.
    const Rect block = BlockRect(a.block);
    for (const EarthworkState& w : works_[day_]) {
      if (w.type != EarthworkState::Type::kPit || w.depth < 0.6) continue;
      if (!block.Contains(w.outer.cx, w.outer.cy)) continue;
      if (rng.Bernoulli(style_.rim)) PlaceAtRim(w, rng);
      if (rng.Bernoulli(style_.in_pit)) PlaceInPit(w, rng);
    }
    PlaceStyled(a, f, target, covered, rng, style_.machines);
  }

  void PlaceAtRim(const EarthworkState& w, Rng& rng) {
    for (int k = 0; k < 12; ++k) {
      Instance in = NewInstance(ObjectClass::kBackhoe, DrawKind(ObjectClass::kBackhoe, rng), 21);
      in.hint.where = PoseHint::Where::kPitRim;
      in.hint.pit_depth = w.depth;
      in.allow = kAllowPit;
      const int side = rng.Int(0, 3);
      const double along = rng.Uniform(-0.8, 0.8);
      const double hl = w.outer.hl, hw = w.outer.hw;
      double u, v, face;
      const double out = rng.Uniform(0.3, 1.5) + 2.6;
      switch (side) {
        case 0:
          u = hl + out, v = along * hw, face = kPi;
          break;
        case 1:
          u = -hl - out, v = along * hw, face = 0.0;
          break;
        case 2:
          u = along * hl, v = hw + out, face = -kPi / 2;
          break;
        default:
          u = along * hl, v = -hw - out, face = kPi / 2;
          break;
      }
      const WorldPoint p = AreaPoint(w.outer, u, v);
      in.x = p.x, in.y = p.y, in.yaw = w.outer.yaw + face + rng.Uniform(-0.25, 0.25);
      if (TryAdd(in, ModelOf(in), 0.5)) return;
    }
  }

  void PlaceInPit(const EarthworkState& w, Rng& rng) {
    const double fl = w.outer.hl - w.run - 3.0, fw = w.outer.hw - w.run - 3.0;
    if (fl < 1.0 || fw < 1.0) return;
    for (int k = 0; k < 12; ++k) {
      Instance in = NewInstance(ObjectClass::kBackhoe, DrawKind(ObjectClass::kBackhoe, rng), 22);
      in.hint.where = PoseHint::Where::kInPit;
      in.allow = kAllowPit;
      const WorldPoint p = AreaPoint(w.outer, rng.Uniform(-fl, fl), rng.Uniform(-fw, fw));
      in.x = p.x, in.y = p.y, in.yaw = rng.Uniform(-kPi, kPi);
      const Model m = ModelOf(in);
      const OrientedBox box = FootprintBox(m, in.x, in.y, in.yaw);
      // Its tracks stand on the floor (the front may reach over the banks).
      const double c = std::cos(w.outer.yaw), s = std::sin(w.outer.yaw);
      const double du = (in.x - w.outer.cx) * c + (in.y - w.outer.cy) * s;
      const double dv = -(in.x - w.outer.cx) * s + (in.y - w.outer.cy) * c;
      if (std::abs(du) > fl || std::abs(dv) > fw) continue;
      (void)box;
      if (TryAdd(in, m, 0.5)) return;
    }
  }

  // Vehicles, machines, material in one of the family's styles.
  void PlaceStyled(const AreaDef& a, const AreaFrame& f, double target, double covered, Rng& rng,
                   const std::array<double, 7>& weights) {
    for (int group = 0; group < 12 && covered < target; ++group) {
      const Style st = static_cast<Style>(rng.Weighted(weights));
      if (st == kQueue && a.cls == ObjectClass::kDumpTruck) {
        covered += PlaceQueue(rng);
        continue;
      }
      if (st == kQueue) continue;
      covered += PlaceGroup(a, f, st, target - covered, rng);
    }
  }

  // Trucks queued along a haul road, heading along it.
  double PlaceQueue(Rng& rng) {
    if (lay_.roads.empty()) return 0.0;
    const auto& road = lay_.roads[rng.Int(0, static_cast<int>(lay_.roads.size()) - 1)];
    if (road.size() < 2) return 0.0;
    const int seg = rng.Int(0, static_cast<int>(road.size()) - 2);
    const WorldPoint a = road[seg], b = road[seg + 1];
    const double len = std::hypot(b.x - a.x, b.y - a.y);
    if (len < 20.0) return 0.0;
    const double ux = (b.x - a.x) / len, uy = (b.y - a.y) / len;
    const bool forward = rng.Bernoulli(0.5);
    const double lane = (forward ? -1.0 : 1.0) * 0.22 * lay_.road_width;
    double s = rng.Uniform(5.0, len - 15.0);
    double covered = 0.0;
    const int n = rng.Int(2, 4);
    for (int i = 0; i < n && s < len - 5.0; ++i) {
      Instance in =
          NewInstance(ObjectClass::kDumpTruck, DrawKind(ObjectClass::kDumpTruck, rng), 31);
      in.hint.where = PoseHint::Where::kQueued;
      in.allow = kAllowRoad;
      in.in_usual_area = false;
      const Model m = ModelOf(in);
      const double half = 0.5 * (m.fu1 - m.fu0);
      s += half;
      in.x = a.x + ux * s - uy * lane, in.y = a.y + uy * s + ux * lane;
      in.yaw = std::atan2(uy, ux) + (forward ? 0.0 : kPi) + rng.Uniform(-0.04, 0.04);
      if (TryAdd(in, m, 0.3)) covered += (m.fu1 - m.fu0) * (m.fv1 - m.fv0);
      s += half + rng.Uniform(2.0, 6.0);
    }
    return covered;
  }

  double PlaceGroup(const AreaDef& a, const AreaFrame& f, Style st, double want, Rng& rng) {
    double covered = 0.0;
    const ObjectClass c = a.cls;
    const bool vehicle = c != ObjectClass::kConstructionMaterial;
    if (st == kRows || st == kAngled || st == kHerringbone || st == kGrid) {
      // Lanes across the area frame; objects side by side along each lane.
      const bool along_long = rng.Bernoulli(0.8);
      const double lane_yaw = f.yaw + ((f.hl >= f.hw) == along_long ? 0.0 : kPi / 2);
      const double lane_len = (lane_yaw == f.yaw) ? f.hl : f.hw;
      const double lane_wid = (lane_yaw == f.yaw) ? f.hw : f.hl;
      const AreaFrame lf{f.cx, f.cy, lane_yaw, lane_len, lane_wid};
      double angle = kPi / 2;
      if (st == kAngled || st == kHerringbone) angle = rng.Uniform(40.0, 60.0) * kPi / 180.0;
      const KindSpec* grid_kind = st == kGrid ? DrawKind(c, rng) : nullptr;
      double v = rng.Uniform(-lane_wid, -lane_wid + 2.0);
      int lane = 0;
      while (v < lane_wid && covered < want && lane < 8) {
        double u = -lane_len + rng.Uniform(0.0, 2.0);
        double lane_depth = 0.0;
        const double sign = st == kHerringbone && lane % 2 ? -1.0 : 1.0;
        int misses = 0;
        while (u < lane_len && covered < want && misses < 3) {
          Instance in =
              NewInstance(c, st == kGrid && grid_kind ? grid_kind : DrawKind(c, rng), 41 + lane);
          in.hint.where = PoseHint::Where::kParked;
          in.hint.max_radius = 3.0;
          in.max_pile_height = 2.0;
          const Model m = ModelOf(in);
          const double yaw_rel = vehicle ? sign * angle + (rng.Bernoulli(0.3) ? kPi : 0.0) : 0.0;
          const double L = m.fu1 - m.fu0, W = m.fv1 - m.fv0;
          const double along =
              0.5 * (std::abs(L * std::cos(yaw_rel)) + std::abs(W * std::sin(yaw_rel)));
          const double across =
              0.5 * (std::abs(L * std::sin(yaw_rel)) + std::abs(W * std::cos(yaw_rel)));
          u += along;
          const WorldPoint p = AreaPoint(lf, u, v + across);
          in.x = p.x, in.y = p.y;
          in.yaw = lane_yaw + yaw_rel + rng.Normal() * (vehicle ? 0.03 : 0.01);
          const OrientedBox box = FootprintBox(m, in.x, in.y, in.yaw);
          const double gap = rng.Uniform(style_.gap_lo, style_.gap_hi);
          if (BoxInArea(a, box, 0.3) && TryAdd(in, m, std::min(0.25, gap))) {
            covered += L * W;
            lane_depth = std::max(lane_depth, 2 * across);
            misses = 0;
          } else {
            ++misses;
          }
          u += along + gap;
        }
        v += std::max(lane_depth, 2.0) + rng.Uniform(style_.aisle_lo, style_.aisle_hi);
        ++lane;
      }
      return covered;
    }
    if (st == kCluster) {
      const WorldPoint c0 = AreaPoint(f, rng.Uniform(-f.hl, f.hl), rng.Uniform(-f.hw, f.hw));
      const int n = rng.Int(2, 5);
      double cx = c0.x, cy = c0.y;
      for (int i = 0, tries = 0; i < n && tries < 20; ++tries) {
        Instance in = NewInstance(c, DrawKind(c, rng), 51);
        in.hint.max_radius = 3.0;
        in.max_pile_height = 2.0;
        const Model m = ModelOf(in);
        const double r = 0.5 * std::hypot(m.fu1 - m.fu0, m.fv1 - m.fv0);
        const double dir = rng.Uniform(-kPi, kPi);
        const double dist = i == 0 ? 0.0 : r + rng.Uniform(0.2, 1.0);
        in.x = cx + std::cos(dir) * dist, in.y = cy + std::sin(dir) * dist;
        in.yaw = rng.Uniform(-kPi, kPi);
        const OrientedBox box = FootprintBox(m, in.x, in.y, in.yaw);
        if (BoxInArea(a, box, 0.5) && TryAdd(in, m, 0.2)) {
          covered += box.length * box.width;
          cx = in.x, cy = in.y;
          ++i;
        }
      }
      return covered;
    }
    // Scatter.
    for (int k = 0; k < 8 && covered < want; ++k) {
      Instance in = NewInstance(c, DrawKind(c, rng), 61);
      in.hint.max_radius = 3.0;
      in.max_pile_height = 2.0;
      const Model m = ModelOf(in);
      const WorldPoint p = AreaPoint(f, rng.Uniform(-f.hl, f.hl), rng.Uniform(-f.hw, f.hw));
      in.x = p.x, in.y = p.y, in.yaw = rng.Uniform(-kPi, kPi);
      const OrientedBox box = FootprintBox(m, in.x, in.y, in.yaw);
      if (BoxInArea(a, box, 0.5) && TryAdd(in, m, 0.6)) covered += box.length * box.width;
    }
    return covered;
  }

  // Noise of a block: people beside machines, cones and barriers along roads and pits, fences,
  // toilets, light towers, generators, bushes near the border, poles.
  void PlaceNoise(const Rect& b, int block) {
    Rng rng(cfg_.seed,
            {static_cast<std::uint64_t>(day_), static_cast<std::uint64_t>(block), 0x4E4F4953ull});
    // People beside machines and vehicles.
    const std::size_t n_objects = out_->size();
    for (std::size_t i = 0; i < n_objects; ++i) {
      const Instance& host = (*out_)[i];
      if (host.static_index >= 0) continue;
      const ObjectClass hc = host.object_class;
      if (hc == ObjectClass::kSediment || hc == ObjectClass::kNoise ||
          hc == ObjectClass::kConstructionMaterial)
        continue;
      if (!b.Contains(host.x, host.y) || !rng.Bernoulli(style_.people_near)) continue;
      const OrientedBox hb = boxes_[i];
      const int n = rng.Int(1, 2);
      for (int k = 0; k < n; ++k) {
        Instance in = NewInstance(ObjectClass::kNoise, PersonKind(), 71);
        in.allow = kAllowRoad | kAllowPit;
        in.classic_person = fam_ == 0;
        const double side = rng.Bernoulli(0.5) ? 1.0 : -1.0;
        const double u = rng.Uniform(-0.5, 0.5) * hb.length;
        const double v = side * (0.5 * hb.width + rng.Uniform(0.5, 3.0));
        in.x = hb.center.x + u * std::cos(hb.yaw) - v * std::sin(hb.yaw);
        in.y = hb.center.y + u * std::sin(hb.yaw) + v * std::cos(hb.yaw);
        in.yaw = rng.Uniform(-kPi, kPi);
        (void)TryAdd(in, ModelOf(in), 0.2);
      }
    }
    const int count = static_cast<int>(std::lround(b.w() * b.h() * style_.noise_per_m2 *
                                                   rng.Uniform(0.6, 1.4) * cfg_.object_density));
    for (int k = 0, tries = 0; k < count && tries < count * 8; ++tries) {
      const KindSpec* kind = DrawKind(ObjectClass::kNoise, rng);
      Instance in = NewInstance(ObjectClass::kNoise, kind, 81);
      in.x = rng.Uniform(b.x0, b.x1), in.y = rng.Uniform(b.y0, b.y1);
      in.yaw = rng.Uniform(-kPi, kPi);
      const std::string name = kind != nullptr ? kind->name : "";
      if ((name == "traffic_cone" || name == "cone_bar" || name == "water_barrier") &&
          !lay_.roads.empty() && rng.Bernoulli(0.7)) {
        // Along a road edge.
        const auto& road = lay_.roads[rng.Int(0, static_cast<int>(lay_.roads.size()) - 1)];
        const int seg = rng.Int(0, static_cast<int>(road.size()) - 2);
        const WorldPoint p0 = road[seg], p1 = road[seg + 1];
        const double t = rng.Uniform(0.0, 1.0), len = std::hypot(p1.x - p0.x, p1.y - p0.y);
        if (len < 1.0) continue;
        const double nx = -(p1.y - p0.y) / len, ny = (p1.x - p0.x) / len;
        const double off = (rng.Bernoulli(0.5) ? 1.0 : -1.0) *
                           (0.5 * lay_.road_width + 0.6 + rng.Uniform(0.0, 0.8));
        in.x = p0.x + (p1.x - p0.x) * t + nx * off;
        in.y = p0.y + (p1.y - p0.y) * t + ny * off;
        in.yaw = std::atan2(p1.y - p0.y, p1.x - p0.x);
      } else if (name == "fence_panel" && rng.Bernoulli(0.6)) {
        // Along the site boundary.
        const int side = rng.Int(0, 3);
        const double inset = rng.Uniform(0.8, 2.5);
        if (side < 2) {
          in.y = side == 0 ? inset : lay_.height - inset;
          in.yaw = 0.0;
        } else {
          in.x = side == 2 ? inset : lay_.width - inset;
          in.yaw = kPi / 2;
        }
      } else if (name == "bush" && rng.Bernoulli(0.7)) {
        const double inset = rng.Uniform(1.0, 8.0);
        if (rng.Bernoulli(0.5))
          in.x = rng.Bernoulli(0.5) ? inset : lay_.width - inset;
        else
          in.y = rng.Bernoulli(0.5) ? inset : lay_.height - inset;
      } else if (name == "light_tower" && rng.Bernoulli(0.7)) {
        for (const EarthworkState& w : works_[day_]) {
          if (w.type != EarthworkState::Type::kPit || !b.Contains(w.outer.cx, w.outer.cy)) continue;
          const WorldPoint p =
              AreaPoint(w.outer, (w.outer.hl + 3.0) * (rng.Bernoulli(0.5) ? 1 : -1),
                        rng.Uniform(-w.outer.hw, w.outer.hw));
          in.x = p.x, in.y = p.y;
          break;
        }
      }
      if (!b.Contains(in.x, in.y)) continue;
      if (TryAdd(in, ModelOf(in), 0.3)) ++k;
    }
  }

  const KindSpec* PersonKind() const { return fam_ == 0 ? nullptr : FindKind("person"); }

  const SimConfig& cfg_;
  const LayoutData& lay_;
  const std::vector<std::vector<EarthworkState>>& works_;
  const int fam_;
  const FamilyStyle style_;
  int day_ = 0;
  std::vector<Instance>* out_ = nullptr;
  std::vector<OrientedBox> boxes_;  // footprint of (*out_)[i]
  std::int64_t next_id_ = 0;
  Occupancy occ_;
};

}  // namespace

OrientedBox FootprintBox(const Model& m, double x, double y, double yaw) {
  const double cu = 0.5 * (m.fu0 + m.fu1), cv = 0.5 * (m.fv0 + m.fv1);
  const double c = std::cos(yaw), s = std::sin(yaw);
  OrientedBox b;
  b.center = {x + cu * c - cv * s, y + cu * s + cv * c};
  b.length = m.fu1 - m.fu0;
  b.width = m.fv1 - m.fv0;
  b.yaw = yaw;
  return b;
}

Model InstanceModel(const SimConfig& cfg, const LayoutData& lay, const Instance& in) {
  if (in.static_index >= 0) {
    Model m = ModelFromClassic(lay.statics[in.static_index].shape);
    m.pose = "static";
    return m;
  }
  if (in.kind == nullptr) {
    if (in.classic_person) {
      Rng rng(in.seed, {0x50455253ull});
      return ModelFromClassic(MakePerson(rng));
    }
    return BuildClassicModel(in.object_class, in.seed, in.max_pile_height);
  }
  return BuildModel(cfg.object_family, *in.kind, in.seed, in.hint);
}

std::vector<std::vector<Instance>> PlanObjects(
    const SimConfig& cfg, const LayoutData& lay,
    const std::vector<std::vector<EarthworkState>>& works) {
  Planner p(cfg, lay, works);
  return p.Run();
}

}  // namespace digmap::sim::internal
