// Incremental multi-day fusion of per-class potential fields (eq. 4), with recency weights.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/cancel.h"
#include "core/common/object_class.h"
#include "core/fuse/potential_field.h"
#include "core/grid/layer.h"
#include "core/grid/site_grid.h"
#include "core/objects/detection.h"

namespace digmap::fuse {

// The id of a fused day: unique within one FusedMap (digmapd uses the flight id, tools any
// distinct numbers).
struct DayId {
  std::int64_t value = 0;
  friend auto operator<=>(const DayId&, const DayId&) = default;
};

// Fields are stored in square tiles of kTileSize x kTileSize cells; absent tiles are 0.
inline constexpr int kTileSize = 64;
inline constexpr int kTileCells = kTileSize * kTileSize;

struct FusionParams {
  PotentialParams potential;
  // Recency weighting: a day `a` days older than the newest active day weighs 0.5^(a / h).
  // 0 = every day weighs the same (the paper's plain mean, eq. 4). [days]
  double half_life_days = 0.0;
  // Only the `window_days` most recent days (by time; measurements, not calendar days) are
  // fused, so a layout change (Fig. 9) shows up. 0 = all days. Older days stay stored and
  // come back when newer ones are deleted.
  int window_days = 0;

  [[nodiscard]] absl::Status Validate() const;
};

// A read-only snapshot of one class's fused field: sparse tiles of float, shared between
// copies (cheap to copy; immutable). Absent tiles are 0.
class FusedField {
 public:
  FusedField() = default;
  // A field from a dense layer (NaN counts as 0), for tests and tools.
  [[nodiscard]] static FusedField FromLayer(const Layer& layer);

  [[nodiscard]] int rows() const { return rows_; }
  [[nodiscard]] int cols() const { return cols_; }
  [[nodiscard]] int tiles_x() const { return tiles_x_; }
  [[nodiscard]] int tiles_y() const { return tiles_y_; }
  [[nodiscard]] bool empty() const { return num_tiles_present_ == 0; }
  // Value at a cell inside the grid (unchecked).
  [[nodiscard]] float At(int row, int col) const {
    const auto& t = tiles_[static_cast<std::size_t>(row / kTileSize) * tiles_x_ + col / kTileSize];
    return t ? t[static_cast<std::size_t>(row % kTileSize) * kTileSize + col % kTileSize] : 0.0f;
  }
  // The tile (kTileCells floats, row-major) or nullptr when it is all zero.
  [[nodiscard]] const float* Tile(int ty, int tx) const {
    return tiles_[static_cast<std::size_t>(ty) * tiles_x_ + tx].get();
  }
  // Dense copy (0 where absent).
  [[nodiscard]] Layer ToLayer() const;

 private:
  friend class FusedMap;
  int rows_ = 0, cols_ = 0, tiles_x_ = 0, tiles_y_ = 0;
  int num_tiles_present_ = 0;
  std::vector<std::shared_ptr<const float[]>> tiles_;
};

// Fused per-class potential fields of many days, updated incrementally.
//
// Each day's per-class field (eq. 3) is computed once when the day is added and kept
// quantized to uint8 in sparse tiles (value q/255; absolute error <= 1/510 ~ 0.002 per day,
// hence also in the fused mean; 0 and 1 are exact). The fused field (eq. 4, or the
// recency-weighted mean) is a running weighted sum over the active days, so adding or
// deleting a day touches only that day's tiles (plus the day that enters or leaves the
// window). Weights are kept relative to a reference time; when they drift past 2^+-60 the
// sums are rebuilt from the stored day fields (no field is recomputed).
//
// Not thread-safe for concurrent mutation; const methods may run concurrently.
class FusedMap {
 public:
  // INVALID_ARGUMENT for a bad grid or params.
  [[nodiscard]] static absl::StatusOr<FusedMap> Create(const SiteGrid& grid,
                                                       const FusionParams& params = {});
  FusedMap(FusedMap&&) noexcept;
  FusedMap& operator=(FusedMap&&) noexcept;
  ~FusedMap();

  // Adds (or replaces) day `day_id` flown at `time_days` (any monotone day count, e.g. days
  // since the first flight). Detections whose footprint lies outside the grid contribute
  // nothing. INVALID_ARGUMENT for a non-finite time; CANCELLED / DEADLINE_EXCEEDED leaves
  // the map unchanged.
  absl::Status AddDay(DayId day_id, double time_days, const std::vector<Detection>& detections,
                      const CancelToken& cancel = {});
  // NOT_FOUND when the day is unknown.
  absl::Status RemoveDay(DayId day_id);

  [[nodiscard]] const SiteGrid& grid() const;
  [[nodiscard]] const FusionParams& params() const;
  [[nodiscard]] int num_days() const;
  // Ids of the days that are fused now (all of them unless window_days limits it), oldest
  // first.
  [[nodiscard]] std::vector<DayId> active_days() const;
  // Normalized weight of each active day (same order as active_days(); sums to 1).
  [[nodiscard]] std::vector<double> active_weights() const;

  // Fused potential of class `c` at a cell inside the grid; 0 with no days.
  [[nodiscard]] float Potential(ObjectClass c, CellIndex cell) const;
  // Snapshot of the fused field of `c`.
  [[nodiscard]] FusedField Field(ObjectClass c) const;
  // One stored day's (quantized) field; 0 for an unknown day.
  [[nodiscard]] float DayPotential(DayId day_id, ObjectClass c, CellIndex cell) const;
  // Number of active days whose field of `c` is positive at one or more of `cells`.
  [[nodiscard]] int DaysObserved(ObjectClass c, const std::vector<CellIndex>& cells) const;

  // Bytes held by the stored day fields and the running sums.
  [[nodiscard]] std::size_t MemoryBytes() const;

 private:
  struct Impl;
  explicit FusedMap(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace digmap::fuse
