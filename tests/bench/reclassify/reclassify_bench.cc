// The re-classification of a site's stored flights (docs/models.md): 8 simulated flights of
// 1000 x 1000 cells (250 x 250 m at 0.25 m) uploaded through SiteState on a SQLite file,
// then the active model changes and the background job re-classifies all 8 (read the
// layers and detections, features and forest per detection, one transaction per flight),
// re-fuses the site and publishes one snapshot. The time is from the activation to the
// published snapshot.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>

#include "core/export/geotiff_writer.h"
#include "core/sim/site_simulator.h"
#include "server/ingest_queue.h"
#include "server/model_provider.h"
#include "server/pipeline_processor.h"
#include "server/site_state.h"
#include "server/store/sqlite_store.h"
#include "server/surface_models.h"

namespace digmap::server {
namespace {

constexpr int kFlights = 8;

// The uploaded site, built once for every run of the benchmark.
struct Site {
  std::string dir;
  std::unique_ptr<Store> store;
  std::unique_ptr<ModelProvider> models;
  std::unique_ptr<SurfaceModels> surface;
  std::unique_ptr<PipelineProcessor> processor;
  std::unique_ptr<IngestQueue> queue;
  std::unique_ptr<SiteState> state;
  std::int64_t site_id = 0;
  std::int64_t cells = 0;
  std::int64_t detections = 0;
};

Site* uploaded = nullptr;  // built by the first run, removed at exit

Site& Uploaded() {
  static Site* site = [] {
    auto* s = new Site;
    char tmpl[] = "/tmp/digmap_reclassify_bench_XXXXXX";
    s->dir = mkdtemp(tmpl);
    s->store = OpenSqliteStore(s->dir + "/digmap.db").value();
    s->models = std::make_unique<ModelProvider>(*s->store);
    if (!s->models->Init(DIGMAP_DEFAULT_MODEL).ok()) std::abort();
    s->surface = std::make_unique<SurfaceModels>(*s->store);
    s->processor = std::make_unique<PipelineProcessor>(*s->store, *s->models, *s->surface);
    s->queue = std::make_unique<IngestQueue>(1);
    s->state = SiteState::Open(*s->store, *s->processor, *s->models, *s->surface, *s->queue)
                   .value();
    sim::SimConfig cfg = sim::SimConfig::Default();
    cfg.width_m = 250.0;
    cfg.height_m = 250.0;
    cfg.num_days = kFlights;
    auto sim = sim::SiteSimulator::Create(cfg).value();
    SiteRecord rec;
    rec.name = "bench";
    rec.grid = sim.site().grid;
    rec.entrance = sim.site().entrance.position;
    rec.entrance_yaw = sim.site().entrance.yaw;
    s->site_id = s->state->CreateSite(rec).value()->site.id;
    s->cells = rec.grid.num_cells();
    for (int k = 0; k < kFlights; ++k) {
      auto day = sim.Day(k).value();
      auto bytes = exporting::EncodeDemGeoTiff(day.dem).value();
      UploadedFlight up;
      up.capture_time = sim.site().dates[k];
      up.content_hash = "bench-" + std::to_string(k);
      up.bytes.assign(bytes.begin(), bytes.end());
      auto added = s->state->AddFlight(s->site_id, std::move(up), {},
                                       [](int, double, const std::string&, std::int64_t) {});
      if (!added.ok()) std::abort();
      s->detections += added->flight.num_detections;
    }
    uploaded = s;
    return s;
  }();
  return *site;
}

void BM_ReclassifyEightFlights(benchmark::State& state) {
  Site& s = Uploaded();
  const std::int64_t model_id = s.models->Get(s.site_id).value().record.id;
  for (auto _ : state) {
    if (!s.state->ActivateModel(s.site_id, model_id).ok()) std::abort();
    auto job = s.state->WaitForReclassification(s.site_id, std::chrono::minutes(10));
    if (!job.ok() || job->state != ReclassificationState::kDone) {
      state.SkipWithError("the re-classification did not finish");
      break;
    }
    state.counters["job_s"] = job->seconds;
  }
  state.counters["flights"] = kFlights;
  state.counters["cells_per_flight"] = static_cast<double>(s.cells);
  state.counters["detections"] = static_cast<double>(s.detections);
}
BENCHMARK(BM_ReclassifyEightFlights)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

}  // namespace
}  // namespace digmap::server

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  if (auto* s = digmap::server::uploaded) {
    const std::string dir = s->dir;
    delete s;  // the state (and its re-classifier thread) before the store, then the file
    std::filesystem::remove_all(dir);
  }
  return 0;
}
