// The production FlightProcessor on a simulated day (in-memory store, the default models):
// what it hands the store, and its errors.
#include "server/pipeline_processor.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <tuple>

#include "core/export/geotiff_writer.h"
#include "core/sim/site_simulator.h"
#include "server/store/sqlite_store.h"

namespace digmap::server {
namespace {

struct Day {
  SiteSnapshot site;
  UploadedFlight flight;
};

Day SimulatedDay() {
  auto cfg = sim::SimConfig::Tiny();
  cfg.num_days = 1;
  cfg.with_ortho = true;
  auto sim = sim::SiteSimulator::Create(cfg);
  EXPECT_TRUE(sim.ok());
  auto day = sim->Day(0);
  auto tiff = exporting::EncodeDemGeoTiff(day->dem);
  auto ortho = exporting::EncodeRgbGeoTiff(sim->site().grid, day->ortho->rgb);
  EXPECT_TRUE(tiff.ok() && ortho.ok());
  Day out;
  out.site.site.id = 1;
  out.site.site.grid = sim->site().grid;
  out.flight.capture_time = sim->site().dates[0];
  out.flight.content_hash = "h";
  out.flight.bytes = *tiff;
  out.flight.ortho = *ortho;
  return out;
}

class PipelineProcessorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(models_.Init(DIGMAP_DEFAULT_MODEL).ok());
    ASSERT_TRUE(surface_models_.Init(DIGMAP_DEFAULT_SURFACE_MODEL).ok());
  }
  std::unique_ptr<Store> store_ = OpenSqliteStore(":memory:").value();
  ModelProvider models_{*store_};
  SurfaceModels surface_models_{*store_};
  PipelineProcessor processor_{*store_, models_, surface_models_};
  std::vector<int> stages_;
  ProgressFn progress_ = [this](int stage, double, const std::string&) { stages_.push_back(stage); };
};

TEST_F(PipelineProcessorTest, MakesEverythingTheStoreKeeps) {
  const Day day = SimulatedDay();
  auto data = processor_.Process(day.site, day.flight, {}, progress_);
  ASSERT_TRUE(data.ok()) << data.status();
  EXPECT_EQ(data->record.id, 0) << "ids are the store's";
  EXPECT_EQ(data->record.site_id, 1);
  EXPECT_EQ(data->record.format, InputFormat::kGeoTiff);
  EXPECT_EQ(data->record.capture_time, day.flight.capture_time);
  for (std::string_view layer : {layers::kMax, layers::kMin, layers::kMean, layers::kDayGround,
                                 layers::kGround, layers::kSurface}) {
    EXPECT_TRUE(data->layers.Has(layer)) << layer;
  }
  EXPECT_GT(data->detections.size(), 5u);
  EXPECT_FALSE(data->encoded_tiles.empty()) << "raw layers encoded while perception ran";
  EXPECT_EQ(data->orthophoto, day.flight.ortho);
  EXPECT_GE(stages_.size(), 3u);
}

// The processor keeps each site's ground history folded between uploads and folds only the
// flights it lacks. Its grounds must equal those of a processor that rebuilds the window
// from the day grounds on every upload: in order, with the window sliding, after a flight
// captured earlier than the newest, and after a deletion.
TEST_F(PipelineProcessorTest, KeptGroundHistoryGivesTheGroundsOfARebuiltOne) {
  auto cfg = sim::SimConfig::Tiny();
  cfg.num_days = 7;
  cfg.terrain_family = 1;  // earthworks change the ground every day
  auto sim = sim::SiteSimulator::Create(cfg);
  ASSERT_TRUE(sim.ok()) << sim.status();
  PipelineOptions options;
  options.max_previous_days = 3;
  PipelineProcessor kept{*store_, models_, surface_models_, options};
  SiteSnapshot site;
  site.site.id = 7;
  site.site.grid = sim->site().grid;
  auto grounds = std::make_shared<DayGroundCache>();
  // Upload order: days 0, 1, 2, 3, then day 5, day 4 (captured before 5), then day 6 after
  // day 3 was deleted, then day 2's DEM again, dated before every other flight (no earlier
  // flight: no history at all, whatever the kept one holds).
  const std::vector<int> order = {0, 1, 2, 3, 5, 4, 6, -2};
  std::int64_t next_id = 1;
  for (int entry : order) {
    const int day = std::abs(entry);
    if (day == 6) {
      std::erase_if(site.flights, [](const FlightRecord& f) { return f.id == 4; });
      grounds->erase(4);
    }
    auto d = sim->Day(day);
    ASSERT_TRUE(d.ok());
    auto tiff = exporting::EncodeDemGeoTiff(d->dem);
    ASSERT_TRUE(tiff.ok());
    UploadedFlight flight;
    flight.capture_time = entry < 0 ? "2000-01-01T00:00:00Z" : sim->site().dates[day];
    flight.content_hash = std::to_string(day);
    flight.bytes = *tiff;
    site.day_grounds = grounds;
    PipelineProcessor rebuilt{*store_, models_, surface_models_, options};
    auto a = kept.Process(site, flight, {}, progress_);
    auto b = rebuilt.Process(site, flight, {}, progress_);
    ASSERT_TRUE(a.ok() && b.ok()) << a.status() << b.status();
    const Layer& ga = a->layers.at(layers::kGround);
    const Layer& gb = b->layers.at(layers::kGround);
    ASSERT_EQ(ga.size(), gb.size());
    std::int64_t differ = 0, valid = 0;
    for (std::int64_t i = 0; i < ga.size(); ++i) {
      const float x = ga.data()[i], y = gb.data()[i];
      differ += !(x == y || (std::isnan(x) && std::isnan(y)));
      valid += !std::isnan(x);
    }
    EXPECT_EQ(differ, 0) << "day " << day;
    EXPECT_GT(valid, ga.size() / 2);
    EXPECT_EQ(a->detections.size(), b->detections.size()) << "day " << day;
    // The flight joins the site, captured in time order.
    FlightRecord rec = a->record;
    rec.id = next_id++;
    site.flights.push_back(rec);
    std::sort(site.flights.begin(), site.flights.end(),
              [](const FlightRecord& x, const FlightRecord& y) {
                return std::tie(x.capture_time, x.id) < std::tie(y.capture_time, y.id);
              });
    (*grounds)[rec.id] = std::make_shared<const Layer>(a->layers.at(layers::kDayGround));
  }
}

TEST_F(PipelineProcessorTest, UndecodableUploadsAreInvalidArgumentNamingTheFormat) {
  Day day = SimulatedDay();
  day.flight.bytes.assign(5000, 0x42);
  auto data = processor_.Process(day.site, day.flight, {}, progress_);
  EXPECT_EQ(data.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(data.status().message().find("geotiff"), std::string_view::npos) << data.status();
  day = SimulatedDay();
  day.flight.ortho.assign(3000, 0x17);
  data = processor_.Process(day.site, day.flight, {}, progress_);
  EXPECT_EQ(data.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(data.status().message().find("orthophoto"), std::string_view::npos) << data.status();
}

TEST_F(PipelineProcessorTest, CancelledTokenStopsIt) {
  const Day day = SimulatedDay();
  CancelToken cancel;
  cancel.Cancel();
  EXPECT_EQ(processor_.Process(day.site, day.flight, cancel, progress_).status().code(),
            absl::StatusCode::kCancelled);
}

}  // namespace
}  // namespace digmap::server
