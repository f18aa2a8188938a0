// OperationsService: Store::Backup into a .part file, renamed once checked; retention.
#include "server/operations_service.h"

#include <algorithm>
#include <filesystem>
#include <system_error>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/time.h"
#include "server/status_util.h"
#include "server/sync.h"

namespace digmap::server {
namespace {

namespace fs = std::filesystem;

constexpr char kPrefix[] = "digmap-";
constexpr char kSuffix[] = ".db";

bool IsBackupName(const std::string& name) {
  return name.rfind(kPrefix, 0) == 0 && name.size() > sizeof(kSuffix) &&
         name.compare(name.size() - (sizeof(kSuffix) - 1), sizeof(kSuffix) - 1, kSuffix) == 0;
}

}  // namespace

absl::StatusOr<v1::BackupResponse> OperationsService::RunBackup() {
  if (data_dir_.empty()) {
    return absl::FailedPreconditionError("this server has no data dir to back up into");
  }
  TryMutexLock lock(&mu_);
  if (!lock.held()) return absl::UnavailableError("another backup is running; try again later");
  const fs::path dir = fs::path(data_dir_) / "backups";
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return absl::UnavailableError(absl::StrCat("cannot create the backups folder: ", ec.message()));
  // digmap-20261221T190501Z.db; a second one in the same second gets -2, -3, ...
  const std::string stamp =
      absl::FormatTime("%Y%m%dT%H%M%SZ", absl::FromChrono(clock_.Now()), absl::UTCTimeZone());
  std::string name = absl::StrCat(kPrefix, stamp, kSuffix);
  for (int n = 2; fs::exists(dir / name) || fs::exists(dir / (name + ".part")); ++n) {
    name = absl::StrCat(kPrefix, stamp, "-", n, kSuffix);
  }
  const fs::path part = dir / (name + ".part");
  auto info = store_.Backup(part.string());
  if (!info.ok()) {
    fs::remove(part, ec);
    return info.status();
  }
  fs::rename(part, dir / name, ec);
  if (ec) {
    fs::remove(part, ec);
    return absl::UnavailableError("cannot rename the checked copy");
  }
  // Retention: the newest keep_ copies. Names sort by time once the suffix is dropped
  // ("...Z" before "...Z-2": a prefix first).
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string n = entry.path().filename().string();
    if (entry.is_regular_file() && IsBackupName(n)) names.push_back(n);
  }
  auto stem = [](const std::string& n) { return n.substr(0, n.size() - (sizeof(kSuffix) - 1)); };
  std::sort(names.begin(), names.end(),
            [&](const std::string& a, const std::string& b) { return stem(a) < stem(b); });
  const std::size_t keep = static_cast<std::size_t>(keep_);
  for (std::size_t i = 0; i + keep < names.size(); ++i) fs::remove(dir / names[i], ec);
  v1::BackupResponse out;
  out.set_file_name(name);
  out.set_bytes(info->bytes);
  out.set_pages(info->pages);
  out.set_sites(info->sites);
  out.set_flights(info->flights);
  out.set_quick_check(info->quick_check);
  out.set_seconds(info->seconds);
  out.set_kept(static_cast<int>(std::min(names.size(), keep)));
  return out;
}

grpc::Status OperationsService::Backup(grpc::ServerContext* context,
                                       const v1::BackupRequest* /*request*/,
                                       v1::BackupResponse* response) {
  if (auto denied = access_->Check(context); !denied.ok()) return denied;
  auto done = RunBackup();
  if (!done.ok()) return ToGrpc(done.status());
  *response = *std::move(done);
  return grpc::Status::OK;
}

}  // namespace digmap::server
