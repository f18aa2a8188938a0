// FlightService: receives the stream, hashes it, hands it to SiteState::AddFlight.
#include "server/flight_service.h"

#include <openssl/evp.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>

#include "absl/strings/str_cat.h"
#include "core/io/crs.h"
#include "core/sitemap/capture_time.h"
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

grpc::Status FlightService::UploadFlight(grpc::ServerContext* context,
                                         grpc::ServerReader<v1::UploadFlightRequest>* reader,
                                         v1::UploadFlightResponse* response) {
  const auto t0 = std::chrono::steady_clock::now();
  const CallWatcher::Watch call = calls_.Begin(context, limits_.idle_timeout);
  v1::UploadFlightRequest msg;
  const bool first = reader->Read(&msg);
  call.Active();
  // The header (first message) names the site: access is decided on it.
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  if (!first || !msg.has_header()) {
    return Error(grpc::StatusCode::INVALID_ARGUMENT, "the first message must carry the header");
  }
  const v1::UploadHeader header = msg.header();
  const std::int64_t site_id = header.site_id();
  if (auto site = sites_.Get(site_id); !site.ok()) return ToGrpc(site.status());
  // Before any byte is buffered (the call ends; the client's stream is not read on).
  if (auto st = Admit(memory_, "a new upload"); !st.ok()) return ToGrpc(st);
  auto format = FromProto(header.format());
  if (!format.ok()) return ToGrpc(format.status());
  if (header.capture_time().size() > 64) {
    return Error(grpc::StatusCode::INVALID_ARGUMENT, "capture_time is too long");
  }
  if (auto days = sitemap::CaptureTimeDays(header.capture_time()); !days.ok()) {
    return ToGrpc(days.status());
  }
  if (!header.crs().empty()) {
    if (auto st = io::ValidateInputCrs(header.crs()); !st.ok()) return ToGrpc(st);
  }
  if (header.total_bytes() <= 0 || header.ortho_bytes() < 0) {
    return Error(grpc::StatusCode::INVALID_ARGUMENT,
                 "total_bytes must be > 0 and ortho_bytes >= 0");
  }
  // Each size alone first: their sum must not overflow (INT64_MAX ortho_bytes did, passed
  // this check negative and made reserve() throw: UNKNOWN).
  if (header.total_bytes() > limits_.max_upload_bytes ||
      header.ortho_bytes() > limits_.max_upload_bytes - header.total_bytes()) {
    return Error(grpc::StatusCode::RESOURCE_EXHAUSTED,
                 absl::StrCat("upload of ", header.total_bytes(), " + ", header.ortho_bytes(),
                              " (orthophoto) bytes exceeds the limit of ",
                              limits_.max_upload_bytes));
  }
  const std::string upload_id = absl::StrCat("u", next_upload_.fetch_add(1));
  const UploadProgressFn report = [&](int stage, double fraction, const std::string& m,
                                      std::int64_t flight_id) {
    progress_.Publish({site_id, upload_id, stage, fraction, m, flight_id});
  };

  UploadedFlight flight;
  flight.format = *format;
  flight.capture_time = header.capture_time();
  flight.crs = header.crs();
  // What the header declares is reserved up to 64 MiB only: a header alone (no bytes yet)
  // must not hold max_upload_bytes of memory; beyond that the buffers grow as bytes arrive.
  constexpr std::int64_t kMaxReserve = std::int64_t{64} << 20;
  flight.bytes.reserve(static_cast<std::size_t>(std::min(header.total_bytes(), kMaxReserve)));
  flight.ortho.reserve(static_cast<std::size_t>(std::min(header.ortho_bytes(), kMaxReserve)));
  Sha256 sha;
  std::int64_t last_report = 0;
  while (reader->Read(&msg)) {
    call.Active();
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
             "receiving", 0);
    }
  }
  call.EndIdle();
  if (call.idle_expired()) {
    return Error(grpc::StatusCode::DEADLINE_EXCEEDED,
                 absl::StrCat("upload stalled: nothing received for ",
                              limits_.idle_timeout.count() / 1000.0, " s"));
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
  const std::size_t num_bytes = flight.bytes.size();

  auto added = sites_.AddFlight(site_id, std::move(flight), call.token(), report);
  if (!added.ok()) {
    report(v1::STAGE_DONE, 1.0, absl::StrCat("failed: ", added.status().message()), 0);
    spdlog::warn("upload {} to site {} failed: {}", upload_id, site_id, added.status().ToString());
    return ToGrpc(added.status());
  }
  *response->mutable_flight() = ToProto(added->flight);
  response->set_duplicate(added->duplicate);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!added->duplicate) response->set_processing_seconds(secs);
  report(v1::STAGE_DONE, 1.0, "done", added->flight.id);
  spdlog::info("upload {}: site {} flight {} ({} bytes, {} detections, {:.2f} s{})", upload_id,
               site_id, added->flight.id, num_bytes, added->flight.num_detections, secs,
               added->duplicate ? ", duplicate" : "");
  return grpc::Status::OK;
}

grpc::Status FlightService::GetFlight(grpc::ServerContext* context,
                                      const v1::GetFlightRequest* request, v1::Flight* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  auto rec = sites_.GetFlight(request->flight_id());
  if (!rec.ok()) return ToGrpc(rec.status());
  *response = ToProto(*rec);
  return grpc::Status::OK;
}

grpc::Status FlightService::ListFlights(grpc::ServerContext* context,
                                        const v1::ListFlightsRequest* request,
                                        v1::ListFlightsResponse* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  auto site = sites_.Get(request->site_id());
  if (!site.ok()) return ToGrpc(site.status());
  for (const auto& f : (*site)->flights) *response->add_flights() = ToProto(f);
  return grpc::Status::OK;
}

grpc::Status FlightService::DeleteFlight(grpc::ServerContext* context,
                                         const v1::DeleteFlightRequest* request,
                                         v1::DeleteFlightResponse* /*response*/) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  return ToGrpc(sites_.DeleteFlight(request->flight_id()));
}

grpc::Status FlightService::WatchUploads(grpc::ServerContext* context,
                                         const v1::WatchUploadsRequest* request,
                                         grpc::ServerWriter<v1::UploadProgress>* writer) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  if (auto site = sites_.Get(request->site_id()); !site.ok()) return ToGrpc(site.status());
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
