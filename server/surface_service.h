// digmap.v1.SurfaceService: operators' labels of orthophoto surface classes, and training
// the site's colour+depth model from them.
#pragma once

#include "digmap/v1/surface.grpc.pb.h"
#include "server/access.h"
#include "server/call_context.h"
#include "server/memory_guard.h"
#include "server/site_state.h"

namespace digmap::server {

class SurfaceService final : public v1::SurfaceService::Service {
 public:
  SurfaceService(SiteState& sites, CallWatcher& calls,
                 const AccessControl& access = AccessControl::Off())
      : sites_(sites), access_(access), calls_(calls) {}

  grpc::Status LabelSurface(grpc::ServerContext* context, const v1::LabelSurfaceRequest* request,
                            v1::LabelSurfaceResponse* response) override;
  grpc::Status TrainSurfaceClassifier(grpc::ServerContext* context,
                                      const v1::TrainSurfaceClassifierRequest* request,
                                      v1::SurfaceModelInfo* response) override;
  grpc::Status GetSurfaceModelInfo(grpc::ServerContext* context,
                                   const v1::GetSurfaceModelInfoRequest* request,
                                   v1::SurfaceModelInfo* response) override;

  // Admission by memory for the expensive calls (server/memory_guard.h); none: no check.
  void set_memory_guard(const MemoryGuard* memory) { memory_ = memory; }

 private:
  SiteState& sites_;
  const AccessControl& access_;  // every handler asks it first (server/access.h)
  const MemoryGuard* memory_ = nullptr;
  CallWatcher& calls_;
};

}  // namespace digmap::server
