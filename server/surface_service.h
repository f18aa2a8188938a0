// digmap.v1.SurfaceService: operators' labels of orthophoto surface classes, and training
// the site's colour+depth model from them.
#pragma once

#include <cstdint>
#include <functional>
#include <mutex>

#include "digmap/v1/surface.grpc.pb.h"
#include "server/site_models.h"
#include "server/site_registry.h"
#include "server/store/store.h"
#include "server/surface_models.h"

namespace digmap::server {

class SurfaceService final : public v1::SurfaceService::Service {
 public:
  // `site_mutex` serializes snapshot changes with the ingest path.
  SurfaceService(Store& store, SiteRegistry& registry, SiteModels& models,
                 SurfaceModels& surface_models, std::function<std::mutex&(std::int64_t)> site_mutex)
      : store_(store),
        registry_(registry),
        models_(models),
        surface_models_(surface_models),
        site_mutex_(std::move(site_mutex)) {}

  grpc::Status LabelSurface(grpc::ServerContext* context, const v1::LabelSurfaceRequest* request,
                            v1::LabelSurfaceResponse* response) override;
  grpc::Status TrainSurfaceClassifier(grpc::ServerContext* context,
                                      const v1::TrainSurfaceClassifierRequest* request,
                                      v1::SurfaceModelInfo* response) override;
  grpc::Status GetSurfaceModelInfo(grpc::ServerContext* context,
                                   const v1::GetSurfaceModelInfoRequest* request,
                                   v1::SurfaceModelInfo* response) override;

 private:
  Store& store_;
  SiteRegistry& registry_;
  SiteModels& models_;
  SurfaceModels& surface_models_;
  std::function<std::mutex&(std::int64_t)> site_mutex_;
  std::mutex train_mu_;  // one training at a time
};

}  // namespace digmap::server
