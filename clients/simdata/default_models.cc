// Default models trained on simulated days.
#include "clients/simdata/default_models.h"

#include "core/common/status_macros.h"
#include "core/ground/ground.h"
#include "core/pipeline/surface_training.h"

namespace digmap::simdata {

pipeline::FlightTruth TruthFromSim(const sim::DayFlight& day, double min_height_m) {
  pipeline::FlightTruth truth;
  const Layer* top = nullptr;
  if (day.dem.Has(layers::kMax)) {
    top = &day.dem.at(layers::kMax);
  } else if (day.dem.Has(layers::kElevation)) {
    top = &day.dem.at(layers::kElevation);
  }
  const Layer& ground = day.truth.ground;
  for (const sim::TruthObject& o : day.truth.objects) {
    pipeline::LabelledObject lo;
    lo.object_class = o.object_class;
    if (day.truth.cells_are_true_surface) {
      // The family simulator's cells already are the true surface above min height (0.5 m).
      lo.cells = o.cells;
      if (!lo.cells.empty()) truth.objects.push_back(std::move(lo));
      continue;
    }
    for (CellIndex c : o.cells) {
      if (top == nullptr || c.row < 0 || c.row >= top->rows() || c.col < 0 ||
          c.col >= top->cols()) {
        continue;
      }
      const float z = top->at(c);
      const float g = ground.ValueOr(c, kMissing);
      if (IsMissing(z) || IsMissing(g) || !(z - g > min_height_m)) continue;
      lo.cells.push_back(c);
    }
    if (!lo.cells.empty()) truth.objects.push_back(std::move(lo));
  }
  return truth;
}

SiteSpace DefaultModelSpace() {
  SiteSpace space;
  space.families = {0, 1, 2, 3};
  space.sites_per_family = 4;
  space.days = 3;
  return space;
}

absl::StatusOr<pipeline::PerceptionModel> TrainDefaultModel(const SiteSpace& space,
                                                            const pipeline::PerceptionParams& params,
                                                            const pipeline::TrainParams& train,
                                                            int threads, const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(space.Validate());
  const std::vector<sim::SimConfig> configs = SiteConfigs(space);
  DIGMAP_ASSIGN_OR_RETURN(std::vector<LabelledSite> sites,
                          MakeLabelledSites(configs, params, threads, cancel));
  std::vector<const LabelledSite*> ptrs;
  for (const LabelledSite& s : sites) ptrs.push_back(&s);
  return TrainOnSites(ptrs, train, cancel);
}

absl::StatusOr<pipeline::PerceptionModel> TrainOnSimulatedSite(
    const sim::SimConfig& config, const pipeline::PerceptionParams& params,
    const pipeline::TrainParams& train, const CancelToken& cancel) {
  DIGMAP_ASSIGN_OR_RETURN(sim::SiteSimulator simulator, sim::SiteSimulator::Create(config));
  if (config.num_days < 2) {
    return absl::InvalidArgumentError("the default model needs at least 2 simulated days");
  }
  std::vector<LayeredRaster> dems;
  std::vector<pipeline::FlightTruth> truths;
  for (int d = 0; d < config.num_days; ++d) {
    DIGMAP_RETURN_IF_ERROR(cancel.Check());
    DIGMAP_ASSIGN_OR_RETURN(sim::DayFlight day, simulator.Day(d));
    truths.push_back(TruthFromSim(day, params.clusters.min_height_m));
    dems.push_back(std::move(day.dem));
  }
  std::vector<const LayeredRaster*> ptrs;
  for (const LayeredRaster& d : dems) ptrs.push_back(&d);
  DIGMAP_ASSIGN_OR_RETURN(std::vector<pipeline::LabelledFlight> flights,
                          pipeline::SegmentLabelledDays(ptrs, truths, params, {}, cancel));
  std::vector<const pipeline::LabelledFlight*> tr, val;
  for (std::size_t k = 0; k < flights.size(); ++k) {
    (k + 1 == flights.size() ? val : tr).push_back(&flights[k]);
  }
  return pipeline::TrainModel(tr, val, train, cancel);
}

sim::SimConfig DefaultSurfaceSimConfig() {
  sim::SimConfig cfg = sim::SimConfig::Default();
  cfg.with_ortho = true;
  cfg.num_days = 4;
  return cfg;
}

absl::StatusOr<surface::ColourDepthClassifier> TrainDefaultSurfaceModel(
    const sim::SimConfig& config, const surface::ColourDepthParams& params) {
  if (!config.with_ortho) return absl::InvalidArgumentError("the config renders no orthophoto");
  DIGMAP_ASSIGN_OR_RETURN(sim::SiteSimulator simulator, sim::SiteSimulator::Create(config));
  DIGMAP_ASSIGN_OR_RETURN(surface::ColourDepthClassifier model,
                          surface::ColourDepthClassifier::Create(
                              params, pipeline::SurfaceClassNames()));
  sim::DayFlight day;
  Layer hag;
  for (int d = 0; d < config.num_days; ++d) {
    DIGMAP_RETURN_IF_ERROR(simulator.DayInto(d, &day));
    const Layer& top =
        day.dem.Has(layers::kMax) ? day.dem.at(layers::kMax) : day.dem.at(layers::kElevation);
    const Layer& ground = day.truth.ground;
    DIGMAP_RETURN_IF_ERROR(ground::ComputeHeightAboveGround(top, ground, ground, hag));
    const surface::ColourDepthImage image{day.ortho->rows, day.ortho->cols, day.ortho->rgb, &hag};
    DIGMAP_RETURN_IF_ERROR(model.Train(image, day.ortho->surface));
  }
  return model;
}

}  // namespace digmap::simdata
