// Incremental multi-day fusion of per-class potential fields.
#include "core/fuse/fused_map.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"

namespace digmap::fuse {
namespace {

constexpr double kRebaseExponent = 60.0;

// One day's field of one class: sorted tile ids and kTileCells bytes per tile.
struct SparseTiles8 {
  std::vector<std::uint32_t> ids;
  std::vector<std::uint8_t> data;

  [[nodiscard]] const std::uint8_t* Find(std::uint32_t id) const {
    const auto it = std::lower_bound(ids.begin(), ids.end(), id);
    if (it == ids.end() || *it != id) return nullptr;
    return data.data() + static_cast<std::size_t>(it - ids.begin()) * kTileCells;
  }
  [[nodiscard]] std::size_t bytes() const { return data.size() + ids.size() * 4; }
};

struct DayRecord {
  DayId id;
  double time = 0.0;
  std::array<SparseTiles8, kNumObjectClasses> fields;
};

struct ClassSums {
  std::vector<std::unique_ptr<float[]>> tiles;  // sum of weight * q (q in 0..255)
  std::vector<std::int32_t> count;              // active days with this tile present
};

}  // namespace

struct FusedMap::Impl {
  SiteGrid grid;
  FusionParams params;
  int tiles_x = 0, tiles_y = 0;
  std::vector<DayRecord> days;
  std::vector<DayId> active;  // oldest first
  std::array<ClassSums, kNumObjectClasses> sums;
  double t_ref = 0.0;
  bool has_ref = false;
  double weight_sum = 0.0;  // sum of active weights (relative to t_ref)
  // Scratch for computing a day's fields (reused, so no fresh page faults per day).
  std::vector<std::int32_t> slot;
  std::vector<std::unique_ptr<float[]>> scratch;
  std::vector<std::uint32_t> touched;
  std::vector<std::unique_ptr<float[]>> free_tiles;  // released sum tiles, for reuse
  ObjectStamper stamper;

  [[nodiscard]] std::size_t num_tiles() const {
    return static_cast<std::size_t>(tiles_x) * tiles_y;
  }
  [[nodiscard]] double Weight(double t) const {
    return params.half_life_days > 0.0 ? std::exp2((t - t_ref) / params.half_life_days) : 1.0;
  }
  [[nodiscard]] const DayRecord* FindDay(DayId id) const {
    for (const DayRecord& d : days)
      if (d.id == id) return &d;
    return nullptr;
  }

  std::unique_ptr<float[]> NewTile() {
    if (!free_tiles.empty()) {
      auto t = std::move(free_tiles.back());
      free_tiles.pop_back();
      std::fill(t.get(), t.get() + kTileCells, 0.0f);
      return t;
    }
    return std::unique_ptr<float[]>(new float[kTileCells]());
  }

  absl::Status ComputeDay(const std::vector<Detection>& detections, DayRecord& rec,
                          const CancelToken& cancel) {
    if (slot.size() != num_tiles()) slot.assign(num_tiles(), -1);
    std::array<std::vector<const Detection*>, kNumObjectClasses> by_class;
    for (const Detection& d : detections) by_class[ToIndex(d.object_class)].push_back(&d);
    int polled = 0;
    absl::Status status;
    for (int ci = 0; ci < kNumObjectClasses && status.ok(); ++ci) {
      if (by_class[ci].empty()) continue;
      touched.clear();
      for (const Detection* d : by_class[ci]) {
        if (++polled % 64 == 0) {
          status = cancel.Check();
          if (!status.ok()) break;
        }
        stamper.Stamp(grid, d->footprint.cells, params.potential, [&](int r, int c, float f) {
          const std::uint32_t tid =
              static_cast<std::uint32_t>((r / kTileSize) * tiles_x + c / kTileSize);
          std::int32_t s = slot[tid];
          if (s < 0) {
            s = static_cast<std::int32_t>(touched.size());
            slot[tid] = s;
            touched.push_back(tid);
            if (scratch.size() < touched.size())
              scratch.emplace_back(new float[kTileCells]());
          }
          scratch[s][(r % kTileSize) * kTileSize + c % kTileSize] += f;
        });
      }
      // Quantize the touched tiles in id order; always reset the scratch.
      std::vector<std::pair<std::uint32_t, std::int32_t>> order;
      order.reserve(touched.size());
      for (std::uint32_t tid : touched) order.emplace_back(tid, slot[tid]);
      std::sort(order.begin(), order.end());
      SparseTiles8& out = rec.fields[ci];
      for (const auto& [tid, s] : order) {
        float* acc = scratch[s].get();
        if (status.ok()) {
          const std::size_t base = out.data.size();
          out.data.resize(base + kTileCells);
          std::uint8_t* q = out.data.data() + base;
          bool any = false;
          for (int k = 0; k < kTileCells; ++k) {
            const float v = std::min(acc[k], 1.0f);
            q[k] = static_cast<std::uint8_t>(std::lround(v * 255.0f));
            any |= q[k] != 0;
          }
          if (any) {
            out.ids.push_back(tid);
          } else {
            out.data.resize(base);
          }
        }
        std::fill(acc, acc + kTileCells, 0.0f);
        slot[tid] = -1;
      }
      out.data.shrink_to_fit();
    }
    return status;
  }

  // Adds (sign +1) or subtracts (-1) a day's fields to the running sums.
  void Apply(const DayRecord& rec, int sign) {
    const double w = Weight(rec.time);
    const float fw = static_cast<float>(sign * w);
    for (int ci = 0; ci < kNumObjectClasses; ++ci) {
      const SparseTiles8& f = rec.fields[ci];
      ClassSums& cs = sums[ci];
      for (std::size_t k = 0; k < f.ids.size(); ++k) {
        const std::uint32_t tid = f.ids[k];
        const std::uint8_t* q = f.data.data() + k * kTileCells;
        if (!cs.tiles[tid]) cs.tiles[tid] = NewTile();
        float* s = cs.tiles[tid].get();
        for (int i = 0; i < kTileCells; ++i) s[i] += fw * static_cast<float>(q[i]);
        cs.count[tid] += sign;
        if (cs.count[tid] == 0) free_tiles.push_back(std::move(cs.tiles[tid]));
      }
    }
    weight_sum += sign * w;
  }

  void ClearSums() {
    for (ClassSums& cs : sums) {
      for (auto& t : cs.tiles)
        if (t) free_tiles.push_back(std::move(t));
      std::fill(cs.count.begin(), cs.count.end(), 0);
    }
    weight_sum = 0.0;
  }

  [[nodiscard]] std::vector<DayId> ComputeActive() const {
    std::vector<const DayRecord*> order;
    for (const DayRecord& d : days) order.push_back(&d);
    std::sort(order.begin(), order.end(), [](const DayRecord* a, const DayRecord* b) {
      return a->time != b->time ? a->time < b->time : a->id < b->id;
    });
    std::size_t first = 0;
    if (params.window_days > 0 && order.size() > static_cast<std::size_t>(params.window_days))
      first = order.size() - static_cast<std::size_t>(params.window_days);
    std::vector<DayId> ids;
    for (std::size_t i = first; i < order.size(); ++i) ids.push_back(order[i]->id);
    return ids;
  }

  // Brings the sums from the `active` set to the newly computed one.
  void Reactivate() {
    const std::vector<DayId> next = ComputeActive();
    bool rebase = false;
    if (params.half_life_days > 0.0 && !next.empty()) {
      if (!has_ref) {
        t_ref = FindDay(next.back())->time;
        has_ref = true;
      }
      for (const DayId id : next) {
        const double e = (FindDay(id)->time - t_ref) / params.half_life_days;
        if (std::abs(e) > kRebaseExponent) rebase = true;
      }
    }
    if (rebase) {
      ClearSums();
      t_ref = FindDay(next.back())->time;
      for (const DayId id : next) Apply(*FindDay(id), +1);
    } else {
      for (const DayId id : active)
        if (std::find(next.begin(), next.end(), id) == next.end()) Apply(*FindDay(id), -1);
      for (const DayId id : next)
        if (std::find(active.begin(), active.end(), id) == active.end()) Apply(*FindDay(id), +1);
    }
    active = next;
    if (active.empty()) ClearSums();
  }
};

absl::Status FusionParams::Validate() const {
  DIGMAP_RETURN_IF_ERROR(potential.Validate());
  if (!(half_life_days >= 0.0) || !std::isfinite(half_life_days))
    return absl::InvalidArgumentError(
        absl::StrCat("FusionParams.half_life_days must be finite and >= 0, got ", half_life_days));
  if (window_days < 0)
    return absl::InvalidArgumentError(
        absl::StrCat("FusionParams.window_days must be >= 0, got ", window_days));
  return absl::OkStatus();
}

FusedField FusedField::FromLayer(const Layer& layer) {
  FusedField f;
  f.rows_ = layer.rows();
  f.cols_ = layer.cols();
  f.tiles_x_ = (f.cols_ + kTileSize - 1) / kTileSize;
  f.tiles_y_ = (f.rows_ + kTileSize - 1) / kTileSize;
  f.tiles_.resize(static_cast<std::size_t>(f.tiles_x_) * f.tiles_y_);
  for (int ty = 0; ty < f.tiles_y_; ++ty) {
    for (int tx = 0; tx < f.tiles_x_; ++tx) {
      std::shared_ptr<float[]> t;
      for (int r = ty * kTileSize; r < std::min(f.rows_, (ty + 1) * kTileSize); ++r) {
        for (int c = tx * kTileSize; c < std::min(f.cols_, (tx + 1) * kTileSize); ++c) {
          const float v = layer.at(r, c);
          if (IsMissing(v) || v == 0.0f) continue;
          if (!t) t = std::shared_ptr<float[]>(new float[kTileCells]());
          t[(r % kTileSize) * kTileSize + c % kTileSize] = v;
        }
      }
      if (t) {
        f.tiles_[static_cast<std::size_t>(ty) * f.tiles_x_ + tx] = t;
        ++f.num_tiles_present_;
      }
    }
  }
  return f;
}

Layer FusedField::ToLayer() const {
  Layer out(rows_, cols_, 0.0f);
  for (int ty = 0; ty < tiles_y_; ++ty) {
    for (int tx = 0; tx < tiles_x_; ++tx) {
      const float* t = Tile(ty, tx);
      if (!t) continue;
      for (int r = ty * kTileSize; r < std::min(rows_, (ty + 1) * kTileSize); ++r)
        for (int c = tx * kTileSize; c < std::min(cols_, (tx + 1) * kTileSize); ++c)
          out.at(r, c) = t[(r % kTileSize) * kTileSize + c % kTileSize];
    }
  }
  return out;
}

absl::StatusOr<FusedMap> FusedMap::Create(const SiteGrid& grid, const FusionParams& params) {
  DIGMAP_RETURN_IF_ERROR(grid.Validate());
  DIGMAP_RETURN_IF_ERROR(params.Validate());
  auto impl = std::make_unique<Impl>();
  impl->grid = grid;
  impl->params = params;
  impl->tiles_x = (grid.cols + kTileSize - 1) / kTileSize;
  impl->tiles_y = (grid.rows + kTileSize - 1) / kTileSize;
  for (ClassSums& cs : impl->sums) {
    cs.tiles.resize(impl->num_tiles());
    cs.count.assign(impl->num_tiles(), 0);
  }
  return FusedMap(std::move(impl));
}

FusedMap::FusedMap(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
FusedMap::FusedMap(FusedMap&&) noexcept = default;
FusedMap& FusedMap::operator=(FusedMap&&) noexcept = default;
FusedMap::~FusedMap() = default;

absl::Status FusedMap::AddDay(DayId day_id, double time_days,
                              const std::vector<Detection>& detections,
                              const CancelToken& cancel) {
  if (!std::isfinite(time_days))
    return absl::InvalidArgumentError(absl::StrCat("AddDay: time_days not finite for day ", day_id.value));
  DayRecord rec;
  rec.id = day_id;
  rec.time = time_days;
  DIGMAP_RETURN_IF_ERROR(impl_->ComputeDay(detections, rec, cancel));
  auto& days = impl_->days;
  auto it = std::find_if(days.begin(), days.end(), [&](const DayRecord& d) { return d.id == day_id; });
  if (it != days.end()) {
    // Replace: take the old record out of the sums first.
    if (std::find(impl_->active.begin(), impl_->active.end(), day_id) != impl_->active.end()) {
      impl_->Apply(*it, -1);
      impl_->active.erase(std::find(impl_->active.begin(), impl_->active.end(), day_id));
    }
    *it = std::move(rec);
  } else {
    days.push_back(std::move(rec));
  }
  impl_->Reactivate();
  return absl::OkStatus();
}

absl::Status FusedMap::RemoveDay(DayId day_id) {
  auto& days = impl_->days;
  auto it = std::find_if(days.begin(), days.end(), [&](const DayRecord& d) { return d.id == day_id; });
  if (it == days.end()) return absl::NotFoundError(absl::StrCat("RemoveDay: no day ", day_id.value));
  auto a = std::find(impl_->active.begin(), impl_->active.end(), day_id);
  if (a != impl_->active.end()) {
    impl_->Apply(*it, -1);
    impl_->active.erase(a);
  }
  days.erase(it);
  impl_->Reactivate();
  return absl::OkStatus();
}

const SiteGrid& FusedMap::grid() const { return impl_->grid; }
const FusionParams& FusedMap::params() const { return impl_->params; }
int FusedMap::num_days() const { return static_cast<int>(impl_->days.size()); }
std::vector<DayId> FusedMap::active_days() const { return impl_->active; }

std::vector<double> FusedMap::active_weights() const {
  std::vector<double> w;
  for (const DayId id : impl_->active) w.push_back(impl_->Weight(impl_->FindDay(id)->time) / impl_->weight_sum);
  return w;
}

float FusedMap::Potential(ObjectClass c, CellIndex cell) const {
  if (impl_->weight_sum <= 0.0) return 0.0f;
  const std::size_t tid =
      static_cast<std::size_t>(cell.row / kTileSize) * impl_->tiles_x + cell.col / kTileSize;
  const auto& t = impl_->sums[ToIndex(c)].tiles[tid];
  if (!t) return 0.0f;
  const float s = t[(cell.row % kTileSize) * kTileSize + cell.col % kTileSize];
  // Same arithmetic as Field(), so snapshots and point queries agree exactly.
  const float inv = static_cast<float>(1.0 / (255.0 * impl_->weight_sum));
  return std::clamp(s * inv, 0.0f, 1.0f);
}

FusedField FusedMap::Field(ObjectClass c) const {
  FusedField f;
  f.rows_ = impl_->grid.rows;
  f.cols_ = impl_->grid.cols;
  f.tiles_x_ = impl_->tiles_x;
  f.tiles_y_ = impl_->tiles_y;
  f.tiles_.resize(impl_->num_tiles());
  if (impl_->weight_sum <= 0.0) return f;
  const float inv = static_cast<float>(1.0 / (255.0 * impl_->weight_sum));
  const ClassSums& cs = impl_->sums[ToIndex(c)];
  for (std::size_t tid = 0; tid < cs.tiles.size(); ++tid) {
    if (!cs.tiles[tid]) continue;
    std::shared_ptr<float[]> t(new float[kTileCells]);
    const float* s = cs.tiles[tid].get();
    for (int k = 0; k < kTileCells; ++k) t[k] = std::clamp(s[k] * inv, 0.0f, 1.0f);
    f.tiles_[tid] = std::move(t);
    ++f.num_tiles_present_;
  }
  return f;
}

float FusedMap::DayPotential(DayId day_id, ObjectClass c, CellIndex cell) const {
  const DayRecord* d = impl_->FindDay(day_id);
  if (!d || !impl_->grid.Contains(cell)) return 0.0f;
  const std::uint32_t tid =
      static_cast<std::uint32_t>((cell.row / kTileSize) * impl_->tiles_x + cell.col / kTileSize);
  const std::uint8_t* q = d->fields[ToIndex(c)].Find(tid);
  if (!q) return 0.0f;
  return q[(cell.row % kTileSize) * kTileSize + cell.col % kTileSize] / 255.0f;
}

int FusedMap::DaysObserved(ObjectClass c, const std::vector<CellIndex>& cells) const {
  int n = 0;
  for (const DayId id : impl_->active) {
    const SparseTiles8& f = impl_->FindDay(id)->fields[ToIndex(c)];
    if (f.ids.empty()) continue;
    std::uint32_t last_tid = UINT32_MAX;
    const std::uint8_t* q = nullptr;
    bool seen = false;
    for (const CellIndex& cell : cells) {
      if (!impl_->grid.Contains(cell)) continue;
      const std::uint32_t tid =
          static_cast<std::uint32_t>((cell.row / kTileSize) * impl_->tiles_x + cell.col / kTileSize);
      if (tid != last_tid) {
        q = f.Find(tid);
        last_tid = tid;
      }
      if (q && q[(cell.row % kTileSize) * kTileSize + cell.col % kTileSize] > 0) {
        seen = true;
        break;
      }
    }
    n += seen ? 1 : 0;
  }
  return n;
}

std::size_t FusedMap::MemoryBytes() const {
  std::size_t b = 0;
  for (const DayRecord& d : impl_->days)
    for (const SparseTiles8& f : d.fields) b += f.bytes();
  for (const ClassSums& cs : impl_->sums)
    for (const auto& t : cs.tiles)
      if (t) b += kTileCells * sizeof(float);
  return b;
}

}  // namespace digmap::fuse
