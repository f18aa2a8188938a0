// SQLite implementation of Store: WAL, one writer connection, separate readers.
#pragma once

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "server/clock.h"
#include "server/store/store.h"

namespace digmap::server {

struct SqliteStoreOptions {
  int reader_connections = 4;  // concurrent read connections
  int busy_timeout_ms = 5000;
  Clock* clock = nullptr;      // created_unix of new records; null: RealClock()
};

// The schema version this build writes; older stores are migrated on open.
inline constexpr int kSchemaVersion = 7;

// Opens (creating if needed) the store at `path`, migrates it, and runs a quick integrity
// check. ":memory:" is a private in-memory store (one connection; for tests). FAILED_PRECONDITION for a store newer than this build, DATA_LOSS for a corrupt
// file, UNAVAILABLE when it cannot be opened.
//
// Debian 12's SQLite 3.40 has a WAL-reset bug when two connections write or checkpoint at
// once, so every write and checkpoint goes through the single writer connection.
[[nodiscard]] absl::StatusOr<std::unique_ptr<Store>> OpenSqliteStore(
    const std::string& path, const SqliteStoreOptions& options = {});

}  // namespace digmap::server
