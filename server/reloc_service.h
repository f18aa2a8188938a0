// digmap.v1.RelocalizationService: the sparse node map of a site and relocalization sessions.
#pragma once

#include <atomic>
#include <memory>

#include "core/reloc/session_manager.h"
#include "digmap/v1/reloc.grpc.pb.h"
#include "server/access.h"
#include "server/site_state.h"

namespace digmap::server {

class RelocalizationService final : public v1::RelocalizationService::Service {
 public:
  RelocalizationService(SiteState& sites, std::unique_ptr<reloc::SessionManager> sessions,
                        const AccessControl& access = AccessControl::Off())
      : sites_(sites), access_(access), sessions_(std::move(sessions)) {}

  grpc::Status GetSparseMap(grpc::ServerContext* context, const v1::GetSparseMapRequest* request,
                            v1::SparseMap* response) override;
  grpc::Status ExportSparseMap(grpc::ServerContext* context, const v1::GetSparseMapRequest* request,
                               v1::ExportSparseMapResponse* response) override;
  grpc::Status ImportSparseMap(grpc::ServerContext* context,
                               const v1::ImportSparseMapRequest* request,
                               v1::SparseMap* response) override;
  grpc::Status StartRelocalization(grpc::ServerContext* context,
                                   const v1::StartRelocalizationRequest* request,
                                   v1::StartRelocalizationResponse* response) override;
  grpc::Status Observe(grpc::ServerContext* context, const v1::ObserveRequest* request,
                       v1::ObserveResponse* response) override;
  grpc::Status ObserveStream(
      grpc::ServerContext* context,
      grpc::ServerReaderWriter<v1::ObserveResponse, v1::ObserveRequest>* stream) override;
  grpc::Status EndRelocalization(grpc::ServerContext* context,
                                 const v1::EndRelocalizationRequest* request,
                                 v1::EndRelocalizationResponse* response) override;

 private:
  [[nodiscard]] absl::Status Step(const v1::ObserveRequest& request, v1::ObserveResponse* response);

  SiteState& sites_;
  const AccessControl& access_;  // every handler asks it first (server/access.h)
  std::unique_ptr<reloc::SessionManager> sessions_;
  std::atomic<std::uint64_t> next_session_{1};
};

}  // namespace digmap::server
