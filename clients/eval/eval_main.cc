// digmap-eval: the construction-site paper's protocol (Tables II-IV, Fig. 8) on simulated
// flights: rotating train(4)/validate(1)/test(1) over the same-layout days, plus hold-out
// layout days never used in training. Text tables on stdout, --json for machines.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "clients/eval/flight_eval.h"
#include "clients/eval/generalization.h"
#include "clients/eval/folder_input.h"
#include "clients/simdata/default_models.h"
#include "core/classify/birdseye.h"
#include "core/ground/dem_layers.h"
#include "core/pipeline/evaluation.h"
#include "core/pipeline/perception.h"
#include "core/pipeline/training.h"
#include "core/sim/site_simulator.h"

namespace {

using digmap::ObjectClass;
using digmap::kNumObjectClasses;
namespace pl = digmap::pipeline;
namespace sim = digmap::sim;
using digmap::eval::DayResult;
using digmap::eval::Fmt;
using digmap::eval::JsonNum;

struct Options {
  int days = 6;                 // same-layout days (the paper: 6)
  int holdout_days = 2;         // hold-out layout days (the paper: 2)
  std::uint64_t seed = 1;
  int trees = 100;
  double density = 1.0;
  double fragment_iou = 0.5;    // TrainParams::fragment_max_iou
  pl::FragmentLabel fragments = pl::FragmentLabel::kPart;  // TrainParams::fragments
  bool three_band = true;
  std::string json_path;        // "" = none, "-" = stdout
  std::string train_default;    // write the default model here and exit
  std::string png_dir;          // bird's-eye PNGs of the first test day's detections
  std::string from;             // read the same-layout days from a digmap-sim folder
  std::string holdout_from;     // read the hold-out days from a digmap-sim folder
  std::string model;            // evaluate this model file instead of training folds
};

void Usage() {
  std::fprintf(stderr,
               "usage: digmap-eval [--days N] [--holdout-days N] [--seed S] [--trees N]\n"
               "                   [--density X] [--one-band] [--fragment-iou X]\n"
               "                   [--no-fragments | --fragments-as-noise]\n"
               "                   [--json FILE|-] [--png-dir DIR]\n"
               "                   [--from SIM_DIR] [--holdout-from SIM_DIR] [--model FILE]\n"
               "       digmap-eval --train-default MODEL_FILE [--seed S] [--trees N]\n"
               "       digmap-eval --generalization [--families 0,1,2,3] [--sites N] [--days D]\n"
               "                   [--size W H] [--seed S] [--trees N] [--threads K]\n"
               "                   [--foreign DIR]... [--json FILE|-] [--write-model FILE]\n"
               "                   [--confusion] [--max-depth N] [--min-samples N] [--active-vars N]\n"
               "Simulates a site (SimConfig::Default(), layout 0) for --days days and the\n"
               "hold-out layout 1 for --holdout-days days, then runs the paper's protocol:\n"
               "per test day, train on 4 days, validate on 1 (class weights), test on 1.\n"
               "--from / --holdout-from read folders written by digmap-sim instead (all\n"
               "their days; truth footprints as written, see docs/evaluation.md).\n"
               "--model FILE evaluates that model on every day instead of training folds.\n"
               "--generalization: the held-out-family protocol (docs/evaluation.md): per\n"
               "family, a model trained on the others is tested on it; --foreign folders are\n"
               "evaluated with the model trained on every family (never trained on).\n");
}

bool ParseArgs(int argc, char** argv, Options* o) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&](std::string* v) {
      if (i + 1 >= argc) return false;
      *v = argv[++i];
      return true;
    };
    std::string v;
    if (a == "--days" && next(&v)) {
      if (!absl::SimpleAtoi(v, &o->days)) return false;
    } else if (a == "--holdout-days" && next(&v)) {
      if (!absl::SimpleAtoi(v, &o->holdout_days)) return false;
    } else if (a == "--seed" && next(&v)) {
      if (!absl::SimpleAtoi(v, &o->seed)) return false;
    } else if (a == "--trees" && next(&v)) {
      if (!absl::SimpleAtoi(v, &o->trees)) return false;
    } else if (a == "--density" && next(&v)) {
      if (!absl::SimpleAtod(v, &o->density)) return false;
    } else if (a == "--fragment-iou" && next(&v)) {
      if (!absl::SimpleAtod(v, &o->fragment_iou)) return false;
    } else if (a == "--no-fragments") {
      o->fragments = pl::FragmentLabel::kSkip;
    } else if (a == "--fragments-as-noise") {
      o->fragments = pl::FragmentLabel::kNoise;
    } else if (a == "--one-band") {
      o->three_band = false;
    } else if (a == "--json" && next(&v)) {
      o->json_path = v;
    } else if (a == "--from" && next(&v)) {
      o->from = v;
    } else if (a == "--holdout-from" && next(&v)) {
      o->holdout_from = v;
    } else if (a == "--png-dir" && next(&v)) {
      o->png_dir = v;
    } else if (a == "--model" && next(&v)) {
      o->model = v;
    } else if (a == "--train-default" && next(&v)) {
      o->train_default = v;
    } else {
      return false;
    }
  }
  return o->days >= 3 && o->holdout_days >= 0 && o->trees >= 1;
}

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

void PrintIouTable(const char* title, const std::vector<DayResult>& rows, bool cells) {
  std::printf("\n%s\n%-14s", title, "test day");
  for (ObjectClass c : digmap::kAllObjectClasses) {
    std::printf(" %10.10s", std::string(digmap::ObjectClassName(c)).c_str());
  }
  std::printf(" %10s\n", "mean");
  digmap::pipeline::ClassCounts total;
  std::array<double, kNumObjectClasses> sum{};
  std::array<int, kNumObjectClasses> n{};
  double mean_sum = 0;
  for (const DayResult& r : rows) {
    const auto& counts = cells ? r.metrics.cells : r.metrics.objects;
    const auto iou = counts.Iou();
    std::printf("%-14s", r.name.c_str());
    for (int k = 0; k < kNumObjectClasses; ++k) {
      std::printf(" %10s", Fmt(iou[k]).c_str());
      if (!std::isnan(iou[k])) {
        sum[k] += iou[k];
        ++n[k];
      }
    }
    std::printf(" %10s\n", Fmt(counts.MeanIou()).c_str());
    mean_sum += counts.MeanIou();
    total.Add(counts);
  }
  std::printf("%-14s", "average");
  for (int k = 0; k < kNumObjectClasses; ++k) {
    std::printf(" %10s", Fmt(n[k] ? sum[k] / n[k] : std::nan("")).c_str());
  }
  std::printf(" %10s\n", Fmt(rows.empty() ? std::nan("") : mean_sum / rows.size()).c_str());
}

std::string JsonDay(const DayResult& r) {
  auto iou_json = [](const pl::ClassCounts& c) {
    std::vector<std::string> parts;
    const auto iou = c.Iou();
    for (int k = 0; k < kNumObjectClasses; ++k) {
      parts.push_back(absl::StrCat("\"", std::string(digmap::ObjectClassName(
                                             digmap::kAllObjectClasses[k])),
                                   "\": ", JsonNum(iou[k])));
    }
    return absl::StrCat("{", absl::StrJoin(parts, ", "), ", \"mean\": ", JsonNum(c.MeanIou()),
                        "}");
  };
  std::vector<std::string> rows;
  for (const auto& row : r.metrics.confusion) rows.push_back(absl::StrCat("[", absl::StrJoin(row, ","), "]"));
  return absl::StrCat("{\"day\": \"", r.name, "\", \"object_iou\": ", iou_json(r.metrics.objects),
                      ", \"cell_iou\": ", iou_json(r.metrics.cells),
                      ", \"selection\": {\"weighted_collapse_noise\": ", JsonNum(r.selection[0]),
                      ", \"weighted\": ", JsonNum(r.selection[1]),
                      ", \"unweighted\": ", JsonNum(r.selection[2]),
                      ", \"no_sc\": ", JsonNum(r.selection[3]),
                      ", \"max_sc\": ", JsonNum(r.selection[4]),
                      ", \"trees_with_split\": ", r.split_trees, "}",
                      ", \"confusion\": [", absl::StrJoin(rows, ","), "]}");
}

double MeanOf(const std::vector<DayResult>& rows, bool cells, bool strict = false) {
  double s = 0;
  for (const DayResult& r : rows) {
    s += (strict ? r.strict_objects : cells ? r.metrics.cells : r.metrics.objects).MeanIou();
  }
  return rows.empty() ? std::nan("") : s / rows.size();
}

struct Site {
  std::vector<digmap::LayeredRaster> dems;
  std::vector<pl::LabelledFlight> flights;
  std::vector<digmap::Layer> true_grounds;  // empty layers where unknown
};

absl::StatusOr<Site> SiteFromData(std::vector<digmap::LayeredRaster> dems,
                                  const std::vector<pl::FlightTruth>& truths,
                                  std::vector<digmap::Layer> true_grounds,
                                  const pl::PerceptionParams& params) {
  Site site;
  site.dems = std::move(dems);
  site.true_grounds = std::move(true_grounds);
  site.true_grounds.resize(site.dems.size());
  std::vector<const digmap::LayeredRaster*> ptrs;
  for (const auto& d : site.dems) ptrs.push_back(&d);
  absl::StatusOr<std::vector<pl::LabelledFlight>> f = pl::SegmentLabelledDays(ptrs, truths, params);
  if (!f.ok()) return f.status();
  site.flights = *std::move(f);
  return site;
}

absl::StatusOr<Site> MakeSite(const sim::SimConfig& config, const pl::PerceptionParams& params) {
  absl::StatusOr<sim::SiteSimulator> s = sim::SiteSimulator::Create(config);
  if (!s.ok()) return s.status();
  std::vector<digmap::LayeredRaster> dems;
  std::vector<pl::FlightTruth> truths;
  std::vector<digmap::Layer> grounds;
  for (int d = 0; d < config.num_days; ++d) {
    absl::StatusOr<sim::DayFlight> day = s->Day(d);
    if (!day.ok()) return day.status();
    truths.push_back(digmap::simdata::TruthFromSim(*day, params.clusters.min_height_m));
    dems.push_back(std::move(day->dem));
    grounds.push_back(std::move(day->truth.ground));
  }
  return SiteFromData(std::move(dems), truths, std::move(grounds), params);
}

absl::StatusOr<Site> ReadSite(const std::string& dir, const pl::PerceptionParams& params) {
  absl::StatusOr<digmap::eval::FolderFlights> f = digmap::eval::ReadFolder(dir);
  if (!f.ok()) return f.status();
  return SiteFromData(std::move(f->dems), f->truths, std::move(f->true_grounds), params);
}

}  // namespace

// digmap-eval --generalization [--families 0,1,2,3] [--sites N] [--days D] [--size W H]
//   [--seed S] [--trees N] [--threads K] [--foreign DIR]... [--json FILE|-]
//   [--write-model FILE]
bool ParseGeneralization(int argc, char** argv, digmap::eval::GeneralizationOptions* o) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&](std::string* v) {
      if (i + 1 >= argc) return false;
      *v = argv[++i];
      return true;
    };
    std::string v, w;
    if (a == "--generalization") continue;
    if (a == "--families" && next(&v)) {
      o->families.clear();
      for (absl::string_view part : absl::StrSplit(v, ',')) {
        int f = 0;
        if (!absl::SimpleAtoi(part, &f)) return false;
        o->families.push_back(f);
      }
    } else if (a == "--sites" && next(&v)) {
      if (!absl::SimpleAtoi(v, &o->sites_per_family)) return false;
    } else if (a == "--days" && next(&v)) {
      if (!absl::SimpleAtoi(v, &o->days)) return false;
    } else if (a == "--size" && next(&v) && next(&w)) {
      if (!absl::SimpleAtod(v, &o->width_m) || !absl::SimpleAtod(w, &o->height_m)) return false;
    } else if (a == "--seed" && next(&v)) {
      if (!absl::SimpleAtoi(v, &o->seed)) return false;
    } else if (a == "--trees" && next(&v)) {
      if (!absl::SimpleAtoi(v, &o->trees)) return false;
    } else if (a == "--threads" && next(&v)) {
      if (!absl::SimpleAtoi(v, &o->threads)) return false;
    } else if (a == "--foreign" && next(&v)) {
      o->foreign.push_back(v);
    } else if (a == "--json" && next(&v)) {
      o->json_path = v;
    } else if (a == "--write-model" && next(&v)) {
      o->write_model = v;
    } else if (a == "--max-depth" && next(&v)) {
      if (!absl::SimpleAtoi(v, &o->max_depth)) return false;
    } else if (a == "--min-samples" && next(&v)) {
      if (!absl::SimpleAtoi(v, &o->min_samples)) return false;
    } else if (a == "--active-vars" && next(&v)) {
      if (!absl::SimpleAtoi(v, &o->active_vars)) return false;
    } else if (a == "--drop-features" && next(&v)) {
      for (absl::string_view g : absl::StrSplit(v, ',')) o->drop_features.emplace_back(g);
    } else if (a == "--confusion") {
      o->confusion = true;
    } else {
      return false;
    }
  }
  return o->sites_per_family >= 2 && o->days >= 1 && o->trees >= 1 && o->threads >= 1;
}

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--generalization") {
      digmap::eval::GeneralizationOptions g;
      if (!ParseGeneralization(argc, argv, &g)) {
        Usage();
        return 2;
      }
      return digmap::eval::RunGeneralization(g);
    }
  }
  Options opt;
  if (!ParseArgs(argc, argv, &opt)) {
    Usage();
    return 2;
  }
  pl::PerceptionParams params;
  pl::TrainParams train;
  train.forest.num_trees = opt.trees;
  train.forest.seed = opt.seed;
  train.fragment_max_iou = opt.fragment_iou;
  train.fragments = opt.fragments;

  if (!opt.train_default.empty()) {
    digmap::simdata::SiteSpace config = digmap::simdata::DefaultModelSpace();
    config.seed = opt.seed;
    const double t0 = Now();
    absl::StatusOr<pl::PerceptionModel> model = digmap::simdata::TrainDefaultModel(config, params, train);
    if (!model.ok()) {
      std::fprintf(stderr, "training failed: %s\n", std::string(model.status().message()).c_str());
      return 1;
    }
    if (absl::Status st = model->SaveFile(opt.train_default); !st.ok()) {
      std::fprintf(stderr, "%s\n", std::string(st.message()).c_str());
      return 1;
    }
    std::printf("default model (%lld samples, %d trees) written to %s in %.1f s\n",
                static_cast<long long>(model->forest.info().num_training_samples),
                model->forest.info().num_trees, opt.train_default.c_str(), Now() - t0);
    return 0;
  }

  const double t_start = Now();
  sim::SimConfig same = sim::SimConfig::Default();
  same.seed = opt.seed;
  same.num_days = opt.days;
  same.object_density = opt.density;
  same.three_band = opt.three_band;
  sim::SimConfig hold = same;
  hold.layout = 1;
  hold.seed = opt.seed + 1000;
  hold.num_days = std::max(1, opt.holdout_days);
  absl::StatusOr<Site> site = opt.from.empty() ? MakeSite(same, params) : ReadSite(opt.from, params);
  if (!site.ok()) {
    std::fprintf(stderr, "same-layout site: %s\n", std::string(site.status().message()).c_str());
    return 1;
  }
  if (!opt.from.empty()) opt.days = static_cast<int>(site->flights.size());
  if (opt.days < 3) {
    std::fprintf(stderr, "the protocol needs at least 3 days, got %d\n", opt.days);
    return 1;
  }
  absl::StatusOr<Site> holdout;
  if (!opt.holdout_from.empty()) {
    holdout = ReadSite(opt.holdout_from, params);
    if (holdout.ok()) opt.holdout_days = static_cast<int>(holdout->flights.size());
  } else if (opt.holdout_days > 0) {
    holdout = MakeSite(hold, params);
  }
  if (opt.holdout_days > 0 && !holdout.ok()) {
    std::fprintf(stderr, "hold-out site: %s\n", std::string(holdout.status().message()).c_str());
    return 1;
  }
  const double t_segmented = Now();

  std::vector<DayResult> same_rows;
  std::vector<std::vector<DayResult>> hold_rows(opt.holdout_days);
  std::vector<std::array<double, 4>> val_weights_acc;
  const int n = opt.days;
  std::optional<pl::PerceptionModel> fixed_model;
  if (!opt.model.empty()) {
    absl::StatusOr<pl::PerceptionModel> m = pl::PerceptionModel::LoadFile(opt.model);
    if (!m.ok()) {
      std::fprintf(stderr, "%s\n", std::string(m.status().message()).c_str());
      return 1;
    }
    fixed_model = *std::move(m);
  }
  for (int test = 0; test < n; ++test) {
    const int val = (test + 1) % n;
    std::vector<const pl::LabelledFlight*> tr, va = {&site->flights[val]};
    for (int d = 0; d < n; ++d) {
      if (d != test && d != val) tr.push_back(&site->flights[d]);
    }
    const double t0 = Now();
    absl::StatusOr<pl::PerceptionModel> model =
        fixed_model ? absl::StatusOr<pl::PerceptionModel>(*fixed_model) : pl::TrainModel(tr, va, train);
    if (!model.ok()) {
      std::fprintf(stderr, "fold %d: %s\n", test, std::string(model.status().message()).c_str());
      return 1;
    }
    DayResult r = digmap::eval::EvaluateFlight(absl::StrCat("same ", test + 1), site->dems[test], site->flights[test],
                           *model, params, site->true_grounds[test]);
    r.seconds_train = Now() - t0;
    same_rows.push_back(r);
    // A fixed model evaluates each hold-out day once; trained folds each evaluate them all.
    for (int h = 0; h < opt.holdout_days && (!fixed_model || test == 0); ++h) {
      hold_rows[h].push_back(digmap::eval::EvaluateFlight(absl::StrCat("holdout ", h + 1), holdout->dems[h],
                                      holdout->flights[h], *model, params,
                                      holdout->true_grounds[h]));
    }
    if (test == 0 && !opt.png_dir.empty()) {
      const auto& f = site->flights[test];
      absl::StatusOr<digmap::classify::DemView> view =
          digmap::classify::DemView::Create(site->dems[test], f.segmented.ground);
      const pl::NodePredictions pred = pl::PredictNodes(f.segmented, model->forest);
      const auto sel = pl::SelectNodes(f.segmented, pred, pl::SelectionMode::kWeighted,
                                       model->weights, params.collapse_noise_splits);
      int written = 0;
      for (std::size_t i = 0; i < sel.size() && view.ok(); ++i) {
        for (int node : sel[i]) {
          auto pts = digmap::classify::CollectObjectPoints(*view, f.segmented.trees[i].nodes[node].cells);
          if (!pts.ok()) continue;
          auto img = digmap::classify::BirdsEyeImage(*pts, {.size_px = 64});
          if (!img.ok()) continue;
          const std::string path = absl::StrCat(
              opt.png_dir, "/det", written++, "_",
              std::string(digmap::ObjectClassName(pred[i][node].object_class)), ".png");
          (void)digmap::classify::WriteBirdsEyePng(*img, path);
        }
      }
    }
  }
  // Hold-out: per day, the average over the folds' models.
  std::vector<DayResult> hold_avg;
  for (int h = 0; h < opt.holdout_days; ++h) {
    DayResult a;
    a.name = absl::StrCat("holdout ", h + 1);
    // Sum counts over folds (IoU of the pooled counts) and average the selection accuracy.
    for (const DayResult& r : hold_rows[h]) {
      a.Pool(r);
      for (int m = 0; m < 5; ++m) a.selection[m] += r.selection[m] / hold_rows[h].size();
      a.split_trees = r.split_trees;
      a.ground = r.ground;
    }
    hold_avg.push_back(a);
  }
  const double t_end = Now();

  std::printf("digmap-eval: %d same-layout days (layout 0, seed %llu), %d hold-out days "
              "(layout 1), %d trees; segmentation %.1f s, folds %.1f s\n",
              n, static_cast<unsigned long long>(opt.seed), opt.holdout_days, opt.trees,
              t_segmented - t_start, t_end - t_segmented);
  PrintIouTable("Object-level IoU per class (Tables II/III)", same_rows, false);
  if (!hold_avg.empty()) PrintIouTable("Object-level IoU, hold-out layout", hold_avg, false);
  PrintIouTable("Cell-level IoU per class", same_rows, true);
  if (!hold_avg.empty()) PrintIouTable("Cell-level IoU, hold-out layout", hold_avg, true);

  std::printf("\nConfusion matrix, same layout, all test days (rows true, columns predicted; "
              "none = unmatched)\n%-12s", "");
  for (ObjectClass c : digmap::kAllObjectClasses) {
    std::printf(" %8.8s", std::string(digmap::ObjectClassName(c)).c_str());
  }
  std::printf(" %8s\n", "none");
  digmap::pipeline::ConfusionMatrix conf{};
  for (const DayResult& r : same_rows) {
    for (int i = 0; i <= kNumObjectClasses; ++i) {
      for (int j = 0; j <= kNumObjectClasses; ++j) conf[i][j] += r.metrics.confusion[i][j];
    }
  }
  for (int i = 0; i <= kNumObjectClasses; ++i) {
    std::printf("%-12.12s", i < kNumObjectClasses
                                ? std::string(digmap::ObjectClassName(digmap::kAllObjectClasses[i])).c_str()
                                : "none");
    for (int j = 0; j <= kNumObjectClasses; ++j) std::printf(" %8lld", static_cast<long long>(conf[i][j]));
    std::printf("\n");
  }

  std::printf("\nSubcluster selection accuracy (Table IV; trees with >= 1 split)\n");
  std::printf("%-14s %8s %8s %8s %8s %8s %6s\n", "test day", "w+noise", "weighted", "unit",
              "No-SC", "Max-SC", "trees");
  auto print_sel = [](const std::vector<DayResult>& rows, const char* avg_name) {
    std::array<double, 5> s{};
    for (const DayResult& r : rows) {
      std::printf("%-14s %8s %8s %8s %8s %8s %6d\n", r.name.c_str(), Fmt(r.selection[0]).c_str(),
                  Fmt(r.selection[1]).c_str(), Fmt(r.selection[2]).c_str(),
                  Fmt(r.selection[3]).c_str(), Fmt(r.selection[4]).c_str(), r.split_trees);
      for (int m = 0; m < 5; ++m) s[m] += r.selection[m] / rows.size();
    }
    std::printf("%-14s %8s %8s %8s %8s %8s\n", avg_name, Fmt(s[0]).c_str(), Fmt(s[1]).c_str(),
                Fmt(s[2]).c_str(), Fmt(s[3]).c_str(), Fmt(s[4]).c_str());
  };
  print_sel(same_rows, "average");
  if (!hold_avg.empty()) print_sel(hold_avg, "hold-out avg");
  auto print_quality = [](const char* title, const std::vector<DayResult>& rows) {
    std::printf("\n%s\n%-14s %8s %8s %8s %8s %7s %7s %7s %7s %7s %7s\n", title, "test day",
                "gnd rmse", "bias", "p95", "max", "objects", "->noise", "frag", "merge",
                "speck", "spike");
    pl::FailureCounts total;
    for (const DayResult& r : rows) {
      const pl::FailureCounts& f = r.metrics.failures;
      if (r.ground.cells > 0) {
        std::printf("%-14s %8.3f %8.3f %8.3f %8.2f", r.name.c_str(), r.ground.rmse, r.ground.bias,
                    r.ground.p95_abs, r.ground.max_abs);
      } else {
        std::printf("%-14s %8s %8s %8s %8s", r.name.c_str(), "-", "-", "-", "-");
      }
      std::printf(" %7lld %7lld %7lld %7lld %7lld %7lld\n",
                  static_cast<long long>(f.true_objects), static_cast<long long>(f.true_to_noise),
                  static_cast<long long>(f.fragments), static_cast<long long>(f.merges),
                  static_cast<long long>(f.specks), static_cast<long long>(f.spikes));
      total.Add(f);
    }
    const double to = std::max<double>(1, total.true_objects);
    std::printf("%-14s %35s %7lld %6.1f%% %6.1f%% %6.1f%% %7lld %7lld\n", "total", "",
                static_cast<long long>(total.true_objects), 100.0 * total.true_to_noise / to,
                100.0 * total.fragments / to, 100.0 * total.merges / to,
                static_cast<long long>(total.specks), static_cast<long long>(total.spikes));
  };
  print_quality("Ground (vs true ground, m) and failures (true objects of the 6 classes, "
                "-> noise, fragments, merges, specks), same layout",
                same_rows);
  if (!hold_avg.empty()) {
    print_quality("Ground and failures, hold-out (failure counts summed over the models)",
                  hold_avg);
  }
  std::printf("\nMean object-level IoU: same layout %.4f (paper RF 0.657), hold-out %.4f "
              "(paper RF 0.49)\n",
              MeanOf(same_rows, false), MeanOf(hold_avg, false));
  std::printf("Strict (spurious segments are false positives): same layout %.4f, hold-out "
              "%.4f\n",
              MeanOf(same_rows, false, true), MeanOf(hold_avg, false, true));

  if (!opt.json_path.empty()) {
    std::vector<std::string> s, h;
    for (const DayResult& r : same_rows) s.push_back(JsonDay(r));
    for (const DayResult& r : hold_avg) h.push_back(JsonDay(r));
    const std::string json = absl::StrCat(
        "{\"protocol\": \"train 4 / validate 1 / test 1, rotating\", \"days\": ", n,
        ", \"holdout_days\": ", opt.holdout_days, ", \"trees\": ", opt.trees,
        ", \"seed\": ", opt.seed, ", \"same_layout\": [", absl::StrJoin(s, ", "),
        "], \"holdout\": [", absl::StrJoin(h, ", "), "], \"mean_object_iou_same\": ",
        JsonNum(MeanOf(same_rows, false)), ", \"mean_object_iou_holdout\": ",
        JsonNum(MeanOf(hold_avg, false)),
        ", \"mean_object_iou_strict_same\": ", JsonNum(MeanOf(same_rows, false, true)),
        ", \"mean_object_iou_strict_holdout\": ", JsonNum(MeanOf(hold_avg, false, true)),
        ", \"mean_cell_iou_same\": ",
        JsonNum(MeanOf(same_rows, true)), ", \"mean_cell_iou_holdout\": ",
        JsonNum(MeanOf(hold_avg, true)), "}\n");
    if (opt.json_path == "-") {
      std::fputs(json.c_str(), stdout);
    } else {
      std::ofstream(opt.json_path) << json;
    }
  }
  return 0;
}
