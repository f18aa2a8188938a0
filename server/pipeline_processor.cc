// PipelineProcessor.
#include "server/pipeline_processor.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <future>
#include <map>
#include <optional>
#include <thread>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "server/metrics.h"
#include "core/io/flight_input.h"
#include "digmap/v1/flight.pb.h"
#include "server/store/tile_codec.h"
#include "server/sync.h"

namespace digmap::server {

absl::StatusOr<io::OrthophotoRaster> DecodeOrthophoto(std::span<const std::uint8_t> bytes,
                                                      const SiteGrid& grid,
                                                      std::int64_t max_source_cells,
                                                      absl::StatusCode code,
                                                      const std::string& what) {
  io::DemReadOptions opts;
  opts.max_source_cells = max_source_cells;
  opts.max_site_cells = grid.num_cells();
  auto ortho = io::ReadOrthophotoFromBuffer(bytes, grid, opts);
  if (!ortho.ok() && !absl::IsResourceExhausted(ortho.status())) {
    return absl::Status(code,
                        absl::StrCat("cannot decode ", what, ": ", ortho.status().message()));
  }
  return ortho;
}

std::unique_ptr<pipeline::PerceptionWorkspace> PipelineProcessor::AcquireWorkspace() {
  MutexLock lock(&workspaces_mu_);
  if (workspaces_.empty()) return std::make_unique<pipeline::PerceptionWorkspace>();
  auto ws = std::move(workspaces_.back());
  workspaces_.pop_back();
  return ws;
}

void PipelineProcessor::ReleaseWorkspace(std::unique_ptr<pipeline::PerceptionWorkspace> ws) {
  MutexLock lock(&workspaces_mu_);
  workspaces_.push_back(std::move(ws));
}

std::vector<std::int64_t> PipelineProcessor::WindowIds(const SiteSnapshot& site,
                                                     const UploadedFlight& flight) const {
  std::vector<std::int64_t> newest_first;
  for (auto it = site.flights.rbegin();
       it != site.flights.rend() &&
       static_cast<int>(newest_first.size()) < options_.max_previous_days;
       ++it) {
    if (it->capture_time > flight.capture_time) continue;
    newest_first.push_back(it->id);
  }
  return std::vector<std::int64_t>(newest_first.rbegin(), newest_first.rend());
}

absl::StatusOr<std::shared_ptr<const Layer>> PipelineProcessor::DayGround(const SiteSnapshot& site,
                                                                        std::int64_t id,
                                                                        int* from_store) {
  if (auto cached = site.day_grounds->find(id); cached != site.day_grounds->end()) {
    return cached->second;
  }
  DIGMAP_ASSIGN_OR_RETURN(auto stored, store_.LoadLayers(id, {std::string(layers::kDayGround)}));
  ++*from_store;
  return std::make_shared<const Layer>(std::move(stored.at(layers::kDayGround)));
}

absl::StatusOr<std::unique_ptr<PipelineProcessor::FoldedHistory>> PipelineProcessor::HistoryFor(
    const SiteSnapshot& site, const std::vector<std::int64_t>& window,
    pipeline::PerceptionWorkspace& ws, const CancelToken& cancel, int* folded, int* from_store) {
  std::unique_ptr<FoldedHistory> h;
  {
    MutexLock lock(&histories_mu_);
    if (auto it = histories_.find(site.site.id); it != histories_.end()) {
      h = std::move(it->second);
      histories_.erase(it);
    }
  }
  // How much of the window (from its oldest flight) the kept history already ends with.
  std::size_t have = 0;
  if (h != nullptr) {
    for (std::size_t j = std::min(window.size(), h->ids.size()); j > 0; --j) {
      if (std::equal(window.begin(), window.begin() + static_cast<std::ptrdiff_t>(j),
                     h->ids.end() - static_cast<std::ptrdiff_t>(j))) {
        have = j;
        break;
      }
    }
  }
  // No match (or no earlier flight at all: a flight dated before every other one): start
  // from an empty history. A kept one is never used beyond what matches the window.
  if (h == nullptr || have == 0) h = std::make_unique<FoldedHistory>();
  for (std::size_t j = have; j < window.size(); ++j) {
    DIGMAP_ASSIGN_OR_RETURN(auto ground, DayGround(site, window[j], from_store));
    DIGMAP_RETURN_IF_ERROR(ground::FoldGroundHistory(*ground, site.site.grid.cell_size,
                                                     options_.perception.ground, ws.ground,
                                                     h->history, cancel));
    h->ids.push_back(window[j]);
    ++*folded;
  }
  // Only the window's ids matter for the next match.
  if (h->ids.size() > window.size()) {
    h->ids.erase(h->ids.begin(),
                 h->ids.end() - static_cast<std::ptrdiff_t>(window.size()));
  }
  return h;
}

void PipelineProcessor::KeepHistory(std::int64_t site_id, std::unique_ptr<FoldedHistory> h) {
  MutexLock lock(&histories_mu_);
  h->last_use = ++history_uses_;
  histories_[site_id] = std::move(h);
  while (static_cast<int>(histories_.size()) > std::max(0, options_.max_cached_histories)) {
    auto oldest = histories_.begin();
    for (auto it = histories_.begin(); it != histories_.end(); ++it) {
      if (it->second->last_use < oldest->second->last_use) oldest = it;
    }
    histories_.erase(oldest);
  }
}

absl::StatusOr<FlightData> PipelineProcessor::Process(const SiteSnapshot& site,
                                                      const UploadedFlight& flight,
                                                      const CancelToken& cancel,
                                                      const ProgressFn& progress) {
  progress(v1::STAGE_DECODING, 0.0, "decoding");
  const auto t0 = std::chrono::steady_clock::now();
  io::FlightInputOptions input;
  input.max_source_cells = options_.max_source_cells;
  input.crs = flight.crs;
  auto dem = io::ReadFlightInput(flight.bytes, flight.format, site.site.grid, input, cancel);
  if (!dem.ok()) {
    // Every decode failure is the upload's fault except resource limits and cancellation.
    if (absl::IsResourceExhausted(dem.status()) || absl::IsCancelled(dem.status()) ||
        absl::IsDeadlineExceeded(dem.status())) {
      return dem.status();
    }
    return absl::InvalidArgumentError(absl::StrCat("cannot decode the ",
                                                   std::string(InputFormatName(flight.format)),
                                                   " upload: ", dem.status().message()));
  }
  DIGMAP_RETURN_IF_ERROR(cancel.Check());

  // The decoded layers are final: their tiles are compressed for the store on a second
  // thread while perception runs (the commit then compresses only the grounds).
  std::map<std::string, std::vector<std::vector<std::uint8_t>>> encoded;
  double encode_seconds = 0;
  std::thread encoder([&] {
    const auto a = std::chrono::steady_clock::now();
    for (const auto& name : dem->LayerNames()) encoded[name] = EncodeLayerTiles(dem->at(name));
    encode_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
  });
  struct Joiner {
    std::thread& t;
    ~Joiner() {
      if (t.joinable()) t.join();
    }
  } join_encoder{encoder};
  // The orthophoto decodes alongside perception too (its classification needs the ground).
  std::future<absl::StatusOr<io::OrthophotoRaster>> ortho;
  if (!flight.ortho.empty()) {
    ortho = std::async(std::launch::async, [&] {
      return DecodeOrthophoto(flight.ortho, site.site.grid, options_.max_source_cells,
                              absl::StatusCode::kInvalidArgument, "the orthophoto");
    });
  }

  const auto t_previous = std::chrono::steady_clock::now();
  int from_store = 0, folded = 0;
  const std::vector<std::int64_t> window = WindowIds(site, flight);
  auto workspace = AcquireWorkspace();
  struct Releaser {
    PipelineProcessor* p;
    std::unique_ptr<pipeline::PerceptionWorkspace>& ws;
    ~Releaser() {
      if (ws != nullptr) p->ReleaseWorkspace(std::move(ws));
    }
  } release_workspace{this, workspace};
  DIGMAP_ASSIGN_OR_RETURN(auto history,
                          HistoryFor(site, window, *workspace, cancel, &folded, &from_store));

  const auto t1 = std::chrono::steady_clock::now();
  progress(v1::STAGE_GROUND, 0.1, "ground and objects");
  DIGMAP_ASSIGN_OR_RETURN(auto model, models_.Get(site.site.id));
  pipeline::FlightPerception perception;
  const absl::Status perceived = pipeline::PerceiveFlight(
      *dem, ground::EarlierGrounds(history->history, static_cast<int>(window.size())),
      *model.model, options_.perception, *workspace, perception, cancel);
  DIGMAP_RETURN_IF_ERROR(perceived);
  KeepHistory(site.site.id, std::move(history));
  ReleaseWorkspace(std::move(workspace));  // for the next upload while this one is stored
  progress(v1::STAGE_CLASSIFYING, 0.9, "classified");
  const auto t2 = std::chrono::steady_clock::now();
  encoder.join();  // before `dem` is moved
  const auto t3 = std::chrono::steady_clock::now();
  auto secs = [](auto a, auto b) { return std::chrono::duration<double>(b - a).count(); };
  Metrics& metrics = Metrics::Global();
  metrics.ObserveStage("decode", secs(t0, t_previous));
  metrics.ObserveStage("previous_grounds", secs(t_previous, t1));
  metrics.ObserveStage("perception", secs(t1, t2));
  spdlog::info(
      "flight of site {}: decode {:.2f} s, ground history of {} earlier flights {:.2f} s "
      "({} folded now, {} read from the store), perception {:.2f} s (segment {:.2f} s, "
      "classify {:.2f} s); raw layer tiles {:.2f} s alongside (then waited {:.2f} s)",
      site.site.id, secs(t0, t_previous), window.size(), secs(t_previous, t1), folded, from_store,
      secs(t1, t2), perception.seconds_segment, perception.seconds_classify, encode_seconds,
      secs(t2, t3));

  // The orthophoto's surface classes, with the heights above this flight's ground.
  std::optional<Layer> surface;
  if (!flight.ortho.empty()) {
    const auto t_ortho = std::chrono::steady_clock::now();
    DIGMAP_ASSIGN_OR_RETURN(auto decoded, ortho.get());
    DIGMAP_ASSIGN_OR_RETURN(surface, surface_models_.Classify(
                                         site.site.id, decoded,
                                         perception.segmented.height_above_ground));
    spdlog::info(
        "flight of site {}: orthophoto (decoded alongside perception) classified {:.2f} s after it",
        site.site.id, secs(t_ortho, std::chrono::steady_clock::now()));
  }

  FlightData data;
  data.encoded_tiles = std::move(encoded);
  data.record.site_id = site.site.id;
  data.record.capture_time = flight.capture_time;
  data.record.content_hash = flight.content_hash;
  data.record.format = flight.format;
  data.record.state = FlightState::kReady;
  data.layers = std::move(*dem);
  DIGMAP_RETURN_IF_ERROR(
      data.layers.Add(layers::kDayGround, std::move(perception.segmented.day_ground)));
  DIGMAP_RETURN_IF_ERROR(
      data.layers.Add(layers::kGround, std::move(perception.segmented.ground)));
  if (surface) DIGMAP_RETURN_IF_ERROR(data.layers.Add(layers::kSurface, std::move(*surface)));
  data.detections = std::move(perception.detections);
  data.orthophoto = flight.ortho;
  return data;
}

}  // namespace digmap::server
