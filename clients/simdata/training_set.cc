// Labelled simulated sites and training over them.
#include "clients/simdata/training_set.h"

#include <atomic>
#include <map>
#include <mutex>
#include <thread>

#include "absl/strings/str_cat.h"
#include "clients/simdata/default_models.h"
#include "core/common/status_macros.h"

namespace digmap::simdata {

absl::Status SiteSpace::Validate() const {
  if (families.empty()) return absl::InvalidArgumentError("SiteSpace: no families");
  for (int f : families) {
    if (f < 0 || f > 3) return absl::InvalidArgumentError(absl::StrCat("SiteSpace: family ", f));
  }
  if (sites_per_family < 1 || days < 1) {
    return absl::InvalidArgumentError("SiteSpace: sites_per_family and days must be >= 1");
  }
  return absl::OkStatus();
}

std::vector<sim::SimConfig> SiteConfigs(const SiteSpace& space) {
  std::vector<sim::SimConfig> out;
  for (int f : space.families) {
    for (int k = 0; k < space.sites_per_family; ++k) {
      sim::SimConfig c;
      c.seed = space.seed * 1000 + 100 * static_cast<std::uint64_t>(f) + k;
      c.width_m = space.width_m;
      c.height_m = space.height_m;
      c.num_days = space.days;
      c.object_family = f;
      c.terrain_family = f;
      c.sensor_family = f;
      c.layout = f == 0 ? k % 2 : space.layout;
      out.push_back(c);
    }
  }
  return out;
}

int FamilyOf(const sim::SimConfig& config) { return config.object_family; }

absl::StatusOr<LabelledSite> MakeLabelledSite(const sim::SimConfig& config,
                                              const pipeline::PerceptionParams& params,
                                              const CancelToken& cancel) {
  DIGMAP_ASSIGN_OR_RETURN(sim::SiteSimulator simulator, sim::SiteSimulator::Create(config));
  LabelledSite site;
  site.config = config;
  site.family = FamilyOf(config);
  std::vector<pipeline::FlightTruth> truths;
  for (int d = 0; d < config.num_days; ++d) {
    DIGMAP_RETURN_IF_ERROR(cancel.Check());
    DIGMAP_ASSIGN_OR_RETURN(sim::DayFlight day, simulator.Day(d));
    truths.push_back(TruthFromSim(day, params.clusters.min_height_m));
    site.dems.push_back(std::move(day.dem));
    site.true_grounds.push_back(std::move(day.truth.ground));
  }
  std::vector<const LayeredRaster*> ptrs;
  for (const LayeredRaster& d : site.dems) ptrs.push_back(&d);
  DIGMAP_ASSIGN_OR_RETURN(site.flights,
                          pipeline::SegmentLabelledDays(ptrs, truths, params, {}, cancel));
  return site;
}

absl::StatusOr<std::vector<LabelledSite>> MakeLabelledSites(
    std::span<const sim::SimConfig> configs, const pipeline::PerceptionParams& params,
    int threads, const CancelToken& cancel) {
  std::vector<absl::StatusOr<LabelledSite>> results;
  results.reserve(configs.size());
  for (std::size_t i = 0; i < configs.size(); ++i) results.emplace_back(absl::UnknownError("not run"));
  std::atomic<std::size_t> next{0};
  auto work = [&] {
    for (std::size_t i = next++; i < configs.size(); i = next++) {
      results[i] = MakeLabelledSite(configs[i], params, cancel);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::max(1, threads); ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
  std::vector<LabelledSite> out;
  for (std::size_t i = 0; i < results.size(); ++i) {
    if (!results[i].ok()) {
      return absl::Status(results[i].status().code(),
                          absl::StrCat("site ", i, " (seed ", configs[i].seed, "): ",
                                       results[i].status().message()));
    }
    out.push_back(*std::move(results[i]));
  }
  return out;
}

absl::StatusOr<pipeline::PerceptionModel> TrainOnSites(
    std::span<const LabelledSite* const> sites, const pipeline::TrainParams& train,
    const CancelToken& cancel) {
  // The last site of each family with at least two sites validates.
  std::map<int, std::vector<const LabelledSite*>> by_family;
  for (const LabelledSite* s : sites) by_family[s->family].push_back(s);
  std::vector<const pipeline::LabelledFlight*> tr, va;
  for (const auto& [family, list] : by_family) {
    for (std::size_t k = 0; k < list.size(); ++k) {
      const bool validate = list.size() >= 2 && k + 1 == list.size();
      for (const pipeline::LabelledFlight& f : list[k]->flights) {
        (validate ? va : tr).push_back(&f);
      }
    }
  }
  if (tr.empty()) return absl::InvalidArgumentError("TrainOnSites: no training flights");
  return pipeline::TrainModel(tr, va, train, cancel);
}

}  // namespace digmap::simdata
