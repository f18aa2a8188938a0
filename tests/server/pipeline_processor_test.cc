// The production FlightProcessor on a simulated day (in-memory store, the default models):
// what it hands the store, and its errors.
#include "server/pipeline_processor.h"

#include <gtest/gtest.h>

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
