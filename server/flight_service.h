// digmap.v1.FlightService: streamed uploads (idempotent by content hash), flight records,
// deletion, and upload progress.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>

#include "digmap/v1/flight.grpc.pb.h"
#include "server/flight_processor.h"
#include "server/ingest_queue.h"
#include "server/site_models.h"
#include "server/site_registry.h"
#include "server/store/store.h"

namespace digmap::server {

struct FlightLimits {
  std::int64_t max_upload_bytes = std::int64_t{2} << 30;
};

class FlightService final : public v1::FlightService::Service {
 public:
  FlightService(Store& store, SiteRegistry& registry, SiteModels& models,
                FlightProcessor& processor, IngestQueue& queue, ProgressHub& progress,
                FlightLimits limits);

  // Serializes changes per site so snapshots are rebuilt in commit order. Other services
  // that change a site's derived state take it too.
  std::mutex& SiteMutex(std::int64_t site_id);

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

 private:
  Store& store_;
  SiteRegistry& registry_;
  SiteModels& models_;
  FlightProcessor& processor_;
  IngestQueue& queue_;
  ProgressHub& progress_;
  FlightLimits limits_;
  std::mutex site_mus_mu_;
  std::map<std::int64_t, std::unique_ptr<std::mutex>> site_mus_;
  std::atomic<std::uint64_t> next_upload_{1};
};

}  // namespace digmap::server
