// digmap-sim: generate a simulated construction site and write it to a directory.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "clients/simdata/truth_json.h"
#include "core/export/geotiff_writer.h"
#include "core/export/point_cloud_writer.h"
#include "core/render/render.h"
#include "core/sim/site_simulator.h"

namespace {

constexpr char kUsage[] =
    "usage: digmap-sim --out DIR [--preset tiny|default|large] [--seed N] [--days N]\n"
    "                  [--layout 0|1|random] [--one-band] [--ortho] [--pointcloud ply|las]\n"
    "                  [--preview] [--object-family 0-3] [--terrain-family 0-3]\n"
    "                  [--sensor-family 0-3] [--density PTS_PER_M2] [--noise-cm CM]\n"
    "                  [--odd-row nearest|mean|none] [--gap-fill|--no-gap-fill]\n"
    "Writes DIR/site.json, DIR/day_XX.tif (3 bands max/min/mean, or 1 band), "
    "DIR/day_XX_ground.tif\n"
    "(true bare earth), DIR/day_XX_truth.json, DIR/day_XX_labels.tif, DIR/drive.csv and "
    "optionally\n"
    "DIR/day_XX_ortho.tif, DIR/day_XX.ply|.las, DIR/preview_day_XX.png (hillshade with "
    "ground-truth\n"
    "outlines coloured by class). Families 0 are the classic simulator; the sensor options need\n"
    "--sensor-family 1-3 (see clients/sim/README.md).\n";

struct Args {
  std::string out;
  std::string preset = "default";
  std::uint64_t seed = 1;
  int days = -1;
  int layout = 0;
  bool one_band = false;
  bool ortho = false;
  std::string pointcloud;
  bool preview = false;
  int object_family = 0, terrain_family = 0, sensor_family = 0;
  std::optional<double> density, noise_cm;
  std::optional<digmap::sim::SimConfig::OddRows> odd_rows;
  std::optional<bool> gap_fill;
};

bool Parse(int argc, char** argv, Args* a, std::string* error) {
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto value = [&](std::string* v) {
      if (i + 1 >= argc) {
        *error = absl::StrCat(k, " needs a value");
        return false;
      }
      *v = argv[++i];
      return true;
    };
    std::string v;
    if (k == "--out") {
      if (!value(&a->out)) return false;
    } else if (k == "--preset") {
      if (!value(&a->preset)) return false;
      if (a->preset != "tiny" && a->preset != "default" && a->preset != "large") {
        *error = "--preset must be tiny, default or large";
        return false;
      }
    } else if (k == "--seed") {
      if (!value(&v) || !absl::SimpleAtoi(v, &a->seed)) {
        *error = "--seed needs a non-negative integer";
        return false;
      }
    } else if (k == "--days") {
      if (!value(&v) || !absl::SimpleAtoi(v, &a->days) || a->days < 1) {
        *error = "--days needs a positive integer";
        return false;
      }
    } else if (k == "--layout") {
      if (!value(&v)) return false;
      if (v == "random") {
        a->layout = 2;
      } else if (!absl::SimpleAtoi(v, &a->layout) || a->layout < 0 || a->layout > 2) {
        *error = "--layout must be 0, 1 or random";
        return false;
      }
    } else if (k == "--object-family" || k == "--terrain-family" || k == "--sensor-family") {
      int f = -1;
      if (!value(&v) || !absl::SimpleAtoi(v, &f) || f < 0 || f > 3) {
        *error = absl::StrCat(k, " must be 0, 1, 2 or 3");
        return false;
      }
      (k == "--object-family"    ? a->object_family
       : k == "--terrain-family" ? a->terrain_family
                                 : a->sensor_family) = f;
    } else if (k == "--density" || k == "--noise-cm") {
      double x = 0.0;
      if (!value(&v) || !absl::SimpleAtod(v, &x)) {
        *error = absl::StrCat(k, " needs a number");
        return false;
      }
      (k == "--density" ? a->density : a->noise_cm) = x;
    } else if (k == "--odd-row") {
      using OddRows = digmap::sim::SimConfig::OddRows;
      if (!value(&v)) return false;
      if (v == "nearest") {
        a->odd_rows = OddRows::kNearest;
      } else if (v == "mean") {
        a->odd_rows = OddRows::kMean;
      } else if (v == "none") {
        a->odd_rows = OddRows::kNone;
      } else {
        *error = "--odd-row must be nearest, mean or none";
        return false;
      }
    } else if (k == "--gap-fill") {
      a->gap_fill = true;
    } else if (k == "--no-gap-fill") {
      a->gap_fill = false;
    } else if (k == "--one-band") {
      a->one_band = true;
    } else if (k == "--ortho") {
      a->ortho = true;
    } else if (k == "--pointcloud") {
      if (!value(&a->pointcloud)) return false;
      if (a->pointcloud != "ply" && a->pointcloud != "las") {
        *error = "--pointcloud must be ply or las";
        return false;
      }
    } else if (k == "--preview") {
      a->preview = true;
    } else if (k == "--help" || k == "-h") {
      *error = "";
      return false;
    } else {
      *error = absl::StrCat("unknown argument '", k, "'");
      return false;
    }
  }
  if (a->out.empty()) {
    *error = "--out is required";
    return false;
  }
  return true;
}

int Fail(const absl::Status& st) {
  std::fprintf(stderr, "digmap-sim: %s\n", std::string(st.message()).c_str());
  return 1;
}

cv::Mat Preview(const digmap::sim::SiteTruth& site, const digmap::sim::DayFlight& f) {
  using digmap::render::ClassColor;
  const digmap::Layer& height = f.dem.Has("max") ? f.dem.at("max") : f.dem.at("elevation");
  cv::Mat img = digmap::render::Hillshade(height, site.grid.cell_size);
  // Usual areas valid that day: a faint fill (all areas blended in one pass, as a per-polygon
  // blend touches the whole image), then their outlines; objects: outlines coloured by class.
  cv::Mat overlay = img.clone();
  for (const auto& a : site.areas) {
    if (a.first_day > f.truth.day || a.last_day < f.truth.day) continue;
    digmap::render::DrawPolygon(overlay, site.grid, a.polygon, ClassColor(a.object_class), -1);
  }
  cv::addWeighted(overlay, 0.15, img, 0.85, 0.0, img);
  for (const auto& a : site.areas) {
    if (a.first_day > f.truth.day || a.last_day < f.truth.day) continue;
    digmap::render::DrawPolygon(img, site.grid, a.polygon, ClassColor(a.object_class), 1);
  }
  const int thick = site.grid.cols > 2000 ? 2 : 1;
  for (const auto& o : f.truth.objects) {
    digmap::render::DrawPolygon(img, site.grid, o.footprint, ClassColor(o.object_class), thick);
  }
  if (!site.roads.empty())
    digmap::render::DrawPath(img, site.grid, site.roads[0], digmap::render::Rgb{255, 255, 255}, 1);
  return img;
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  std::string error;
  if (!Parse(argc, argv, &args, &error)) {
    if (!error.empty()) std::fprintf(stderr, "digmap-sim: %s\n", error.c_str());
    std::fputs(kUsage, error.empty() ? stdout : stderr);
    return error.empty() ? 0 : 2;
  }
  using digmap::sim::SimConfig;
  SimConfig cfg = args.preset == "tiny"    ? SimConfig::Tiny()
                  : args.preset == "large" ? SimConfig::Large()
                                           : SimConfig::Default();
  cfg.seed = args.seed;
  if (args.days > 0) cfg.num_days = args.days;
  cfg.layout = args.layout;
  cfg.three_band = !args.one_band;
  cfg.with_ortho = args.ortho;
  cfg.object_family = args.object_family;
  cfg.terrain_family = args.terrain_family;
  cfg.sensor_family = args.sensor_family;
  cfg.density_pts_m2 = args.density;
  if (args.noise_cm) cfg.range_noise_m = *args.noise_cm * 0.01;
  cfg.odd_rows = args.odd_rows;
  cfg.gap_fill = args.gap_fill;
  std::error_code ec;
  std::filesystem::create_directories(args.out, ec);
  if (ec)
    return Fail(
        absl::InternalError(absl::StrCat("cannot create '", args.out, "': ", ec.message())));

  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  auto sim = digmap::sim::SiteSimulator::Create(cfg);
  if (!sim.ok()) return Fail(sim.status());
  const double create_s = std::chrono::duration<double>(Clock::now() - t0).count();
  const auto& site = sim->site();
  const double cells = static_cast<double>(site.grid.num_cells());
  std::printf(
      "site %d x %d cells (%.0f x %.0f m), %d days, layout %d, seed %llu: created in %.3f s (%.1f "
      "Mcells/s)\n",
      site.grid.cols, site.grid.rows, cfg.width_m, cfg.height_m, cfg.num_days, cfg.layout,
      static_cast<unsigned long long>(cfg.seed), create_s, cells / create_s * 1e-6);
  if (cfg.object_family != 0 || cfg.terrain_family != 0 || cfg.sensor_family != 0)
    std::printf("families: object %d, terrain %d, sensor %d\n", cfg.object_family,
                cfg.terrain_family, cfg.sensor_family);
  const std::string dir = args.out + "/";
  if (auto st = digmap::exporting::WriteTextFile(dir + "site.json",
                                                 digmap::exporting::SiteJson(cfg, site));
      !st.ok())
    return Fail(st);
  if (auto st = digmap::exporting::WriteTextFile(
          dir + "drive.csv", digmap::exporting::DriveCsv(sim->Drive(), site.landmarks));
      !st.ok())
    return Fail(st);
  double gen_total = 0.0;
  digmap::sim::DayFlight buffers;  // reused from day to day
  for (int d = 0; d < cfg.num_days; ++d) {
    const auto g0 = Clock::now();
    if (auto st = sim->DayInto(d, &buffers); !st.ok()) return Fail(st);
    digmap::sim::DayFlight* flight = &buffers;
    const double gen_s = std::chrono::duration<double>(Clock::now() - g0).count();
    gen_total += gen_s;
    const std::string stem = absl::StrFormat("%sday_%02d", dir, d);
    const auto w0 = Clock::now();
    std::string parts;
    auto lap = [&, t = Clock::now()](const char* what) mutable {
      const auto now = Clock::now();
      absl::StrAppendFormat(&parts, " %s %.2f s", what,
                            std::chrono::duration<double>(now - t).count());
      t = now;
    };
    if (auto st = digmap::exporting::WriteDemGeoTiff(flight->dem, stem + ".tif"); !st.ok())
      return Fail(st);
    lap("dem");
    if (auto st = digmap::exporting::WriteLayerGeoTiff(flight->truth.ground, site.grid,
                                                       stem + "_ground.tif", "ground");
        !st.ok())
      return Fail(st);
    if (auto st = digmap::exporting::WriteLayerGeoTiff(flight->truth.labels, site.grid,
                                                       stem + "_labels.tif", "label");
        !st.ok())
      return Fail(st);
    if (auto st = digmap::exporting::WriteTextFile(
            stem + "_truth.json", digmap::exporting::DayTruthJson(flight->truth, flight->date));
        !st.ok())
      return Fail(st);
    lap("truth");
    if (flight->ortho.has_value()) {
      if (auto st = digmap::exporting::WriteRgbGeoTiff(site.grid, flight->ortho->rgb,
                                                       stem + "_ortho.tif");
          !st.ok())
        return Fail(st);
      digmap::Layer surface(site.grid.rows, site.grid.cols);
      for (std::size_t i = 0; i < flight->ortho->surface.size(); ++i)
        surface.data()[i] = static_cast<float>(flight->ortho->surface[i]);
      if (auto st = digmap::exporting::WriteLayerGeoTiff(surface, site.grid, stem + "_surface.tif",
                                                         "surface");
          !st.ok())
        return Fail(st);
      lap("ortho");
    }
    if (!args.pointcloud.empty()) {
      const std::vector<std::uint8_t> no_rgb;
      const auto cloud = digmap::exporting::PointCloudFromDem(
          flight->dem, &flight->truth.labels, flight->ortho ? flight->ortho->rgb : no_rgb,
          cfg.seed);
      const absl::Status st = args.pointcloud == "ply"
                                  ? digmap::exporting::WritePly(cloud, stem + ".ply")
                                  : digmap::exporting::WriteLas(cloud, stem + ".las");
      if (!st.ok()) return Fail(st);
      lap("pointcloud");
    }
    if (args.preview) {
      const std::string png = absl::StrFormat("%spreview_day_%02d.png", dir, d);
      if (auto st = digmap::render::WritePng(Preview(site, *flight), png); !st.ok())
        return Fail(st);
      lap("preview");
    }
    const double write_s = std::chrono::duration<double>(Clock::now() - w0).count();
    int per_class[digmap::kNumObjectClasses] = {};
    int outside = 0;
    for (const auto& o : flight->truth.objects) {
      ++per_class[digmap::ToIndex(o.object_class)];
      outside += o.in_usual_area ? 0 : 1;
    }
    std::string counts;
    for (digmap::ObjectClass c : digmap::kAllObjectClasses)
      absl::StrAppend(&counts, counts.empty() ? "" : ", ", std::string(digmap::ObjectClassName(c)),
                      " ", per_class[digmap::ToIndex(c)]);
    std::printf(
        "day %2d (%s): %zu objects, generated in %.3f s (%.1f Mcells/s), written in %.3f s (%s)\n",
        d, flight->date.c_str(), flight->truth.objects.size(), gen_s, cells / gen_s * 1e-6, write_s,
        parts.c_str() + 1);
    std::printf("        %s; %d outside their usual area\n", counts.c_str(), outside);
  }
  std::printf("generation speed: %.1f Mcells/s over %d days (%.3f s per day)\n",
              cells * cfg.num_days / gen_total * 1e-6, cfg.num_days, gen_total / cfg.num_days);
  return 0;
}
