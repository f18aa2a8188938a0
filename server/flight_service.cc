// FlightService: receives the stream, hashes it, runs the processor on the ingest queue,
// commits atomically, publishes the new snapshot.
#include "server/flight_service.h"

#include <openssl/evp.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>
#include <future>

#include "absl/strings/str_cat.h"
#include "core/io/crs.h"
#include "server/call_context.h"
#include "server/convert.h"
#include "server/status_util.h"

namespace digmap::server {
namespace {

class Sha256 {
 public:
  Sha256() : ctx_(EVP_MD_CTX_new()) { EVP_DigestInit_ex(ctx_, EVP_sha256(), nullptr); }
  ~Sha256() { EVP_MD_CTX_free(ctx_); }
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;
  void Update(const std::string& data) { EVP_DigestUpdate(ctx_, data.data(), data.size()); }
  std::string HexDigest() {
    unsigned char md[EVP_MAX_MD_SIZE];
    unsigned int len = 0;
    EVP_DigestFinal_ex(ctx_, md, &len);
    std::string hex;
    char buf[3];
    for (unsigned int i = 0; i < len; ++i) {
      std::snprintf(buf, sizeof(buf), "%02x", md[i]);
      hex += buf;
    }
    return hex;
  }

 private:
  EVP_MD_CTX* ctx_;
};

grpc::Status Error(grpc::StatusCode code, const std::string& msg) { return {code, msg}; }

}  // namespace

FlightService::FlightService(Store& store, SiteRegistry& registry, SiteModels& models,
                             FlightProcessor& processor, IngestQueue& queue, ProgressHub& progress,
                             FlightLimits limits)
    : store_(store),
      registry_(registry),
      models_(models),
      processor_(processor),
      queue_(queue),
      progress_(progress),
      limits_(limits) {}

std::mutex& FlightService::SiteMutex(std::int64_t site_id) {
  std::lock_guard lock(site_mus_mu_);
  auto& m = site_mus_[site_id];
  if (!m) m = std::make_unique<std::mutex>();
  return *m;
}

grpc::Status FlightService::UploadFlight(grpc::ServerContext* context,
                                         grpc::ServerReader<v1::UploadFlightRequest>* reader,
                                         v1::UploadFlightResponse* response) {
  const auto t0 = std::chrono::steady_clock::now();
  v1::UploadFlightRequest msg;
  if (!reader->Read(&msg) || !msg.has_header()) {
    return Error(grpc::StatusCode::INVALID_ARGUMENT, "the first message must carry the header");
  }
  const v1::UploadHeader header = msg.header();
  auto site = registry_.Get(header.site_id());
  if (!site) {
    return Error(grpc::StatusCode::NOT_FOUND, absl::StrCat("no site with id ", header.site_id()));
  }
  auto format = FormatFromProto(header.format());
  if (!format.ok()) return ToGrpc(format.status());
  if (header.capture_time().size() > 64) {
    return Error(grpc::StatusCode::INVALID_ARGUMENT, "capture_time is too long");
  }
  if (auto days = CaptureTimeDays(header.capture_time()); !days.ok()) return ToGrpc(days.status());
  if (!header.crs().empty()) {
    if (auto st = io::ValidateInputCrs(header.crs()); !st.ok()) return ToGrpc(st);
  }
  if (header.total_bytes() <= 0 || header.ortho_bytes() < 0) {
    return Error(grpc::StatusCode::INVALID_ARGUMENT,
                 "total_bytes must be > 0 and ortho_bytes >= 0");
  }
  if (header.total_bytes() + header.ortho_bytes() > limits_.max_upload_bytes) {
    return Error(grpc::StatusCode::RESOURCE_EXHAUSTED,
                 absl::StrCat("upload of ", header.total_bytes() + header.ortho_bytes(),
                              " bytes exceeds the limit of ", limits_.max_upload_bytes));
  }
  const std::string upload_id = absl::StrCat("u", next_upload_.fetch_add(1));
  auto report = [&, site_id = header.site_id()](int stage, double fraction, const std::string& m,
                                                std::int64_t flight_id = 0) {
    progress_.Publish({site_id, upload_id, stage, fraction, m, flight_id});
  };

  UploadedFlight flight;
  flight.format = *format;
  flight.capture_time = header.capture_time();
  flight.crs = header.crs();
  flight.bytes.reserve(static_cast<std::size_t>(header.total_bytes()));
  flight.ortho.reserve(static_cast<std::size_t>(header.ortho_bytes()));
  Sha256 sha;
  std::int64_t last_report = 0;
  while (reader->Read(&msg)) {
    std::vector<std::uint8_t>* target = nullptr;
    std::int64_t limit = 0;
    const std::string* data = nullptr;
    if (msg.has_chunk()) {
      target = &flight.bytes;
      limit = header.total_bytes();
      data = &msg.chunk();
      if (!flight.ortho.empty()) {
        return Error(grpc::StatusCode::INVALID_ARGUMENT, "main file chunk after orthophoto chunks");
      }
    } else if (msg.has_ortho_chunk()) {
      target = &flight.ortho;
      limit = header.ortho_bytes();
      data = &msg.ortho_chunk();
    } else {
      return Error(grpc::StatusCode::INVALID_ARGUMENT, "a second header in one upload");
    }
    if (static_cast<std::int64_t>(target->size() + data->size()) > limit) {
      return Error(grpc::StatusCode::INVALID_ARGUMENT,
                   "more bytes arrived than the header's total_bytes / ortho_bytes");
    }
    sha.Update(*data);
    target->insert(target->end(), data->begin(), data->end());
    const std::int64_t got = static_cast<std::int64_t>(flight.bytes.size() + flight.ortho.size());
    if (got - last_report >= (8 << 20)) {
      last_report = got;
      report(v1::STAGE_RECEIVING,
             0.2 * static_cast<double>(got) /
                 static_cast<double>(header.total_bytes() + header.ortho_bytes()),
             "receiving");
    }
  }
  if (context->IsCancelled()) return Error(grpc::StatusCode::CANCELLED, "upload cancelled");
  if (static_cast<std::int64_t>(flight.bytes.size()) != header.total_bytes() ||
      static_cast<std::int64_t>(flight.ortho.size()) != header.ortho_bytes()) {
    return Error(grpc::StatusCode::INVALID_ARGUMENT,
                 absl::StrCat("upload truncated: got ", flight.bytes.size(), " of ",
                              header.total_bytes(), " bytes (orthophoto ", flight.ortho.size(),
                              " of ", header.ortho_bytes(), ")"));
  }
  flight.content_hash = sha.HexDigest();

  // Idempotency: the same bytes for the same site return the stored flight.
  auto existing = store_.FindFlightByHash(header.site_id(), flight.content_hash);
  if (!existing.ok()) return ToGrpc(existing.status());
  if (existing->has_value()) {
    *response->mutable_flight() = ToProto(**existing);
    response->set_duplicate(true);
    return grpc::Status::OK;
  }

  const CancelToken cancel = TokenFor(context);
  const std::int64_t site_id = header.site_id();
  auto done = queue_.Submit([&]() -> absl::Status {
    std::lock_guard site_lock(SiteMutex(site_id));
    // Re-read under the site lock: the site may have been deleted, or a concurrent upload of
    // the same bytes may have finished first.
    auto current = registry_.Get(site_id);
    if (!current) return absl::NotFoundError(absl::StrCat("site ", site_id, " was deleted"));
    auto again = store_.FindFlightByHash(site_id, flight.content_hash);
    if (!again.ok()) return again.status();
    if (again->has_value()) {
      *response->mutable_flight() = ToProto(**again);
      response->set_duplicate(true);
      return absl::OkStatus();
    }
    const auto t_process = std::chrono::steady_clock::now();
    auto data = processor_.Process(
        *current, flight, cancel,
        [&](int stage, double f, const std::string& m) { report(stage, 0.2 + 0.7 * f, m); });
    if (!data.ok()) return data.status();
    if (auto st = cancel.Check(); !st.ok()) return st;
    const auto t_store = std::chrono::steady_clock::now();
    report(v1::STAGE_STORING, 0.9, "storing");
    // The commit (tile compression, SQLite, fsync) runs on a second thread while this one
    // fuses the day into the site model. Nothing is published before the commit returned
    // OK: a failed commit takes the day out of the model again, and a crash loses only
    // memory (the restart rebuilds the model from the store).
    auto commit = std::async(std::launch::async, [&] { return store_.CommitFlight(*data); });
    auto pending = models_.PrepareFlight(*current, *data);
    const auto t_fused = std::chrono::steady_clock::now();
    auto rec = commit.get();
    const auto t_committed = std::chrono::steady_clock::now();
    if (!rec.ok()) {
      if (pending.ok()) models_.AbortFlight(*pending);
      return rec.status();
    }
    report(v1::STAGE_FUSING, 0.95, "fusing", rec->id);
    auto snap = pending.ok()
                    ? models_.FinishFlight(std::move(*pending), *current, store_, *rec)
                    : absl::StatusOr<std::shared_ptr<const SiteSnapshot>>(pending.status());
    const auto t_done = std::chrono::steady_clock::now();
    auto secs = [](auto a, auto b) { return std::chrono::duration<double>(b - a).count(); };
    spdlog::info(
        "upload {}: process {:.2f} s, store {:.2f} s in parallel with fuse + regions + "
        "sparse map {:.2f} s, snapshot {:.2f} s",
        upload_id, secs(t_process, t_store), secs(t_store, t_committed), secs(t_store, t_fused),
        secs(t_committed, t_done));
    if (!snap.ok()) {
      // The flight is durable; the snapshot is rebuilt at the next change or restart.
      spdlog::error("site {}: snapshot rebuild failed after flight {}: {}", site_id, rec->id,
                    snap.status().ToString());
      return snap.status();
    }
    registry_.Publish(*snap);
    *response->mutable_flight() = ToProto(*rec);
    return absl::OkStatus();
  });
  const absl::Status st = done.get();
  if (!st.ok()) {
    report(v1::STAGE_DONE, 1.0, absl::StrCat("failed: ", st.message()));
    spdlog::warn("upload {} to site {} failed: {}", upload_id, site_id, st.ToString());
    return ToGrpc(st);
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  response->set_processing_seconds(secs);
  report(v1::STAGE_DONE, 1.0, "done", response->flight().id());
  spdlog::info("upload {}: site {} flight {} ({} bytes, {} detections, {:.2f} s{})", upload_id,
               site_id, response->flight().id(), flight.bytes.size(),
               response->flight().num_detections(), secs,
               response->duplicate() ? ", duplicate" : "");
  return grpc::Status::OK;
}

grpc::Status FlightService::GetFlight(grpc::ServerContext* /*context*/,
                                      const v1::GetFlightRequest* request, v1::Flight* response) {
  auto rec = store_.GetFlight(request->flight_id());
  if (!rec.ok()) return ToGrpc(rec.status());
  *response = ToProto(*rec);
  return grpc::Status::OK;
}

grpc::Status FlightService::ListFlights(grpc::ServerContext* /*context*/,
                                        const v1::ListFlightsRequest* request,
                                        v1::ListFlightsResponse* response) {
  auto site = registry_.Get(request->site_id());
  if (!site) {
    return Error(grpc::StatusCode::NOT_FOUND, absl::StrCat("no site with id ", request->site_id()));
  }
  for (const auto& f : site->flights) *response->add_flights() = ToProto(f);
  return grpc::Status::OK;
}

grpc::Status FlightService::DeleteFlight(grpc::ServerContext* /*context*/,
                                         const v1::DeleteFlightRequest* request,
                                         v1::DeleteFlightResponse* /*response*/) {
  auto rec = store_.GetFlight(request->flight_id());
  if (!rec.ok()) return ToGrpc(rec.status());
  std::lock_guard site_lock(SiteMutex(rec->site_id));
  if (auto st = store_.DeleteFlight(rec->id); !st.ok()) return ToGrpc(st);
  if (auto current = registry_.Get(rec->site_id)) {
    auto snap = models_.FlightRemoved(*current, store_, rec->id);
    if (!snap.ok()) return ToGrpc(snap.status());
    registry_.Publish(*snap);
  }
  spdlog::info("deleted flight {} of site {}", rec->id, rec->site_id);
  return grpc::Status::OK;
}

grpc::Status FlightService::WatchUploads(grpc::ServerContext* context,
                                         const v1::WatchUploadsRequest* request,
                                         grpc::ServerWriter<v1::UploadProgress>* writer) {
  if (!registry_.Get(request->site_id())) {
    return Error(grpc::StatusCode::NOT_FOUND, absl::StrCat("no site with id ", request->site_id()));
  }
  std::uint64_t cursor = progress_.Latest();
  while (!context->IsCancelled()) {
    for (const auto& ev :
         progress_.WaitForEvents(request->site_id(), &cursor, std::chrono::milliseconds(200))) {
      v1::UploadProgress p;
      p.set_site_id(ev.site_id);
      p.set_upload_id(ev.upload_id);
      p.set_stage(static_cast<v1::Stage>(ev.stage));
      p.set_fraction(ev.fraction);
      p.set_message(ev.message);
      p.set_flight_id(ev.flight_id);
      if (!writer->Write(p)) return grpc::Status::OK;
    }
  }
  return grpc::Status::OK;
}

}  // namespace digmap::server
