// digmap.v1.FlightService: streamed uploads (idempotent by content hash), flight records,
// deletion, and upload progress. Transport only: receiving and hashing the stream; the
// add-flight transaction is SiteState::AddFlight.
#pragma once

#include <chrono>

#include <atomic>
#include <cstdint>

#include "digmap/v1/flight.grpc.pb.h"
#include "server/access.h"
#include "server/call_context.h"
#include "server/ingest_queue.h"
#include "server/memory_guard.h"
#include "server/site_state.h"

namespace digmap::server {

struct FlightLimits {
  std::int64_t max_upload_bytes = std::int64_t{2} << 30;
  // An upload whose client sends nothing for this long is cancelled (its buffers freed).
  std::chrono::milliseconds idle_timeout = std::chrono::seconds(60);
};

class FlightService final : public v1::FlightService::Service {
 public:
  FlightService(SiteState& sites, ProgressHub& progress, CallWatcher& calls, FlightLimits limits,
                const AccessControl& access = AccessControl::Off())
      : sites_(sites), access_(access), progress_(progress), calls_(calls), limits_(limits) {}

  grpc::Status UploadFlight(grpc::ServerContext* context,
                            grpc::ServerReader<v1::UploadFlightRequest>* reader,
                            v1::UploadFlightResponse* response) override;
  grpc::Status GetFlight(grpc::ServerContext* context, const v1::GetFlightRequest* request,
                         v1::Flight* response) override;
  grpc::Status ListFlights(grpc::ServerContext* context, const v1::ListFlightsRequest* request,
                           v1::ListFlightsResponse* response) override;
  grpc::Status DeleteFlight(grpc::ServerContext* context, const v1::DeleteFlightRequest* request,
                            v1::DeleteFlightResponse* response) override;
  grpc::Status WatchUploads(grpc::ServerContext* context, const v1::WatchUploadsRequest* request,
                            grpc::ServerWriter<v1::UploadProgress>* writer) override;

  // Admission by memory for the expensive calls (server/memory_guard.h); none: no check.
  void set_memory_guard(const MemoryGuard* memory) { memory_ = memory; }

 private:
  SiteState& sites_;
  const AccessControl& access_;  // every handler asks it first (server/access.h)
  const MemoryGuard* memory_ = nullptr;
  ProgressHub& progress_;
  CallWatcher& calls_;
  FlightLimits limits_;
  std::atomic<std::uint64_t> next_upload_{1};
};

}  // namespace digmap::server
