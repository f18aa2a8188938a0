// Everything digmapd runs on one store: the models, the processor, the ingest queue, the
// site state and the gRPC services on it. The daemon builds one; so do the tests that run
// the whole server in-process.
#pragma once

#include <grpcpp/impl/codegen/service_type.h>

#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "server/access.h"
#include "server/call_context.h"
#include "server/clock.h"
#include "server/config.h"
#include "server/detection_service.h"
#include "server/export_service.h"
#include "server/flight_service.h"
#include "server/ingest_queue.h"
#include "server/memory_guard.h"
#include "server/model_provider.h"
#include "server/operations_service.h"
#include "server/pipeline_processor.h"
#include "server/query_service.h"
#include "server/reloc_service.h"
#include "server/semantic_map_service.h"
#include "server/server_info_service.h"
#include "server/site_queries.h"
#include "server/site_service.h"
#include "server/site_state.h"
#include "server/store/store.h"
#include "server/surface_models.h"
#include "server/surface_service.h"

namespace digmap::server {

// In construction order (destroyed in reverse: the services first, the store last). Use:
// construct, LoadModels, Open, register All().
class Services {
 public:
  Services(const ServerConfig& config, std::unique_ptr<Store> store, Clock& clock);
  ~Services() { Stop(); }  // no ingest may outlive the state it writes
  Services(const Services&) = delete;
  Services& operator=(const Services&) = delete;

  // The default classifier and surface model from their files. Errors of the files,
  // prefixed with which model.
  [[nodiscard]] absl::Status LoadModels(const std::string& model_file,
                                        const std::string& surface_model_file);
  // Opens every site of the store (SiteState::Open) and builds the services on them.
  [[nodiscard]] absl::Status Open(const ServerConfig& config);
  // The gRPC services, for registration and per-service health.
  [[nodiscard]] std::vector<grpc::Service*> All();
  // Stops the ingest queue: running ingests finish, queued ones answer CANCELLED.
  void Stop() { queue.Stop(); }

  Clock& clock;
  std::unique_ptr<Store> store;
  ModelProvider model_provider;
  SurfaceModels surface_models;
  PipelineProcessor processor;
  IngestQueue queue;
  ProgressHub progress;
  CallWatcher calls;
  MemoryGuard memory;  // max_rss_mb
  std::unique_ptr<SiteState> state;
  // Auth on: the tokens and the method table (server/access.h); null: auth off.
  std::unique_ptr<AccessControl> access;
  ServerInfoService server_info;
  OperationsService operations;
  std::unique_ptr<SiteService> sites;
  std::unique_ptr<FlightService> flights;
  std::unique_ptr<DetectionService> detections;
  std::unique_ptr<SemanticMapService> semantic;
  std::unique_ptr<SiteQueries> site_queries;  // shared by queries and exports
  std::unique_ptr<QueryService> queries;
  std::unique_ptr<RelocalizationService> reloc;
  std::unique_ptr<SurfaceService> surface;
  std::unique_ptr<ExportService> exports;
};

}  // namespace digmap::server
