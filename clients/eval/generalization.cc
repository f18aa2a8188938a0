// The held-out-family protocol (docs/evaluation.md, "Generalization").
#include "clients/eval/generalization.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "clients/eval/flight_eval.h"
#include "clients/eval/folder_input.h"
#include "clients/simdata/training_set.h"
#include "core/classify/calibration.h"

namespace digmap::eval {
namespace {

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Pooled results of one row of a table.
struct Row {
  std::string name;
  DayResult pooled;
  double ground_rmse_sum = 0.0;
  int ground_days = 0;
  int flights = 0;

  void Add(const DayResult& r) {
    pooled.Pool(r);
    if (r.ground.cells > 0) {
      ground_rmse_sum += r.ground.rmse;
      ++ground_days;
    }
    ++flights;
  }
  [[nodiscard]] double GroundRmse() const {
    return ground_days > 0 ? ground_rmse_sum / ground_days : std::nan("");
  }
  [[nodiscard]] double Ece() const {
    return classify::ExpectedCalibrationError(pooled.scores, pooled.correct);
  }
};

void EvaluateSite(const simdata::LabelledSite& site, const pl::PerceptionModel& model,
                  const pl::PerceptionParams& params, Row& row) {
  for (std::size_t d = 0; d < site.flights.size(); ++d) {
    row.Add(EvaluateFlight(absl::StrCat("site ", site.config.seed, " day ", d), site.dems[d],
                           site.flights[d], model, params, site.true_grounds[d]));
  }
}

void PrintConfusion(const Row& row) {
  std::printf("  confusion of %s (rows true, columns predicted; none = unmatched)\n  %-12s",
              row.name.c_str(), "");
  for (ObjectClass c : kAllObjectClasses) std::printf(" %7.7s", std::string(ObjectClassName(c)).c_str());
  std::printf(" %7s\n", "none");
  const auto& m = row.pooled.metrics.confusion;
  for (int i = 0; i <= kNumObjectClasses; ++i) {
    std::printf("  %-12.12s", i < kNumObjectClasses
                                  ? std::string(ObjectClassName(kAllObjectClasses[i])).c_str()
                                  : "none");
    for (int j = 0; j <= kNumObjectClasses; ++j) std::printf(" %7lld", static_cast<long long>(m[i][j]));
    if (i < kNumObjectClasses) {
      std::printf("   reachable %lld / %lld", static_cast<long long>(row.pooled.reachable[i]),
                  static_cast<long long>(row.pooled.true_objects[i]));
    }
    std::printf("\n");
  }
}

void PrintHeader(const char* title) {
  std::printf("\n%s\n%-22s", title, "");
  for (ObjectClass c : kAllObjectClasses) {
    std::printf(" %8.8s", std::string(ObjectClassName(c)).c_str());
  }
  std::printf(" %7s | %6s %7s %6s %6s %6s %6s %7s %6s\n", "mean", "cell", "->noise", "frag",
              "merge", "speck", "spike", "gnd_rms", "ECE");
}

void PrintRow(const Row& row) {
  const auto iou = row.pooled.metrics.objects.Iou();
  std::printf("%-22.22s", row.name.c_str());
  for (int k = 0; k < kNumObjectClasses; ++k) std::printf(" %8s", Fmt(iou[k]).c_str());
  const pl::FailureCounts& f = row.pooled.metrics.failures;
  const double objects = std::max<double>(1.0, static_cast<double>(f.true_objects));
  std::printf(" %7.4f | %6.4f %6.1f%% %5.1f%% %5.1f%% %6lld %6lld %7.3f %6.3f\n",
              row.pooled.metrics.objects.MeanIou(), row.pooled.metrics.cells.MeanIou(),
              100.0 * f.true_to_noise / objects, 100.0 * f.fragments / objects,
              100.0 * f.merges / objects, static_cast<long long>(f.specks),
              static_cast<long long>(f.spikes), row.GroundRmse(), row.Ece());
}

// Mean over rows of their mean IoUs and failure shares.
void PrintMean(const char* name, const std::vector<Row>& rows) {
  if (rows.empty()) return;
  double obj = 0, cell = 0;
  std::array<double, kNumObjectClasses> per{};
  std::array<int, kNumObjectClasses> n{};
  for (const Row& r : rows) {
    obj += r.pooled.metrics.objects.MeanIou();
    cell += r.pooled.metrics.cells.MeanIou();
    const auto iou = r.pooled.metrics.objects.Iou();
    for (int k = 0; k < kNumObjectClasses; ++k) {
      if (!std::isnan(iou[k])) {
        per[k] += iou[k];
        ++n[k];
      }
    }
  }
  std::printf("%-22.22s", name);
  for (int k = 0; k < kNumObjectClasses; ++k) {
    std::printf(" %8s", Fmt(n[k] ? per[k] / n[k] : std::nan("")).c_str());
  }
  std::printf(" %7.4f | %6.4f\n", obj / rows.size(), cell / rows.size());
}

std::string RowJson(const Row& r) {
  std::vector<std::string> parts;
  const auto iou = r.pooled.metrics.objects.Iou();
  for (int k = 0; k < kNumObjectClasses; ++k) {
    parts.push_back(absl::StrCat("\"", std::string(ObjectClassName(kAllObjectClasses[k])),
                                 "\": ", JsonNum(iou[k])));
  }
  const pl::FailureCounts& f = r.pooled.metrics.failures;
  return absl::StrCat(
      "{\"name\": \"", r.name, "\", \"flights\": ", r.flights, ", \"object_iou\": {",
      absl::StrJoin(parts, ", "), "}, \"mean_object_iou\": ",
      JsonNum(r.pooled.metrics.objects.MeanIou()),
      ", \"mean_cell_iou\": ", JsonNum(r.pooled.metrics.cells.MeanIou()),
      ", \"true_objects\": ", f.true_objects, ", \"true_to_noise\": ", f.true_to_noise,
      ", \"fragments\": ", f.fragments, ", \"merges\": ", f.merges, ", \"specks\": ", f.specks,
      ", \"spikes\": ", f.spikes, ", \"ground_rmse\": ", JsonNum(r.GroundRmse()),
      ", \"ece\": ", JsonNum(r.Ece()), "}");
}

}  // namespace

int RunGeneralization(const GeneralizationOptions& opt) {
  const double t0 = Now();
  pl::PerceptionParams params;
  pl::TrainParams train;
  train.forest.num_trees = opt.trees;
  train.forest.max_depth = opt.max_depth;
  train.forest.min_sample_count = opt.min_samples;
  train.forest.active_var_count = opt.active_vars;
  train.forest.seed = opt.seed;
  simdata::SiteSpace space;
  space.families = opt.families;
  space.sites_per_family = opt.sites_per_family;
  space.days = opt.days;
  space.width_m = opt.width_m;
  space.height_m = opt.height_m;
  space.seed = opt.seed;
  if (absl::Status st = space.Validate(); !st.ok()) {
    std::fprintf(stderr, "%s\n", std::string(st.message()).c_str());
    return 2;
  }
  if (opt.families.size() < 2) {
    std::fprintf(stderr, "--generalization needs at least two families\n");
    return 2;
  }
  const std::vector<sim::SimConfig> configs = simdata::SiteConfigs(space);
  absl::StatusOr<std::vector<simdata::LabelledSite>> sites =
      simdata::MakeLabelledSites(configs, params, opt.threads);
  if (!sites.ok()) {
    std::fprintf(stderr, "simulating the sites: %s\n", std::string(sites.status().message()).c_str());
    return 1;
  }
  if (!opt.drop_features.empty() && (!opt.foreign.empty() || !opt.write_model.empty())) {
    std::fprintf(stderr, "--drop-features is an ablation of the simulated protocol only\n");
    return 2;
  }
  if (!opt.drop_features.empty()) {
    std::vector<std::pair<int, int>> ranges;  // [first, last)
    for (const std::string& g : opt.drop_features) {
      if (g == "eigen") ranges.push_back({classify::kEigenvalueOffset, classify::kHeightOffset});
      else if (g == "dims") ranges.push_back({classify::kHeightOffset, classify::kHeightBinOffset});
      else if (g == "heightbins") ranges.push_back({classify::kHeightBinOffset, classify::kAngleBinOffset});
      else if (g == "angles") ranges.push_back({classify::kAngleBinOffset, classify::kSliceHeightOffset});
      else if (g == "slices") ranges.push_back({classify::kSliceHeightOffset, classify::kAreaOffset});
      else if (g == "shape") ranges.push_back({classify::kAreaOffset, classify::kSliceHeightRatioOffset});
      else if (g == "ratios") ranges.push_back({classify::kSliceHeightRatioOffset, classify::kTroughOffset});
      else if (g == "structure") ranges.push_back({classify::kTroughOffset, classify::kNumFeatures});
      else {
        std::fprintf(stderr, "unknown feature group '%s'\n", g.c_str());
        return 2;
      }
    }
    for (simdata::LabelledSite& s : *sites) {
      for (pl::LabelledFlight& f : s.flights) {
        for (auto& tree : f.segmented.node_features) {
          for (auto& fv : tree) {
            for (auto [a, b] : ranges) std::fill(fv.begin() + a, fv.begin() + b, 0.0f);
          }
        }
      }
    }
  }
  const double t_sites = Now();
  auto pick = [&](auto&& keep) {
    std::vector<const simdata::LabelledSite*> out;
    for (std::size_t i = 0; i < sites->size(); ++i) {
      const simdata::LabelledSite& s = (*sites)[i];
      if (keep(s, static_cast<int>(i % opt.sites_per_family))) out.push_back(&s);
    }
    return out;
  };
  auto train_on = [&](const std::vector<const simdata::LabelledSite*>& list, const char* what)
      -> std::optional<pl::PerceptionModel> {
    absl::StatusOr<pl::PerceptionModel> m = simdata::TrainOnSites(list, train);
    if (!m.ok()) {
      std::fprintf(stderr, "training %s: %s\n", what, std::string(m.status().message()).c_str());
      return std::nullopt;
    }
    return *std::move(m);
  };

  // Held out: train on the other families, test on every site of this one.
  std::vector<Row> held;
  for (int f : opt.families) {
    auto model = train_on(pick([&](const auto& s, int) { return s.family != f; }), "a fold");
    if (!model) return 1;
    Row row;
    row.name = absl::StrCat("family ", f, " held out");
    for (const simdata::LabelledSite* s : pick([&](const auto& s, int) { return s.family == f; })) {
      EvaluateSite(*s, *model, params, row);
    }
    held.push_back(std::move(row));
  }
  // Same distribution: train on all but site 0 of each family, test on those.
  std::vector<Row> same;
  {
    auto model = train_on(pick([](const auto&, int k) { return k != 0; }), "same-distribution");
    if (!model) return 1;
    for (int f : opt.families) {
      Row row;
      row.name = absl::StrCat("family ", f, " (seen)");
      for (const simdata::LabelledSite* s :
           pick([&](const auto& s, int k) { return s.family == f && k == 0; })) {
        EvaluateSite(*s, *model, params, row);
      }
      same.push_back(std::move(row));
    }
  }
  // The default model's recipe: every site.
  std::vector<Row> foreign;
  if (!opt.foreign.empty() || !opt.write_model.empty()) {
    auto model = train_on(pick([](const auto&, int) { return true; }), "the all-families model");
    if (!model) return 1;
    if (!opt.write_model.empty()) {
      if (absl::Status st = model->SaveFile(opt.write_model); !st.ok()) {
        std::fprintf(stderr, "%s\n", std::string(st.message()).c_str());
        return 1;
      }
    }
    for (const std::string& dir : opt.foreign) {
      absl::StatusOr<FolderFlights> folder = ReadFolder(dir);
      if (!folder.ok()) {
        std::fprintf(stderr, "%s: %s\n", dir.c_str(), std::string(folder.status().message()).c_str());
        return 1;
      }
      std::vector<const LayeredRaster*> ptrs;
      for (const LayeredRaster& d : folder->dems) ptrs.push_back(&d);
      absl::StatusOr<std::vector<pl::LabelledFlight>> flights =
          pl::SegmentLabelledDays(ptrs, folder->truths, params);
      if (!flights.ok()) {
        std::fprintf(stderr, "%s: %s\n", dir.c_str(), std::string(flights.status().message()).c_str());
        return 1;
      }
      Row row;
      row.name = dir.substr(dir.find_last_of('/') == std::string::npos ? 0 : dir.find_last_of('/') + 1);
      for (std::size_t d = 0; d < flights->size(); ++d) {
        row.Add(EvaluateFlight(absl::StrCat(dir, " day ", d), folder->dems[d], (*flights)[d],
                               *model, params, folder->true_grounds[d]));
      }
      foreign.push_back(std::move(row));
    }
  }
  const double t_end = Now();

  std::printf("digmap-eval --generalization: families %s, %d sites x %d days each (%.0f x %.0f m), "
              "%d trees; sites %.0f s, folds %.0f s\n",
              absl::StrJoin(opt.families, ",").c_str(), opt.sites_per_family, opt.days,
              opt.width_m, opt.height_m, opt.trees, t_sites - t0, t_end - t_sites);
  PrintHeader("Held-out families: object IoU per class (pooled over the family's sites), cell IoU,"
              " failures (share of true objects; specks and spikes counted), ground RMSE [m], ECE");
  for (const Row& r : held) PrintRow(r);
  PrintMean("mean of held-out", held);
  if (opt.confusion) {
    for (const Row& r : held) PrintConfusion(r);
  }
  PrintHeader("Same distribution (trained with the family's other sites)");
  for (const Row& r : same) PrintRow(r);
  PrintMean("mean of seen", same);
  if (!foreign.empty()) {
    PrintHeader("Foreign folders (evaluation only; the model trained on every site)");
    for (const Row& r : foreign) PrintRow(r);
    PrintMean("mean of foreign", foreign);
    if (opt.confusion) {
      for (const Row& r : foreign) PrintConfusion(r);
    }
  }
  if (!opt.json_path.empty()) {
    auto rows_json = [](const std::vector<Row>& rows) {
      std::vector<std::string> out;
      for (const Row& r : rows) out.push_back(RowJson(r));
      return absl::StrCat("[", absl::StrJoin(out, ", "), "]");
    };
    const std::string json = absl::StrCat(
        "{\"protocol\": \"held-out families\", \"families\": [", absl::StrJoin(opt.families, ","),
        "], \"sites_per_family\": ", opt.sites_per_family, ", \"days\": ", opt.days,
        ", \"held_out\": ", rows_json(held), ", \"same_distribution\": ", rows_json(same),
        ", \"foreign\": ", rows_json(foreign), "}\n");
    if (opt.json_path == "-") {
      std::fputs(json.c_str(), stdout);
    } else {
      std::ofstream(opt.json_path) << json;
    }
  }
  return 0;
}

}  // namespace digmap::eval
