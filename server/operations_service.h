// digmap.v1.OperationsService: online backups of the store into <data_dir>/backups/.
#pragma once

#include <string>

#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "digmap/v1/operations.grpc.pb.h"
#include "server/access.h"
#include "server/clock.h"
#include "server/store/store.h"

namespace digmap::server {

class OperationsService final : public v1::OperationsService::Service {
 public:
  // `data_dir` empty: no backups (FAILED_PRECONDITION). `keep`: copies kept, >= 1.
  OperationsService(Store& store, std::string data_dir, int keep, const Clock& clock)
      : store_(store), data_dir_(std::move(data_dir)), keep_(keep), clock_(clock) {}

  // Auth: the daemon's access control once Services knows it (default: off).
  void set_access(const AccessControl& access) { access_ = &access; }

  grpc::Status Backup(grpc::ServerContext* context, const v1::BackupRequest* request,
                      v1::BackupResponse* response) override;

  // The backup itself, for the RPC and tests: the copy's name and what Store::Backup found.
  [[nodiscard]] absl::StatusOr<v1::BackupResponse> RunBackup();

 private:
  Store& store_;
  const std::string data_dir_;
  const int keep_;
  const Clock& clock_;
  const AccessControl* access_ = &AccessControl::Off();
  absl::Mutex mu_;  // one backup at a time
};

}  // namespace digmap::server
