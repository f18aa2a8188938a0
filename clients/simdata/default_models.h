// Models trained on the simulator: the default perception model and the default surface
// model that a fresh digmapd loads from files the build writes (digmap-train-default), and
// the truth of a simulated day as the evaluation and training code read it. Not linked by
// digmapd: production code never depends on the simulator.
#pragma once

#include "absl/status/statusor.h"
#include "core/common/cancel.h"
#include "core/pipeline/evaluation.h"
#include "core/pipeline/perception.h"
#include "core/pipeline/training.h"
#include "clients/simdata/training_set.h"
#include "core/sim/site_simulator.h"
#include "core/surface/colour_depth.h"

namespace digmap::simdata {

// The truth of a simulated day: objects with their cells standing more than `min_height_m`
// above the day's true ground (family days: the true surface as the simulator made it;
// classic days: the DEM's top surface).
[[nodiscard]] pipeline::FlightTruth TruthFromSim(const sim::DayFlight& day,
                                                 double min_height_m = 0.5);

// The simulated sites the default model learns from: every family (classic and 1-3; objects,
// terrain and sensor drawn together), 4 sites of 3 days each, 160 x 120 m (docs/evaluation.md
// measures what this gives on families and folders it never saw).
[[nodiscard]] SiteSpace DefaultModelSpace();

// Simulates the sites of `space` on `threads` threads and trains on all of them
// (TrainOnSites: the last site of each family validates the class weights and the
// calibration). Deterministic for a space. About a minute on two cores.
[[nodiscard]] absl::StatusOr<pipeline::PerceptionModel> TrainDefaultModel(
    const SiteSpace& space = DefaultModelSpace(), const pipeline::PerceptionParams& params = {},
    const pipeline::TrainParams& train = {}, int threads = 2, const CancelToken& cancel = {});

// One simulated site: trains the forest on all its days but the last and fits the class
// weights and calibration on the last (tests and quick experiments).
[[nodiscard]] absl::StatusOr<pipeline::PerceptionModel> TrainOnSimulatedSite(
    const sim::SimConfig& config, const pipeline::PerceptionParams& params = {},
    const pipeline::TrainParams& train = {}, const CancelToken& cancel = {});

// The simulated site the default surface model learns from: the default site with
// orthophotos, 4 days.
[[nodiscard]] sim::SimConfig DefaultSurfaceSimConfig();

// Trains a colour+depth model on every day of `config` (which must render orthophotos),
// with heights above the true ground. Deterministic; ~0.5 s on the default config.
// INVALID_ARGUMENT when the config renders no orthophoto.
[[nodiscard]] absl::StatusOr<surface::ColourDepthClassifier> TrainDefaultSurfaceModel(
    const sim::SimConfig& config = DefaultSurfaceSimConfig(),
    const surface::ColourDepthParams& params = {});

}  // namespace digmap::simdata
