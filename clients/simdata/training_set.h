// Labelled simulated sites drawn from the simulator's families, the training recipe of the
// default model over them, and the held-out-family protocol's splits (docs/evaluation.md).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/common/cancel.h"
#include "core/pipeline/perception.h"
#include "core/pipeline/training.h"
#include "core/sim/site_simulator.h"

namespace digmap::simdata {

// One simulated site, its flights segmented in order (each seeing the earlier ones' grounds)
// and matched against the truth.
struct LabelledSite {
  sim::SimConfig config;
  int family = 0;  // the family on every axis (objects, terrain, sensor)
  std::vector<LayeredRaster> dems;
  std::vector<pipeline::LabelledFlight> flights;  // flights[k].dem points into dems
  std::vector<Layer> true_grounds;

  LabelledSite() = default;
  LabelledSite(LabelledSite&&) = default;
  LabelledSite& operator=(LabelledSite&&) = default;
  LabelledSite(const LabelledSite&) = delete;
  LabelledSite& operator=(const LabelledSite&) = delete;
};

// Which sites to draw.
struct SiteSpace {
  std::vector<int> families = {1, 2, 3};  // 0 = the classic simulator
  int sites_per_family = 4;
  int days = 3;
  double width_m = 160.0;   // [m]
  double height_m = 120.0;  // [m]
  std::uint64_t seed = 1;   // site k of family f gets seed * 1000 + 100 * f + k
  int layout = 2;           // the randomized layout (classic sites use layouts 0 and 1)

  [[nodiscard]] absl::Status Validate() const;
};

// The configs of the space, family by family, site index within family ascending.
[[nodiscard]] std::vector<sim::SimConfig> SiteConfigs(const SiteSpace& space);
[[nodiscard]] int FamilyOf(const sim::SimConfig& config);

// Simulates, segments and labels one site.
[[nodiscard]] absl::StatusOr<LabelledSite> MakeLabelledSite(const sim::SimConfig& config,
                                                            const pipeline::PerceptionParams& params,
                                                            const CancelToken& cancel = {});

// The same for many sites on `threads` threads (at least 1), in the order given.
[[nodiscard]] absl::StatusOr<std::vector<LabelledSite>> MakeLabelledSites(
    std::span<const sim::SimConfig> configs, const pipeline::PerceptionParams& params,
    int threads, const CancelToken& cancel = {});

// Trains on `sites`: the forest on every flight of every site but the validation ones (the
// last site of each family present, when a family has two or more), class weights and
// calibration on those.
[[nodiscard]] absl::StatusOr<pipeline::PerceptionModel> TrainOnSites(
    std::span<const LabelledSite* const> sites, const pipeline::TrainParams& train,
    const CancelToken& cancel = {});

}  // namespace digmap::simdata
