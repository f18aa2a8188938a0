// digmap.v1.ExportService: a site's rasters, vector layers and nav2 maps as files (GeoTIFF /
// COG, GeoPackage / GeoJSON, YAML + PGM) encoded by core/export and streamed in chunks.
#pragma once

#include "digmap/v1/export.grpc.pb.h"
#include "server/access.h"
#include "server/call_context.h"
#include "server/memory_guard.h"
#include "server/site_queries.h"
#include "server/site_state.h"

namespace digmap::server {

// Largest export: window cells x bands [values] (256 MiB of Float32). A bigger one answers
// RESOURCE_EXHAUSTED and asks for a window or one class at a time.
inline constexpr std::int64_t kMaxExportValues = std::int64_t{1} << 26;
// Bytes of data per ExportChunk.
inline constexpr std::size_t kExportChunkBytes = std::size_t{1} << 20;

class ExportService final : public v1::ExportService::Service {
 public:
  ExportService(const SiteState& sites, SiteQueries& queries, CallWatcher& calls,
                const AccessControl& access = AccessControl::Off())
      : sites_(sites), queries_(queries), calls_(calls), access_(access) {}

  grpc::Status Export(grpc::ServerContext* context, const v1::ExportRequest* request,
                      grpc::ServerWriter<v1::ExportChunk>* writer) override;

  // Admission by memory for the expensive calls (server/memory_guard.h); none: no check.
  void set_memory_guard(const MemoryGuard* memory) { memory_ = memory; }

 private:
  const SiteState& sites_;
  SiteQueries& queries_;
  CallWatcher& calls_;
  const AccessControl& access_;  // every handler asks it first (server/access.h)
  const MemoryGuard* memory_ = nullptr;
};

}  // namespace digmap::server
