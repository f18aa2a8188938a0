// Test helpers for the server units: an in-memory store, a store that injects faults, a
// flight processor that makes layers from the upload's bytes (and can be held), and a
// SiteState on them.
#pragma once

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>

#include "server/convert.h"
#include "server/flight_processor.h"
#include "server/ingest_queue.h"
#include "server/model_provider.h"
#include "server/site_state.h"
#include "server/store/sqlite_store.h"
#include "server/surface_models.h"

namespace digmap::server::testing {

// Makes a flight from the bytes: "elevation" = bytes cyclically, ground 0, one detection per
// 1000 bytes. Bytes starting "BAD" are an undecodable upload. While held (Hold), Process
// waits in its ground stage until Release or the token's cancellation.
class BytesProcessor final : public FlightProcessor {
 public:
  absl::StatusOr<FlightData> Process(const SiteSnapshot& site, const UploadedFlight& flight,
                                     const CancelToken& cancel, const ProgressFn& progress) override {
    if (flight.bytes.size() >= 3 && flight.bytes[0] == 'B' && flight.bytes[1] == 'A' &&
        flight.bytes[2] == 'D') {
      return absl::InvalidArgumentError("not a GeoTIFF: bad magic");
    }
    progress(3, 0.5, "ground");
    {
      std::unique_lock lock(mu_);
      ++entered_;
      cv_.notify_all();
      while (held_ && !cancel.cancelled()) cv_.wait_for(lock, std::chrono::milliseconds(5));
    }
    if (auto st = cancel.Check(); !st.ok()) return st;
    FlightData d;
    d.record = {0, site.site.id, flight.capture_time, flight.content_hash, flight.format,
                FlightState::kReady, 0, 0, ""};
    d.layers = LayeredRaster(site.site.grid);
    Layer& e = d.layers.Add(layers::kElevation);
    for (std::size_t i = 0; i < static_cast<std::size_t>(e.size()); ++i) {
      e.data()[i] = flight.bytes[i % flight.bytes.size()];
    }
    d.layers.Add(layers::kGround, 0.0f);
    for (std::size_t i = 0; i < flight.bytes.size() / 1000; ++i) {
      Detection det;
      det.id = static_cast<std::int64_t>(i + 1);
      det.object_class = ObjectClass::kDumpTruck;
      det.footprint.cells = {{1, static_cast<int>(i)}};
      d.detections.push_back(det);
    }
    return d;
  }

  void Hold() {
    std::lock_guard lock(mu_);
    held_ = true;
  }
  void Release() {
    std::lock_guard lock(mu_);
    held_ = false;
    cv_.notify_all();
  }
  // Waits until `n` calls have entered the ground stage (false after 10 s).
  bool WaitEntered(int n) {
    std::unique_lock lock(mu_);
    return cv_.wait_for(lock, std::chrono::seconds(10), [&] { return entered_ >= n; });
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  bool held_ = false;
  int entered_ = 0;
};

// Forwards every call to `inner`; a test overrides what it breaks.
class ForwardingStore : public Store {
 public:
  explicit ForwardingStore(std::unique_ptr<Store> inner) : inner_(std::move(inner)) {}
  absl::StatusOr<SiteRecord> CreateSite(SiteRecord site) override {
    return inner_->CreateSite(std::move(site));
  }
  absl::StatusOr<SiteRecord> GetSite(std::int64_t id) override { return inner_->GetSite(id); }
  absl::StatusOr<std::vector<SiteRecord>> ListSites() override { return inner_->ListSites(); }
  absl::Status DeleteSite(std::int64_t id) override { return inner_->DeleteSite(id); }
  absl::StatusOr<std::optional<FlightRecord>> FindFlightByHash(std::int64_t site,
                                                               const std::string& hash) override {
    return inner_->FindFlightByHash(site, hash);
  }
  absl::StatusOr<std::int64_t> ReserveFlightId() override { return inner_->ReserveFlightId(); }
  absl::StatusOr<FlightRecord> CommitFlight(const FlightData& flight) override {
    return inner_->CommitFlight(flight);
  }
  absl::StatusOr<FlightRecord> GetFlight(std::int64_t id) override { return inner_->GetFlight(id); }
  absl::StatusOr<std::vector<FlightRecord>> ListFlights(std::int64_t site) override {
    return inner_->ListFlights(site);
  }
  absl::StatusOr<LayeredRaster> LoadLayers(std::int64_t id,
                                           const std::vector<std::string>& names) override {
    return inner_->LoadLayers(id, names);
  }
  absl::StatusOr<std::vector<Detection>> LoadDetections(std::int64_t id) override {
    return inner_->LoadDetections(id);
  }
  absl::Status DeleteFlight(std::int64_t id) override { return inner_->DeleteFlight(id); }
  absl::Status SetLabels(std::int64_t id,
                         const std::vector<std::pair<std::int64_t, ObjectClass>>& l) override {
    return inner_->SetLabels(id, l);
  }
  absl::StatusOr<std::vector<std::pair<std::int64_t, ObjectClass>>> GetLabels(
      std::int64_t id) override {
    return inner_->GetLabels(id);
  }
  absl::StatusOr<AreaLabelRecord> AddAreaLabel(AreaLabelRecord label) override {
    return inner_->AddAreaLabel(std::move(label));
  }
  absl::StatusOr<std::vector<AreaLabelRecord>> GetAreaLabels(std::int64_t id) override {
    return inner_->GetAreaLabels(id);
  }
  absl::StatusOr<ModelRecord> SaveModel(ModelRecord m) override {
    return inner_->SaveModel(std::move(m));
  }
  absl::StatusOr<ModelRecord> LoadActiveModel(std::int64_t site) override {
    return inner_->LoadActiveModel(site);
  }
  absl::StatusOr<std::vector<ModelRecord>> ListModels(std::int64_t site) override {
    return inner_->ListModels(site);
  }
  absl::StatusOr<ModelRecord> GetModel(std::int64_t id) override { return inner_->GetModel(id); }
  absl::Status SetActiveModel(std::int64_t site, std::int64_t model) override {
    return inner_->SetActiveModel(site, model);
  }
  absl::StatusOr<std::int64_t> PendingReclassification(std::int64_t site) override {
    return inner_->PendingReclassification(site);
  }
  absl::Status FinishReclassification(std::int64_t site, std::int64_t model) override {
    return inner_->FinishReclassification(site, model);
  }
  absl::Status UpdateDetectionClasses(std::int64_t flight,
                                      const std::vector<Detection>& detections) override {
    return inner_->UpdateDetectionClasses(flight, detections);
  }
  absl::Status ReplaceDetections(std::int64_t flight,
                                 const std::vector<Detection>& detections) override {
    return inner_->ReplaceDetections(flight, detections);
  }
  absl::StatusOr<std::optional<std::vector<std::uint8_t>>> LoadOrthophoto(std::int64_t id) override {
    return inner_->LoadOrthophoto(id);
  }
  absl::StatusOr<bool> HasOrthophoto(std::int64_t id) override { return inner_->HasOrthophoto(id); }
  absl::Status ReplaceFlightLayer(std::int64_t id, const std::string& name,
                                  const Layer& layer) override {
    return inner_->ReplaceFlightLayer(id, name, layer);
  }
  absl::Status SetSurfaceLabels(std::int64_t id, const Layer* labels) override {
    return inner_->SetSurfaceLabels(id, labels);
  }
  absl::StatusOr<std::optional<Layer>> LoadSurfaceLabels(std::int64_t id) override {
    return inner_->LoadSurfaceLabels(id);
  }
  absl::StatusOr<ModelRecord> SaveSurfaceModel(ModelRecord m) override {
    return inner_->SaveSurfaceModel(std::move(m));
  }
  absl::StatusOr<std::optional<ModelRecord>> LoadSurfaceModel(std::int64_t site) override {
    return inner_->LoadSurfaceModel(site);
  }
  absl::Status SaveSparseMap(std::int64_t site, const std::string& text) override {
    return inner_->SaveSparseMap(site, text);
  }
  absl::StatusOr<std::optional<std::string>> LoadSparseMap(std::int64_t site) override {
    return inner_->LoadSparseMap(site);
  }
  absl::StatusOr<TokenRecord> CreateToken(TokenRecord t) override {
    return inner_->CreateToken(std::move(t));
  }
  absl::StatusOr<std::vector<TokenRecord>> ListTokens() override { return inner_->ListTokens(); }
  absl::Status RevokeToken(std::int64_t id) override { return inner_->RevokeToken(id); }
  absl::Status Check() override { return inner_->Check(); }
  absl::StatusOr<BackupInfo> Backup(const std::string& dest) override {
    return inner_->Backup(dest);
  }

 private:
  std::unique_ptr<Store> inner_;
};

// A small site (64 x 96 cells of 0.25 m) with the default vehicles.
inline SiteRecord SmallSite(const std::string& name) {
  SiteRecord site;
  site.name = name;
  site.grid = {"EPSG:6691", 381000.0, 3951000.0, 0.25, 64, 96};
  site.entrance = {381012.0, 3951000.125};
  site.vehicles = DefaultVehicleProfiles();
  return site;
}

// An upload of `bytes` (hash = the bytes themselves: unique per content).
inline UploadedFlight Upload(const std::string& bytes,
                             const std::string& capture_time = "2026-04-01T10:00:00Z") {
  UploadedFlight f;
  f.capture_time = capture_time;
  f.content_hash = bytes.substr(0, 64) + std::to_string(bytes.size());
  f.bytes.assign(bytes.begin(), bytes.end());
  return f;
}

inline void NoProgress(int, double, const std::string&, std::int64_t) {}

// A SiteState on an in-memory store (or `store`), the BytesProcessor and 2 ingest workers.
struct TestSites {
  explicit TestSites(std::unique_ptr<Store> store_in = nullptr)
      : store(store_in ? std::move(store_in) : OpenSqliteStore(":memory:").value()),
        models(*store),
        surface_models(*store) {
    Open();
  }
  ~TestSites() { queue.Stop(); }

  // (Re)opens the state on the store, as a restart would.
  void Open() {
    state.reset();
    auto opened = SiteState::Open(*store, processor, models, surface_models, queue);
    ASSERT_TRUE(opened.ok()) << opened.status();
    state = std::move(*opened);
  }
  std::int64_t AddSite(const std::string& name) {
    auto snap = state->CreateSite(SmallSite(name));
    EXPECT_TRUE(snap.ok()) << snap.status();
    return snap.ok() ? (*snap)->site.id : 0;
  }
  absl::StatusOr<AddedFlight> AddFlight(std::int64_t site, const std::string& bytes,
                                        const std::string& time = "2026-04-01T10:00:00Z",
                                        const CancelToken& cancel = {}) {
    return state->AddFlight(site, Upload(bytes, time), cancel, NoProgress);
  }

  std::unique_ptr<Store> store;
  ModelProvider models;
  SurfaceModels surface_models;
  BytesProcessor processor;
  IngestQueue queue{2};
  std::unique_ptr<SiteState> state;
};

}  // namespace digmap::server::testing
