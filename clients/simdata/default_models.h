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
#include "core/sim/site_simulator.h"
#include "core/surface/colour_depth.h"

namespace digmap::simdata {

// The truth of a simulated day: objects with their visible footprint, i.e. their cells
// whose top surface stands more than `min_height_m` above the day's true ground.
[[nodiscard]] pipeline::FlightTruth TruthFromSim(const sim::DayFlight& day,
                                                 double min_height_m = 0.5);

// The simulated site the default model learns from: SimConfig::Default() (layout 0,
// 6 days, seed 1). The hold-out layout (1) is never used.
[[nodiscard]] sim::SimConfig DefaultModelSimConfig();

// Simulates `config`, segments its days, trains the forest on all days but the last and
// fits the class weights on the last. Deterministic for a config. Takes a few seconds on
// the default config (see docs/evaluation.md).
[[nodiscard]] absl::StatusOr<pipeline::PerceptionModel> TrainDefaultModel(
    const sim::SimConfig& config = DefaultModelSimConfig(),
    const pipeline::PerceptionParams& params = {}, const pipeline::TrainParams& train = {},
    const CancelToken& cancel = {});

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
