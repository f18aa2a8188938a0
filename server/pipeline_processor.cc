// PipelineProcessor.
#include "server/pipeline_processor.h"

#include <chrono>

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/io/dem_reader.h"
#include "core/io/point_cloud.h"
#include "digmap/v1/flight.pb.h"
#include "server/site_models.h"

namespace digmap::server {
namespace {

absl::StatusOr<LayeredRaster> Decode(const UploadedFlight& flight, const SiteGrid& grid,
                                     std::int64_t max_source_cells) {
  const std::span<const std::uint8_t> bytes(flight.bytes);
  if (flight.format == "geotiff") {
    io::DemReadOptions opts;
    opts.max_source_cells = max_source_cells;
    opts.max_site_cells = grid.num_cells();
    return io::ReadDemFromBuffer(bytes, grid, opts);
  }
  io::PointCloudFormat format;
  if (flight.format == "pcd") {
    format = io::PointCloudFormat::kPcd;
  } else if (flight.format == "ply") {
    format = io::PointCloudFormat::kPly;
  } else if (flight.format == "las") {
    format = io::PointCloudFormat::kLas;
  } else {
    return absl::InvalidArgumentError(absl::StrCat("unsupported format '", flight.format, "'"));
  }
  DIGMAP_ASSIGN_OR_RETURN(auto cloud, io::ReadPointCloudFromBuffer(bytes, format, grid));
  cloud.raster.Remove("count");
  return std::move(cloud.raster);
}

}  // namespace

std::unique_ptr<pipeline::PerceptionWorkspace> PipelineProcessor::AcquireWorkspace() {
  std::lock_guard lock(workspaces_mu_);
  if (workspaces_.empty()) return std::make_unique<pipeline::PerceptionWorkspace>();
  auto ws = std::move(workspaces_.back());
  workspaces_.pop_back();
  return ws;
}

void PipelineProcessor::ReleaseWorkspace(std::unique_ptr<pipeline::PerceptionWorkspace> ws) {
  std::lock_guard lock(workspaces_mu_);
  workspaces_.push_back(std::move(ws));
}

absl::StatusOr<FlightData> PipelineProcessor::Process(const SiteSnapshot& site,
                                                      const UploadedFlight& flight,
                                                      const CancelToken& cancel,
                                                      const ProgressFn& progress) {
  progress(v1::STAGE_DECODING, 0.0, "decoding");
  const auto t0 = std::chrono::steady_clock::now();
  auto dem = Decode(flight, site.site.grid, options_.max_source_cells);
  if (!dem.ok()) {
    // Every decode failure is the upload's fault except resource limits.
    if (absl::IsResourceExhausted(dem.status())) return dem.status();
    return absl::InvalidArgumentError(absl::StrCat("cannot decode the ", flight.format,
                                                   " upload: ", dem.status().message()));
  }
  DIGMAP_RETURN_IF_ERROR(cancel.Check());

  // The newest earlier flights' day grounds feed the multi-day consistency check.
  std::vector<Layer> previous;
  for (auto it = site.flights.rbegin();
       it != site.flights.rend() && static_cast<int>(previous.size()) < options_.max_previous_days;
       ++it) {
    if (it->capture_time > flight.capture_time) continue;
    auto layers = store_.LoadLayers(it->id, {flight_layers::kDayGround});
    if (!layers.ok()) return layers.status();
    previous.push_back(std::move(layers->at(flight_layers::kDayGround)));
  }
  std::vector<const Layer*> previous_ptrs;
  for (auto it = previous.rbegin(); it != previous.rend(); ++it) previous_ptrs.push_back(&*it);

  const auto t1 = std::chrono::steady_clock::now();
  progress(v1::STAGE_GROUND, 0.1, "ground and objects");
  DIGMAP_ASSIGN_OR_RETURN(auto model, models_.Get(site.site.id));
  pipeline::FlightPerception perception;
  auto workspace = AcquireWorkspace();
  const absl::Status perceived = pipeline::PerceiveFlight(
      *dem, previous_ptrs, *model.model, options_.perception, *workspace, perception, cancel);
  ReleaseWorkspace(std::move(workspace));
  DIGMAP_RETURN_IF_ERROR(perceived);
  progress(v1::STAGE_CLASSIFYING, 0.9, "classified");
  const auto t2 = std::chrono::steady_clock::now();
  auto secs = [](auto a, auto b) { return std::chrono::duration<double>(b - a).count(); };
  spdlog::info("flight of site {}: decode + previous grounds {:.2f} s, perception {:.2f} s "
               "(segment {:.2f} s, classify {:.2f} s)",
               site.site.id, secs(t0, t1), secs(t1, t2), perception.seconds_segment,
               perception.seconds_classify);

  FlightData data;
  data.record.site_id = site.site.id;
  data.record.capture_time = flight.capture_time;
  data.record.content_hash = flight.content_hash;
  data.record.format = flight.format;
  data.record.state = FlightState::kReady;
  data.layers = std::move(*dem);
  DIGMAP_RETURN_IF_ERROR(
      data.layers.Add(flight_layers::kDayGround, std::move(perception.segmented.day_ground)));
  DIGMAP_RETURN_IF_ERROR(data.layers.Add(flight_layers::kGround, std::move(perception.segmented.ground)));
  data.detections = std::move(perception.detections);
  return data;
}

}  // namespace digmap::server
