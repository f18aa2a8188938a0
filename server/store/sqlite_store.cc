// SQLite store: schema, migrations, and the Store operations.
#include "server/store/sqlite_store.h"

#include <sqlite3.h>
#include <sys/resource.h>
#include <sys/statvfs.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <filesystem>
#include <cstring>
#include <thread>

#include "absl/base/thread_annotations.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/synchronization/mutex.h"
#include "core/common/status_macros.h"
#include "server/store/tile_codec.h"
#include "server/sync.h"

namespace digmap::server {
namespace {

// Migration i brings the schema from version i to i + 1.
constexpr const char* kMigrations[] = {
    R"sql(
CREATE TABLE sites(
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL UNIQUE,
  crs TEXT NOT NULL,
  origin_x REAL NOT NULL, origin_y REAL NOT NULL, cell_size REAL NOT NULL,
  rows INTEGER NOT NULL, cols INTEGER NOT NULL,
  entrance_x REAL NOT NULL, entrance_y REAL NOT NULL, entrance_yaw REAL NOT NULL,
  created_unix INTEGER NOT NULL);
CREATE TABLE vehicles(
  site_id INTEGER NOT NULL REFERENCES sites(id) ON DELETE CASCADE,
  name TEXT NOT NULL, object_class INTEGER NOT NULL,
  length_m REAL NOT NULL, width_m REAL NOT NULL, margin_m REAL NOT NULL,
  max_slope_deg REAL NOT NULL,
  PRIMARY KEY(site_id, name));
CREATE TABLE flights(
  id INTEGER PRIMARY KEY,
  site_id INTEGER NOT NULL REFERENCES sites(id) ON DELETE CASCADE,
  capture_time TEXT NOT NULL, content_hash TEXT NOT NULL, format TEXT NOT NULL,
  state INTEGER NOT NULL, num_detections INTEGER NOT NULL, created_unix INTEGER NOT NULL,
  error TEXT NOT NULL DEFAULT '',
  UNIQUE(site_id, content_hash));
CREATE TABLE tiles(
  flight_id INTEGER NOT NULL REFERENCES flights(id) ON DELETE CASCADE,
  layer TEXT NOT NULL, tile_row INTEGER NOT NULL, tile_col INTEGER NOT NULL,
  data BLOB NOT NULL,
  PRIMARY KEY(flight_id, layer, tile_row, tile_col)) WITHOUT ROWID;
CREATE TABLE detections(
  flight_id INTEGER NOT NULL REFERENCES flights(id) ON DELETE CASCADE,
  id INTEGER NOT NULL, object_class INTEGER NOT NULL, confidence REAL NOT NULL,
  probabilities BLOB NOT NULL, cells BLOB NOT NULL,
  box_x REAL NOT NULL, box_y REAL NOT NULL, box_length REAL NOT NULL, box_width REAL NOT NULL,
  box_yaw REAL NOT NULL, max_height REAL NOT NULL,
  PRIMARY KEY(flight_id, id)) WITHOUT ROWID;
CREATE TABLE labels(
  flight_id INTEGER NOT NULL, detection_id INTEGER NOT NULL, object_class INTEGER NOT NULL,
  PRIMARY KEY(flight_id, detection_id),
  FOREIGN KEY(flight_id, detection_id) REFERENCES detections(flight_id, id) ON DELETE CASCADE);
CREATE TABLE models(
  id INTEGER PRIMARY KEY, site_id INTEGER NOT NULL, description TEXT NOT NULL,
  bytes BLOB NOT NULL, created_unix INTEGER NOT NULL);
CREATE INDEX flights_by_site ON flights(site_id, capture_time, id);
)sql",
    // 2: imported sparse node maps.
    R"sql(
CREATE TABLE sparse_maps(
  site_id INTEGER PRIMARY KEY REFERENCES sites(id) ON DELETE CASCADE,
  map_text TEXT NOT NULL, created_unix INTEGER NOT NULL);
)sql",
    // 3: uploaded orthophotos, operator surface labels (tiles of a class layer), and the
    // sites' surface models.
    R"sql(
CREATE TABLE orthophotos(
  flight_id INTEGER PRIMARY KEY REFERENCES flights(id) ON DELETE CASCADE,
  bytes BLOB NOT NULL);
CREATE TABLE surface_label_tiles(
  flight_id INTEGER NOT NULL REFERENCES flights(id) ON DELETE CASCADE,
  tile_row INTEGER NOT NULL, tile_col INTEGER NOT NULL, data BLOB NOT NULL,
  PRIMARY KEY(flight_id, tile_row, tile_col)) WITHOUT ROWID;
CREATE TABLE surface_models(
  id INTEGER PRIMARY KEY,
  site_id INTEGER NOT NULL REFERENCES sites(id) ON DELETE CASCADE,
  description TEXT NOT NULL, bytes BLOB NOT NULL, created_unix INTEGER NOT NULL);
)sql",
    // 4: ids are never reused (AUTOINCREMENT): a client holding the id of a deleted site,
    // flight or model never addresses a new one. SQLite adds AUTOINCREMENT only by
    // rebuilding the table (foreign keys are off while migrations run; the rows, their ids
    // and the references to them are kept).
    R"sql(
CREATE TABLE sites_v4(
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  name TEXT NOT NULL UNIQUE,
  crs TEXT NOT NULL,
  origin_x REAL NOT NULL, origin_y REAL NOT NULL, cell_size REAL NOT NULL,
  rows INTEGER NOT NULL, cols INTEGER NOT NULL,
  entrance_x REAL NOT NULL, entrance_y REAL NOT NULL, entrance_yaw REAL NOT NULL,
  created_unix INTEGER NOT NULL);
INSERT INTO sites_v4 SELECT id, name, crs, origin_x, origin_y, cell_size, rows, cols,
  entrance_x, entrance_y, entrance_yaw, created_unix FROM sites;
DROP TABLE sites;
ALTER TABLE sites_v4 RENAME TO sites;
CREATE TABLE flights_v4(
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  site_id INTEGER NOT NULL REFERENCES sites(id) ON DELETE CASCADE,
  capture_time TEXT NOT NULL, content_hash TEXT NOT NULL, format TEXT NOT NULL,
  state INTEGER NOT NULL, num_detections INTEGER NOT NULL, created_unix INTEGER NOT NULL,
  error TEXT NOT NULL DEFAULT '',
  UNIQUE(site_id, content_hash));
INSERT INTO flights_v4 SELECT id, site_id, capture_time, content_hash, format, state,
  num_detections, created_unix, error FROM flights;
DROP TABLE flights;
ALTER TABLE flights_v4 RENAME TO flights;
CREATE INDEX flights_by_site ON flights(site_id, capture_time, id);
CREATE TABLE models_v4(
  id INTEGER PRIMARY KEY AUTOINCREMENT, site_id INTEGER NOT NULL, description TEXT NOT NULL,
  bytes BLOB NOT NULL, created_unix INTEGER NOT NULL);
INSERT INTO models_v4 SELECT id, site_id, description, bytes, created_unix FROM models;
DROP TABLE models;
ALTER TABLE models_v4 RENAME TO models;
CREATE TABLE surface_models_v4(
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  site_id INTEGER NOT NULL REFERENCES sites(id) ON DELETE CASCADE,
  description TEXT NOT NULL, bytes BLOB NOT NULL, created_unix INTEGER NOT NULL);
INSERT INTO surface_models_v4 SELECT id, site_id, description, bytes, created_unix
  FROM surface_models;
DROP TABLE surface_models;
ALTER TABLE surface_models_v4 RENAME TO surface_models;
)sql",
    // 5: API tokens (server/access.h), by the SHA-256 of the token only. site_ids is the
    // comma-separated list of the sites a scoped token may touch (no foreign key: a deleted
    // site's id is never reused, so a stale entry grants nothing).
    R"sql(
CREATE TABLE tokens(
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  name TEXT NOT NULL, role TEXT NOT NULL, site_ids TEXT NOT NULL,
  hash TEXT NOT NULL UNIQUE, created_unix INTEGER NOT NULL,
  revoked_unix INTEGER NOT NULL DEFAULT 0);
)sql",
    // 6: model versions per site: the evaluation each was trained with, the model an
    // operator activated (roll back, import), and the re-classification still owed to the
    // stored detections after an activation (0: none), which a restart resumes.
    R"sql(
ALTER TABLE models ADD COLUMN evaluation TEXT NOT NULL DEFAULT '';
CREATE TABLE site_models(
  site_id INTEGER PRIMARY KEY REFERENCES sites(id) ON DELETE CASCADE,
  active_model_id INTEGER NOT NULL,
  reclassify_to_model INTEGER NOT NULL DEFAULT 0);
)sql",
    // 7: operator area labels (a class for a polygon of a flight: missed, merged or split
    // objects), independent of detection ids; vertices as float64 x, y pairs.
    R"sql(
CREATE TABLE area_labels(
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  flight_id INTEGER NOT NULL REFERENCES flights(id) ON DELETE CASCADE,
  object_class INTEGER NOT NULL, vertices BLOB NOT NULL, created_unix INTEGER NOT NULL);
CREATE INDEX area_labels_by_flight ON area_labels(flight_id, id);
)sql",
};
static_assert(std::size(kMigrations) == kSchemaVersion);

struct DbCloser {
  void operator()(sqlite3* db) const { sqlite3_close_v2(db); }
};
using DbPtr = std::unique_ptr<sqlite3, DbCloser>;

// Why a failed write of `db` had no room, or "" when it had: the file system's free space
// (under 1 MiB), or the process's file size limit (RLIMIT_FSIZE) reached by the database or
// its write-ahead log. SQLite reports EFBIG and often ENOSPC as a plain I/O error and does
// not keep the errno, so the state is looked at after the fact.
std::string NoSpaceReason(sqlite3* db) {
  const char* file = db ? sqlite3_db_filename(db, "main") : nullptr;
  if (file == nullptr || *file == '\0') return "";  // in memory
  const std::filesystem::path path(file);
  struct statvfs fs {};
  if (statvfs(path.parent_path().c_str(), &fs) == 0 &&
      static_cast<std::uint64_t>(fs.f_bavail) * fs.f_frsize < (1u << 20)) {
    return absl::StrCat("the file system of the data dir has ",
                        static_cast<std::uint64_t>(fs.f_bavail) * fs.f_frsize, " bytes free");
  }
  rlimit limit{};
  if (getrlimit(RLIMIT_FSIZE, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY) {
    for (const std::string& name : {path.string() + "-wal", path.string()}) {
      std::error_code ec;
      const std::uintmax_t size = std::filesystem::file_size(name, ec);
      if (!ec && size + (1u << 20) >= limit.rlim_cur) {
        return absl::StrCat(std::filesystem::path(name).filename().string(), " (", size,
                            " bytes) is at the file size limit (RLIMIT_FSIZE ", limit.rlim_cur,
                            " bytes)");
      }
    }
  }
  return "";
}

absl::Status SqlError(sqlite3* db, int rc, const std::string& what) {
  const std::string msg = absl::StrCat(what, ": ", db ? sqlite3_errmsg(db) : sqlite3_errstr(rc));
  // No room for the write: the disk (ENOSPC), a quota (EDQUOT) or the file size limit (EFBIG).
  // Nothing of the transaction is kept.
  const int sys = db ? sqlite3_system_errno(db) : 0;
  const bool io = (rc & 0xff) == SQLITE_IOERR;
  const std::string no_space =
      (rc & 0xff) == SQLITE_FULL || (io && (sys == ENOSPC || sys == EFBIG || sys == EDQUOT))
          ? (sys == 0 ? "database or disk is full" : std::strerror(sys))
      : io ? NoSpaceReason(db)
           : "";
  if (!no_space.empty()) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "no disk space for the store: ", no_space,
        "; free space in the data dir or raise the limit; nothing of this write was stored (",
        msg, ")"));
  }
  // A row that refers to a deleted or never created one (site, flight, detection).
  if (rc == SQLITE_CONSTRAINT_FOREIGNKEY) return absl::NotFoundError(msg);
  switch (rc & 0xff) {
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      return absl::DataLossError(msg);
    case SQLITE_CONSTRAINT:
      return absl::AlreadyExistsError(msg);
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
    case SQLITE_CANTOPEN:
      return absl::UnavailableError(msg);
    case SQLITE_IOERR:
      return absl::UnavailableError(absl::StrCat(msg, " (", sys == 0 ? "no errno" : std::strerror(sys),
                                                 "; SQLite code ", rc, ")"));
    default:
      return absl::InternalError(msg);
  }
}

// A prepared statement with typed binds and column reads.
class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql) : db_(db) {
    rc_ = sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr);
  }
  ~Stmt() { sqlite3_finalize(stmt_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  [[nodiscard]] absl::Status status(const char* what) const {
    return rc_ == SQLITE_OK ? absl::OkStatus() : SqlError(db_, rc_, what);
  }
  Stmt& Bind(int i, std::int64_t v) { return Track(sqlite3_bind_int64(stmt_, i, v)); }
  Stmt& Bind(int i, int v) { return Track(sqlite3_bind_int64(stmt_, i, v)); }
  Stmt& Bind(int i, double v) { return Track(sqlite3_bind_double(stmt_, i, v)); }
  Stmt& Bind(int i, const std::string& v) {
    return Track(sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
  }
  Stmt& BindBlob(int i, const void* data, std::size_t n) {
    return Track(sqlite3_bind_blob64(stmt_, i, n ? data : "", n, SQLITE_TRANSIENT));
  }
  // SQLITE_ROW -> true, SQLITE_DONE -> false; errors in `status`.
  [[nodiscard]] bool Step(absl::Status& status) {
    if (rc_ != SQLITE_OK) {
      status = SqlError(db_, rc_, "bind/prepare");
      return false;
    }
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc != SQLITE_DONE) status = SqlError(db_, rc, "step");
    return false;
  }
  // Runs to completion; for statements without rows.
  [[nodiscard]] absl::Status Run() {
    absl::Status st;
    while (Step(st)) {
    }
    return st;
  }
  void Reset() {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
  }
  [[nodiscard]] std::int64_t Int(int c) const { return sqlite3_column_int64(stmt_, c); }
  [[nodiscard]] double Real(int c) const { return sqlite3_column_double(stmt_, c); }
  [[nodiscard]] std::string Text(int c) const {
    const auto* p = sqlite3_column_text(stmt_, c);
    return p ? std::string(reinterpret_cast<const char*>(p), sqlite3_column_bytes(stmt_, c)) : "";
  }
  [[nodiscard]] std::vector<std::uint8_t> Blob(int c) const {
    const auto* p = static_cast<const std::uint8_t*>(sqlite3_column_blob(stmt_, c));
    return p ? std::vector<std::uint8_t>(p, p + sqlite3_column_bytes(stmt_, c))
             : std::vector<std::uint8_t>{};
  }

 private:
  Stmt& Track(int rc) {
    if (rc != SQLITE_OK && rc_ == SQLITE_OK) rc_ = rc;
    return *this;
  }
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
  int rc_ = SQLITE_OK;
};

absl::Status Exec(sqlite3* db, const char* sql) {
  char* err = nullptr;
  const int rc = sqlite3_exec(db, sql, nullptr, nullptr, &err);
  if (rc == SQLITE_OK) return absl::OkStatus();
  const std::string msg = err ? err : sqlite3_errstr(rc);
  sqlite3_free(err);
  return SqlError(db, rc, msg);  // db: for the errno of a failed write (disk full)
}

// Rolls back unless committed.
class Transaction {
 public:
  explicit Transaction(sqlite3* db) : db_(db) { begin_ = Exec(db_, "BEGIN IMMEDIATE"); }
  ~Transaction() {
    if (begin_.ok() && !done_) (void)Exec(db_, "ROLLBACK");
  }
  [[nodiscard]] const absl::Status& begin_status() const { return begin_; }
  [[nodiscard]] absl::Status Commit() {
    done_ = true;
    auto st = Exec(db_, "COMMIT");
    if (!st.ok()) (void)Exec(db_, "ROLLBACK");
    return st;
  }

 private:
  sqlite3* db_;
  absl::Status begin_;
  bool done_ = false;
};

absl::StatusOr<DbPtr> OpenConnection(const std::string& path, bool writer, int busy_timeout_ms) {
  sqlite3* raw = nullptr;
  const int flags = writer ? (SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX)
                           : (SQLITE_OPEN_READONLY | SQLITE_OPEN_NOMUTEX);
  const int rc = sqlite3_open_v2(path.c_str(), &raw, flags, nullptr);
  DbPtr db(raw);
  if (rc != SQLITE_OK) return SqlError(raw, rc, absl::StrCat("cannot open store '", path, "'"));
  sqlite3_busy_timeout(db.get(), busy_timeout_ms);
  sqlite3_extended_result_codes(db.get(), 1);
  DIGMAP_RETURN_IF_ERROR(Exec(db.get(), "PRAGMA foreign_keys = ON"));
  if (writer) {
    DIGMAP_RETURN_IF_ERROR(Exec(db.get(), "PRAGMA journal_mode = WAL"));
    DIGMAP_RETURN_IF_ERROR(Exec(db.get(), "PRAGMA synchronous = FULL"));
  }
  return db;
}

SiteRecord ReadSite(const Stmt& s) {
  SiteRecord r;
  r.id = s.Int(0);
  r.name = s.Text(1);
  r.grid.crs = s.Text(2);
  r.grid.origin_x = s.Real(3);
  r.grid.origin_y = s.Real(4);
  r.grid.cell_size = s.Real(5);
  r.grid.rows = static_cast<int>(s.Int(6));
  r.grid.cols = static_cast<int>(s.Int(7));
  r.entrance = {s.Real(8), s.Real(9)};
  r.entrance_yaw = s.Real(10);
  r.created_unix = s.Int(11);
  return r;
}
constexpr const char* kSiteColumns =
    "id, name, crs, origin_x, origin_y, cell_size, rows, cols, entrance_x, entrance_y, "
    "entrance_yaw, created_unix";

absl::StatusOr<FlightRecord> ReadFlight(const Stmt& s) {
  FlightRecord f;
  f.id = s.Int(0);
  f.site_id = s.Int(1);
  f.capture_time = s.Text(2);
  f.content_hash = s.Text(3);
  const std::string format = s.Text(4);
  const std::optional<InputFormat> parsed = InputFormatFromName(format);
  if (!parsed) {
    return absl::DataLossError(
        absl::StrCat("flight ", f.id, ": stored format '", format, "' is not a known format"));
  }
  f.format = *parsed;
  f.state = static_cast<FlightState>(s.Int(5));
  f.num_detections = s.Int(6);
  f.created_unix = s.Int(7);
  f.error = s.Text(8);
  return f;
}
constexpr const char* kFlightColumns =
    "id, site_id, capture_time, content_hash, format, state, num_detections, created_unix, error";

class SqliteStore final : public Store {
 public:
  SqliteStore(std::string path, DbPtr writer, std::vector<DbPtr> readers, Clock& clock,
              std::int64_t next_flight_id)
      : path_(std::move(path)),
        clock_(clock),
        writer_(std::move(writer)),
        next_flight_id_(next_flight_id),
        readers_(std::move(readers)) {
    reader_mus_ = std::make_unique<absl::Mutex[]>(readers_.size());
    if (!readers_.empty()) {
      // WAL checkpoints run on a background thread instead of inside the commit that
      // crosses the threshold: a flight's commit would otherwise copy its ~40 MB from the
      // WAL into the database file and fsync it before returning. Durability does not
      // depend on it (synchronous=FULL syncs the WAL at each commit). The checkpoint still
      // runs on the writer connection, under the write lock.
      sqlite3_wal_hook(writer_.get(), &SqliteStore::WalHook, this);
      checkpointer_ = std::thread([this] { CheckpointLoop(); });
    }
  }
  ~SqliteStore() override {
    {
      MutexLock lock(&checkpoint_mu_);
      stopping_ = true;
    }
    if (checkpointer_.joinable()) checkpointer_.join();
  }
  SqliteStore(const SqliteStore&) = delete;
  SqliteStore& operator=(const SqliteStore&) = delete;

  absl::StatusOr<SiteRecord> CreateSite(SiteRecord site) override {
    DIGMAP_RETURN_IF_ERROR(site.grid.Validate());
    if (site.name.empty()) return absl::InvalidArgumentError("site name is empty");
    MutexLock lock(&write_mu_);
    Transaction tx(writer_.get());
    DIGMAP_RETURN_IF_ERROR(tx.begin_status());
    site.created_unix = clock_.NowUnix();
    {
      Stmt s(writer_.get(),
             "INSERT INTO sites(name, crs, origin_x, origin_y, cell_size, rows, cols, entrance_x, "
             "entrance_y, entrance_yaw, created_unix) VALUES(?,?,?,?,?,?,?,?,?,?,?)");
      s.Bind(1, site.name).Bind(2, site.grid.crs).Bind(3, site.grid.origin_x);
      s.Bind(4, site.grid.origin_y).Bind(5, site.grid.cell_size).Bind(6, site.grid.rows);
      s.Bind(7, site.grid.cols).Bind(8, site.entrance.x).Bind(9, site.entrance.y);
      s.Bind(10, site.entrance_yaw).Bind(11, site.created_unix);
      auto st = s.Run();
      if (absl::IsAlreadyExists(st)) {
        return absl::AlreadyExistsError(absl::StrCat("a site named '", site.name, "' exists"));
      }
      DIGMAP_RETURN_IF_ERROR(st);
    }
    site.id = sqlite3_last_insert_rowid(writer_.get());
    Stmt v(writer_.get(),
           "INSERT INTO vehicles(site_id, name, object_class, length_m, width_m, margin_m, "
           "max_slope_deg) VALUES(?,?,?,?,?,?,?)");
    for (const auto& p : site.vehicles) {
      v.Reset();
      v.Bind(1, site.id).Bind(2, p.name).Bind(3, ToIndex(p.object_class)).Bind(4, p.length_m);
      v.Bind(5, p.width_m).Bind(6, p.margin_m).Bind(7, p.max_slope_deg);
      auto st = v.Run();
      if (absl::IsAlreadyExists(st)) {
        return absl::InvalidArgumentError(absl::StrCat("vehicle profile '", p.name, "' twice"));
      }
      DIGMAP_RETURN_IF_ERROR(st);
    }
    DIGMAP_RETURN_IF_ERROR(tx.Commit());
    return site;
  }

  absl::StatusOr<SiteRecord> GetSite(std::int64_t site_id) override {
    return WithReader([&](sqlite3* db) -> absl::StatusOr<SiteRecord> {
      Stmt s(db, absl::StrCat("SELECT ", kSiteColumns, " FROM sites WHERE id = ?").c_str());
      s.Bind(1, site_id);
      absl::Status st;
      if (!s.Step(st)) {
        DIGMAP_RETURN_IF_ERROR(st);
        return absl::NotFoundError(absl::StrCat("no site with id ", site_id));
      }
      SiteRecord r = ReadSite(s);
      DIGMAP_RETURN_IF_ERROR(LoadVehicles(db, r));
      return r;
    });
  }

  absl::StatusOr<std::vector<SiteRecord>> ListSites() override {
    return WithReader([&](sqlite3* db) -> absl::StatusOr<std::vector<SiteRecord>> {
      Stmt s(db, absl::StrCat("SELECT ", kSiteColumns, " FROM sites ORDER BY id").c_str());
      std::vector<SiteRecord> out;
      absl::Status st;
      while (s.Step(st)) out.push_back(ReadSite(s));
      DIGMAP_RETURN_IF_ERROR(st);
      for (auto& r : out) DIGMAP_RETURN_IF_ERROR(LoadVehicles(db, r));
      return out;
    });
  }

  absl::Status DeleteSite(std::int64_t site_id) override {
    MutexLock lock(&write_mu_);
    Transaction tx(writer_.get());
    DIGMAP_RETURN_IF_ERROR(tx.begin_status());
    {
      Stmt m(writer_.get(), "DELETE FROM models WHERE site_id = ?");
      m.Bind(1, site_id);
      DIGMAP_RETURN_IF_ERROR(m.Run());
    }
    Stmt s(writer_.get(), "DELETE FROM sites WHERE id = ?");
    s.Bind(1, site_id);
    DIGMAP_RETURN_IF_ERROR(s.Run());
    if (sqlite3_changes(writer_.get()) == 0) {
      return absl::NotFoundError(absl::StrCat("no site with id ", site_id));
    }
    return tx.Commit();
  }

  absl::StatusOr<std::optional<FlightRecord>> FindFlightByHash(
      std::int64_t site_id, const std::string& content_hash) override {
    return WithReader([&](sqlite3* db) -> absl::StatusOr<std::optional<FlightRecord>> {
      Stmt s(db, absl::StrCat("SELECT ", kFlightColumns,
                              " FROM flights WHERE site_id = ? AND content_hash = ?")
                     .c_str());
      s.Bind(1, site_id).Bind(2, content_hash);
      absl::Status st;
      if (s.Step(st)) {
        DIGMAP_ASSIGN_OR_RETURN(FlightRecord f, ReadFlight(s));
        return std::optional<FlightRecord>(std::move(f));
      }
      DIGMAP_RETURN_IF_ERROR(st);
      return std::optional<FlightRecord>();
    });
  }

  absl::StatusOr<FlightRecord> CommitFlight(const FlightData& flight) override {
    FlightRecord rec = flight.record;
    rec.num_detections = static_cast<std::int64_t>(flight.detections.size());
    rec.created_unix = clock_.NowUnix();
    // Encode tiles outside the lock: compression is the expensive part.
    struct EncodedTile {
      std::string layer;
      int row, col;
      std::vector<std::uint8_t> data;
    };
    std::vector<EncodedTile> tiles;
    std::vector<std::size_t> to_encode;  // indices into `tiles`
    const SiteGrid& g = flight.layers.grid();
    for (const auto& name : flight.layers.LayerNames()) {
      const Layer& layer = flight.layers.at(name);
      const auto pre = flight.encoded_tiles.find(name);
      const bool have = pre != flight.encoded_tiles.end() &&
                        pre->second.size() ==
                            static_cast<std::size_t>(TileRows(layer)) * TileCols(layer);
      std::size_t k = 0;
      for (int tr = 0; tr * kTileSize < g.rows; ++tr) {
        for (int tc = 0; tc * kTileSize < g.cols; ++tc, ++k) {
          tiles.push_back({name, tr, tc, have ? pre->second[k] : std::vector<std::uint8_t>{}});
          if (!have) to_encode.push_back(tiles.size() - 1);
        }
      }
    }
    // Compression dominates a commit: spread it over the cores.
    const unsigned workers = std::max(1u, std::min(8u, std::thread::hardware_concurrency()));
    std::atomic<std::size_t> next{0};
    auto encode = [&] {
      for (std::size_t j = next++; j < to_encode.size(); j = next++) {
        EncodedTile& t = tiles[to_encode[j]];
        t.data = EncodeTile(flight.layers.at(t.layer), t.row, t.col);
      }
    };
    std::vector<std::thread> pool;
    if (to_encode.size() > 1) {
      for (unsigned w = 1; w < workers; ++w) pool.emplace_back(encode);
    }
    encode();
    for (auto& t : pool) t.join();
    MutexLock lock(&write_mu_);
    if (rec.id == 0) rec.id = next_flight_id_++;
    Transaction tx(writer_.get());
    DIGMAP_RETURN_IF_ERROR(tx.begin_status());
    {
      Stmt s(writer_.get(),
             "INSERT INTO flights(id, site_id, capture_time, content_hash, format, state, "
             "num_detections, created_unix, error) VALUES(?,?,?,?,?,?,?,?,?)");
      s.Bind(1, rec.id).Bind(2, rec.site_id).Bind(3, rec.capture_time).Bind(4, rec.content_hash);
      s.Bind(5, std::string(InputFormatName(rec.format))).Bind(6, static_cast<int>(rec.state));
      s.Bind(7, rec.num_detections).Bind(8, rec.created_unix).Bind(9, rec.error);
      auto st = s.Run();
      if (absl::IsNotFound(st)) {
        return absl::NotFoundError(absl::StrCat("no site with id ", rec.site_id));
      }
      if (absl::IsAlreadyExists(st)) {
        return absl::AlreadyExistsError(absl::StrCat("flight with content hash ", rec.content_hash,
                                                     " already stored for site ", rec.site_id));
      }
      DIGMAP_RETURN_IF_ERROR(st);
    }
    {
      Stmt t(writer_.get(),
             "INSERT INTO tiles(flight_id, layer, tile_row, tile_col, data) VALUES(?,?,?,?,?)");
      for (const auto& tile : tiles) {
        t.Reset();
        t.Bind(1, rec.id).Bind(2, tile.layer).Bind(3, tile.row).Bind(4, tile.col);
        t.BindBlob(5, tile.data.data(), tile.data.size());
        DIGMAP_RETURN_IF_ERROR(t.Run());
      }
    }
    if (!flight.orthophoto.empty()) {
      Stmt o(writer_.get(), "INSERT INTO orthophotos(flight_id, bytes) VALUES(?,?)");
      o.Bind(1, rec.id).BindBlob(2, flight.orthophoto.data(), flight.orthophoto.size());
      DIGMAP_RETURN_IF_ERROR(o.Run());
    }
    DIGMAP_RETURN_IF_ERROR(InsertDetections(rec.id, flight.detections));
    DIGMAP_RETURN_IF_ERROR(tx.Commit());
    return rec;
  }

  // Inserts detections of a flight (inside the caller's transaction, write_mu_ held).
  absl::Status InsertDetections(std::int64_t flight_id, const std::vector<Detection>& detections)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(write_mu_) {
    Stmt d(writer_.get(),
           "INSERT INTO detections(flight_id, id, object_class, confidence, probabilities, "
           "cells, box_x, box_y, box_length, box_width, box_yaw, max_height) "
           "VALUES(?,?,?,?,?,?,?,?,?,?,?,?)");
    for (const auto& det : detections) {
      d.Reset();
      d.Bind(1, flight_id).Bind(2, det.id).Bind(3, ToIndex(det.object_class));
      d.Bind(4, static_cast<double>(det.confidence));
      d.BindBlob(5, det.probabilities.data(), sizeof(det.probabilities));
      d.BindBlob(6, det.footprint.cells.data(), det.footprint.cells.size() * sizeof(CellIndex));
      d.Bind(7, det.box.center.x).Bind(8, det.box.center.y).Bind(9, det.box.length);
      d.Bind(10, det.box.width).Bind(11, det.box.yaw).Bind(12, static_cast<double>(det.max_height));
      auto st = d.Run();
      if (absl::IsAlreadyExists(st)) {
        return absl::InvalidArgumentError(absl::StrCat("duplicate detection id ", det.id));
      }
      DIGMAP_RETURN_IF_ERROR(st);
    }
    return absl::OkStatus();
  }

  absl::StatusOr<std::int64_t> ReserveFlightId() override {
    MutexLock lock(&write_mu_);
    return next_flight_id_++;
  }

  absl::StatusOr<FlightRecord> GetFlight(std::int64_t flight_id) override {
    return WithReader([&](sqlite3* db) -> absl::StatusOr<FlightRecord> {
      Stmt s(db, absl::StrCat("SELECT ", kFlightColumns, " FROM flights WHERE id = ?").c_str());
      s.Bind(1, flight_id);
      absl::Status st;
      if (s.Step(st)) return ReadFlight(s);
      DIGMAP_RETURN_IF_ERROR(st);
      return absl::NotFoundError(absl::StrCat("no flight with id ", flight_id));
    });
  }

  absl::StatusOr<std::vector<FlightRecord>> ListFlights(std::int64_t site_id) override {
    return WithReader([&](sqlite3* db) -> absl::StatusOr<std::vector<FlightRecord>> {
      Stmt s(db, absl::StrCat("SELECT ", kFlightColumns,
                              " FROM flights WHERE site_id = ? ORDER BY capture_time, id")
                     .c_str());
      s.Bind(1, site_id);
      std::vector<FlightRecord> out;
      absl::Status st;
      while (s.Step(st)) {
        DIGMAP_ASSIGN_OR_RETURN(FlightRecord f, ReadFlight(s));
        out.push_back(std::move(f));
      }
      DIGMAP_RETURN_IF_ERROR(st);
      return out;
    });
  }

  absl::StatusOr<LayeredRaster> LoadLayers(std::int64_t flight_id,
                                           const std::vector<std::string>& names) override {
    auto flight = GetFlight(flight_id);
    if (!flight.ok()) return flight.status();
    auto site = GetSite(flight->site_id);
    if (!site.ok()) return site.status();
    return WithReader([&](sqlite3* db) -> absl::StatusOr<LayeredRaster> {
      LayeredRaster out(site->grid);
      // Named layers are read by key (the primary key starts with flight_id, layer): the
      // other layers' tiles are never read from disk.
      auto read = [&](Stmt& s) -> absl::Status {
        absl::Status st;
        while (s.Step(st)) {
          const std::string layer = s.Text(0);
          if (!out.Has(layer)) out.Add(layer);
          const int row = static_cast<int>(s.Int(1)), col = static_cast<int>(s.Int(2));
          if (auto decoded = DecodeTile(s.Blob(3), row, col, out.at(layer)); !decoded.ok()) {
            return absl::DataLossError(absl::StrCat("flight ", flight_id, ": layer '", layer,
                                                    "' tile (", row, ", ", col,
                                                    "): ", decoded.message()));
          }
        }
        return st;
      };
      if (names.empty()) {
        Stmt s(db, "SELECT layer, tile_row, tile_col, data FROM tiles WHERE flight_id = ?");
        s.Bind(1, flight_id);
        DIGMAP_RETURN_IF_ERROR(read(s));
      } else {
        Stmt s(db,
               "SELECT layer, tile_row, tile_col, data FROM tiles WHERE flight_id = ? AND "
               "layer = ?");
        for (const auto& n : names) {
          if (out.Has(n)) continue;
          s.Reset();
          s.Bind(1, flight_id).Bind(2, n);
          DIGMAP_RETURN_IF_ERROR(read(s));
        }
      }
      for (const auto& n : names) {
        if (!out.Has(n)) {
          return absl::NotFoundError(absl::StrCat("flight ", flight_id, " has no layer '", n, "'"));
        }
      }
      return out;
    });
  }

  absl::StatusOr<std::vector<Detection>> LoadDetections(std::int64_t flight_id) override {
    auto flight = GetFlight(flight_id);
    if (!flight.ok()) return flight.status();
    return WithReader([&](sqlite3* db) -> absl::StatusOr<std::vector<Detection>> {
      Stmt s(db,
             "SELECT id, object_class, confidence, probabilities, cells, box_x, box_y, "
             "box_length, box_width, box_yaw, max_height FROM detections WHERE flight_id = ? "
             "ORDER BY id");
      s.Bind(1, flight_id);
      std::vector<Detection> out;
      absl::Status st;
      while (s.Step(st)) {
        Detection d;
        d.id = s.Int(0);
        auto cls = ObjectClassFromInt(static_cast<int>(s.Int(1)));
        if (!cls) {
          return absl::DataLossError(
              absl::StrCat("flight ", flight_id, ": detection ", d.id, ": bad class"));
        }
        d.object_class = *cls;
        d.confidence = static_cast<float>(s.Real(2));
        const auto probs = s.Blob(3);
        const auto cells = s.Blob(4);
        if (probs.size() != sizeof(d.probabilities) || cells.size() % sizeof(CellIndex) != 0) {
          return absl::DataLossError(
              absl::StrCat("flight ", flight_id, ": detection ", d.id, ": corrupt blobs"));
        }
        std::memcpy(d.probabilities.data(), probs.data(), probs.size());
        d.footprint.cells.resize(cells.size() / sizeof(CellIndex));
        if (!cells.empty()) std::memcpy(d.footprint.cells.data(), cells.data(), cells.size());
        d.box = {{s.Real(5), s.Real(6)}, s.Real(7), s.Real(8), s.Real(9)};
        d.max_height = static_cast<float>(s.Real(10));
        out.push_back(std::move(d));
      }
      DIGMAP_RETURN_IF_ERROR(st);
      return out;
    });
  }

  absl::Status DeleteFlight(std::int64_t flight_id) override {
    MutexLock lock(&write_mu_);
    Transaction tx(writer_.get());
    DIGMAP_RETURN_IF_ERROR(tx.begin_status());
    Stmt s(writer_.get(), "DELETE FROM flights WHERE id = ?");
    s.Bind(1, flight_id);
    DIGMAP_RETURN_IF_ERROR(s.Run());
    if (sqlite3_changes(writer_.get()) == 0) {
      return absl::NotFoundError(absl::StrCat("no flight with id ", flight_id));
    }
    return tx.Commit();
  }

  absl::Status SetLabels(std::int64_t flight_id,
                         const std::vector<std::pair<std::int64_t, ObjectClass>>& labels) override {
    MutexLock lock(&write_mu_);
    Transaction tx(writer_.get());
    DIGMAP_RETURN_IF_ERROR(tx.begin_status());
    Stmt exists(writer_.get(), "SELECT 1 FROM detections WHERE flight_id = ? AND id = ?");
    Stmt put(writer_.get(),
             "INSERT OR REPLACE INTO labels(flight_id, detection_id, object_class) VALUES(?,?,?)");
    for (const auto& [det_id, cls] : labels) {
      exists.Reset();
      exists.Bind(1, flight_id).Bind(2, det_id);
      absl::Status st;
      if (!exists.Step(st)) {
        DIGMAP_RETURN_IF_ERROR(st);
        return absl::NotFoundError(
            absl::StrCat("flight ", flight_id, " has no detection ", det_id));
      }
      put.Reset();
      put.Bind(1, flight_id).Bind(2, det_id).Bind(3, ToIndex(cls));
      DIGMAP_RETURN_IF_ERROR(put.Run());
    }
    return tx.Commit();
  }

  absl::StatusOr<AreaLabelRecord> AddAreaLabel(AreaLabelRecord label) override {
    MutexLock lock(&write_mu_);
    std::vector<double> xy;
    for (const WorldPoint& p : label.area) {
      xy.push_back(p.x);
      xy.push_back(p.y);
    }
    label.created_unix = clock_.NowUnix();
    Stmt s(writer_.get(),
           "INSERT INTO area_labels(flight_id, object_class, vertices, created_unix) "
           "VALUES(?,?,?,?)");
    s.Bind(1, label.flight_id).Bind(2, ToIndex(label.object_class));
    s.BindBlob(3, xy.data(), xy.size() * sizeof(double)).Bind(4, label.created_unix);
    const absl::Status st = s.Run();
    if (absl::IsNotFound(st)) {
      return absl::NotFoundError(absl::StrCat("no flight with id ", label.flight_id));
    }
    DIGMAP_RETURN_IF_ERROR(st);
    label.id = sqlite3_last_insert_rowid(writer_.get());
    return label;
  }

  absl::StatusOr<std::vector<AreaLabelRecord>> GetAreaLabels(std::int64_t flight_id) override {
    using Labels = std::vector<AreaLabelRecord>;
    return WithReader([&](sqlite3* db) -> absl::StatusOr<Labels> {
      Stmt s(db,
             "SELECT id, object_class, vertices, created_unix FROM area_labels "
             "WHERE flight_id = ? ORDER BY id");
      s.Bind(1, flight_id);
      Labels out;
      absl::Status st;
      while (s.Step(st)) {
        AreaLabelRecord r;
        r.id = s.Int(0);
        r.flight_id = flight_id;
        auto cls = ObjectClassFromInt(static_cast<int>(s.Int(1)));
        const std::vector<std::uint8_t> blob = s.Blob(2);
        if (!cls || blob.size() % (2 * sizeof(double)) != 0) {
          return absl::DataLossError(
              absl::StrCat("flight ", flight_id, ": area label ", r.id, " is corrupt"));
        }
        r.object_class = *cls;
        for (std::size_t i = 0; i < blob.size(); i += 2 * sizeof(double)) {
          WorldPoint p;
          std::memcpy(&p.x, blob.data() + i, sizeof(double));
          std::memcpy(&p.y, blob.data() + i + sizeof(double), sizeof(double));
          r.area.push_back(p);
        }
        r.created_unix = s.Int(3);
        out.push_back(std::move(r));
      }
      DIGMAP_RETURN_IF_ERROR(st);
      return out;
    });
  }

  absl::StatusOr<std::vector<std::pair<std::int64_t, ObjectClass>>> GetLabels(
      std::int64_t flight_id) override {
    using Labels = std::vector<std::pair<std::int64_t, ObjectClass>>;
    return WithReader([&](sqlite3* db) -> absl::StatusOr<Labels> {
      Stmt s(db, "SELECT detection_id, object_class FROM labels WHERE flight_id = ? ORDER BY 1");
      s.Bind(1, flight_id);
      Labels out;
      absl::Status st;
      while (s.Step(st)) {
        auto cls = ObjectClassFromInt(static_cast<int>(s.Int(1)));
        if (!cls) return absl::DataLossError("bad label class");
        out.emplace_back(s.Int(0), *cls);
      }
      DIGMAP_RETURN_IF_ERROR(st);
      return out;
    });
  }

  absl::StatusOr<ModelRecord> SaveModel(ModelRecord model) override {
    MutexLock lock(&write_mu_);
    model.created_unix = clock_.NowUnix();
    Stmt s(writer_.get(),
           "INSERT INTO models(site_id, description, bytes, created_unix, evaluation) "
           "VALUES(?,?,?,?,?)");
    s.Bind(1, model.site_id).Bind(2, model.description);
    s.BindBlob(3, model.bytes.data(), model.bytes.size()).Bind(4, model.created_unix);
    s.Bind(5, model.evaluation);
    DIGMAP_RETURN_IF_ERROR(s.Run());
    model.id = sqlite3_last_insert_rowid(writer_.get());
    return model;
  }

  absl::StatusOr<ModelRecord> LoadActiveModel(std::int64_t site_id) override {
    return WithReader([&](sqlite3* db) -> absl::StatusOr<ModelRecord> {
      // The activated model first, then the site's newest (site_id = ? sorts before 0 via
      // the CASE), then the newest global one.
      // The id first, the row by id next: sorting rows with their blob (tens of MB) made
      // SQLite spill the sorter to a temporary file, so that with the disk full even
      // reading the model failed (disk_full_test).
      Stmt pick(db,
                "SELECT id FROM models "
                "WHERE site_id = ? OR site_id = 0 OR id = (SELECT active_model_id FROM "
                "site_models WHERE site_id = ?) "
                "ORDER BY CASE WHEN id = (SELECT active_model_id FROM site_models WHERE "
                "site_id = ?) THEN 0 WHEN site_id = 0 THEN 2 ELSE 1 END, id DESC LIMIT 1");
      pick.Bind(1, site_id).Bind(2, site_id).Bind(3, site_id);
      absl::Status st;
      if (!pick.Step(st)) {
        DIGMAP_RETURN_IF_ERROR(st);
        return absl::NotFoundError(absl::StrCat("no model for site ", site_id));
      }
      const std::int64_t id = pick.Int(0);
      Stmt s(db,
             "SELECT id, site_id, description, bytes, created_unix, evaluation FROM models "
             "WHERE id = ?");
      s.Bind(1, id);
      if (!s.Step(st)) {
        DIGMAP_RETURN_IF_ERROR(st);
        return absl::NotFoundError(absl::StrCat("no model for site ", site_id));
      }
      return ModelRecord{s.Int(0), s.Int(1), s.Text(2), s.Blob(3), s.Int(4), s.Text(5)};
    });
  }

  absl::StatusOr<std::vector<ModelRecord>> ListModels(std::int64_t site_id) override {
    return WithReader([&](sqlite3* db) -> absl::StatusOr<std::vector<ModelRecord>> {
      Stmt s(db,
             "SELECT id, site_id, description, created_unix, evaluation FROM models "
             "WHERE site_id = ? OR site_id = 0 ORDER BY id");
      s.Bind(1, site_id);
      std::vector<ModelRecord> out;
      absl::Status st;
      while (s.Step(st)) out.push_back({s.Int(0), s.Int(1), s.Text(2), {}, s.Int(3), s.Text(4)});
      DIGMAP_RETURN_IF_ERROR(st);
      return out;
    });
  }

  absl::StatusOr<ModelRecord> GetModel(std::int64_t model_id) override {
    return WithReader([&](sqlite3* db) -> absl::StatusOr<ModelRecord> {
      Stmt s(db,
             "SELECT id, site_id, description, bytes, created_unix, evaluation FROM models "
             "WHERE id = ?");
      s.Bind(1, model_id);
      absl::Status st;
      if (!s.Step(st)) {
        DIGMAP_RETURN_IF_ERROR(st);
        return absl::NotFoundError(absl::StrCat("no model with id ", model_id));
      }
      return ModelRecord{s.Int(0), s.Int(1), s.Text(2), s.Blob(3), s.Int(4), s.Text(5)};
    });
  }

  absl::Status SetActiveModel(std::int64_t site_id, std::int64_t model_id) override {
    MutexLock lock(&write_mu_);
    Transaction tx(writer_.get());
    DIGMAP_RETURN_IF_ERROR(tx.begin_status());
    {
      Stmt m(writer_.get(), "SELECT 1 FROM models WHERE id = ?");
      m.Bind(1, model_id);
      absl::Status st;
      if (!m.Step(st)) {
        DIGMAP_RETURN_IF_ERROR(st);
        return absl::NotFoundError(absl::StrCat("no model with id ", model_id));
      }
    }
    Stmt s(writer_.get(),
           "INSERT OR REPLACE INTO site_models(site_id, active_model_id, reclassify_to_model) "
           "VALUES(?,?,?)");
    s.Bind(1, site_id).Bind(2, model_id).Bind(3, model_id);
    auto st = s.Run();
    if (absl::IsNotFound(st)) return absl::NotFoundError(absl::StrCat("no site with id ", site_id));
    DIGMAP_RETURN_IF_ERROR(st);
    return tx.Commit();
  }

  absl::StatusOr<std::int64_t> PendingReclassification(std::int64_t site_id) override {
    return WithReader([&](sqlite3* db) -> absl::StatusOr<std::int64_t> {
      Stmt s(db, "SELECT reclassify_to_model FROM site_models WHERE site_id = ?");
      s.Bind(1, site_id);
      absl::Status st;
      if (s.Step(st)) return s.Int(0);
      DIGMAP_RETURN_IF_ERROR(st);
      return std::int64_t{0};
    });
  }

  absl::Status FinishReclassification(std::int64_t site_id, std::int64_t model_id) override {
    MutexLock lock(&write_mu_);
    Stmt s(writer_.get(),
           "UPDATE site_models SET reclassify_to_model = 0 WHERE site_id = ? AND "
           "reclassify_to_model = ?");
    s.Bind(1, site_id).Bind(2, model_id);
    return s.Run();
  }

  absl::Status UpdateDetectionClasses(std::int64_t flight_id,
                                      const std::vector<Detection>& detections) override {
    MutexLock lock(&write_mu_);
    Transaction tx(writer_.get());
    DIGMAP_RETURN_IF_ERROR(tx.begin_status());
    Stmt s(writer_.get(),
           "UPDATE detections SET object_class = ?, confidence = ?, probabilities = ? "
           "WHERE flight_id = ? AND id = ?");
    for (const Detection& det : detections) {
      s.Reset();
      s.Bind(1, ToIndex(det.object_class)).Bind(2, static_cast<double>(det.confidence));
      s.BindBlob(3, det.probabilities.data(), sizeof(det.probabilities));
      s.Bind(4, flight_id).Bind(5, det.id);
      DIGMAP_RETURN_IF_ERROR(s.Run());
      if (sqlite3_changes(writer_.get()) == 0) {
        return absl::NotFoundError(
            absl::StrCat("flight ", flight_id, " has no detection ", det.id));
      }
    }
    return tx.Commit();
  }

  absl::Status ReplaceDetections(std::int64_t flight_id,
                                 const std::vector<Detection>& detections) override {
    MutexLock lock(&write_mu_);
    Transaction tx(writer_.get());
    DIGMAP_RETURN_IF_ERROR(tx.begin_status());
    {
      Stmt f(writer_.get(), "SELECT 1 FROM flights WHERE id = ?");
      f.Bind(1, flight_id);
      absl::Status st;
      if (!f.Step(st)) {
        DIGMAP_RETURN_IF_ERROR(st);
        return absl::NotFoundError(absl::StrCat("no flight with id ", flight_id));
      }
    }
    {
      Stmt l(writer_.get(), "SELECT 1 FROM labels WHERE flight_id = ? LIMIT 1");
      l.Bind(1, flight_id);
      absl::Status st;
      if (l.Step(st)) {
        return absl::FailedPreconditionError(absl::StrCat(
            "flight ", flight_id, " has labelled detections: its detections are kept"));
      }
      DIGMAP_RETURN_IF_ERROR(st);
    }
    Stmt del(writer_.get(), "DELETE FROM detections WHERE flight_id = ?");
    del.Bind(1, flight_id);
    DIGMAP_RETURN_IF_ERROR(del.Run());
    DIGMAP_RETURN_IF_ERROR(InsertDetections(flight_id, detections));
    Stmt n(writer_.get(), "UPDATE flights SET num_detections = ? WHERE id = ?");
    n.Bind(1, static_cast<std::int64_t>(detections.size())).Bind(2, flight_id);
    DIGMAP_RETURN_IF_ERROR(n.Run());
    return tx.Commit();
  }

  absl::StatusOr<std::optional<std::vector<std::uint8_t>>> LoadOrthophoto(
      std::int64_t flight_id) override {
    DIGMAP_RETURN_IF_ERROR(GetFlight(flight_id).status());
    using Result = std::optional<std::vector<std::uint8_t>>;
    return WithReader([&](sqlite3* db) -> absl::StatusOr<Result> {
      Stmt s(db, "SELECT bytes FROM orthophotos WHERE flight_id = ?");
      s.Bind(1, flight_id);
      absl::Status st;
      if (!s.Step(st)) {
        DIGMAP_RETURN_IF_ERROR(st);
        return Result();
      }
      return Result(s.Blob(0));
    });
  }

  absl::StatusOr<bool> HasOrthophoto(std::int64_t flight_id) override {
    DIGMAP_RETURN_IF_ERROR(GetFlight(flight_id).status());
    return WithReader([&](sqlite3* db) -> absl::StatusOr<bool> {
      Stmt s(db, "SELECT 1 FROM orthophotos WHERE flight_id = ?");
      s.Bind(1, flight_id);
      absl::Status st;
      const bool found = s.Step(st);
      DIGMAP_RETURN_IF_ERROR(st);
      return found;
    });
  }

  absl::Status ReplaceFlightLayer(std::int64_t flight_id, const std::string& name,
                                  const Layer& layer) override {
    return WriteLayerTiles(flight_id, layer, "DELETE FROM tiles WHERE flight_id = ? AND layer = ?",
                           "INSERT INTO tiles(flight_id, layer, tile_row, tile_col, data) "
                           "VALUES(?,?,?,?,?)",
                           &name);
  }

  absl::Status SetSurfaceLabels(std::int64_t flight_id, const Layer* labels) override {
    if (labels == nullptr) {
      DIGMAP_RETURN_IF_ERROR(GetFlight(flight_id).status());
      MutexLock lock(&write_mu_);
      Stmt d(writer_.get(), "DELETE FROM surface_label_tiles WHERE flight_id = ?");
      d.Bind(1, flight_id);
      return d.Run();
    }
    return WriteLayerTiles(flight_id, *labels,
                           "DELETE FROM surface_label_tiles WHERE flight_id = ?",
                           "INSERT INTO surface_label_tiles(flight_id, tile_row, tile_col, data) "
                           "VALUES(?,?,?,?)",
                           nullptr);
  }

  absl::StatusOr<std::optional<Layer>> LoadSurfaceLabels(std::int64_t flight_id) override {
    DIGMAP_ASSIGN_OR_RETURN(auto flight, GetFlight(flight_id));
    DIGMAP_ASSIGN_OR_RETURN(auto site, GetSite(flight.site_id));
    return WithReader([&](sqlite3* db) -> absl::StatusOr<std::optional<Layer>> {
      Stmt s(db, "SELECT tile_row, tile_col, data FROM surface_label_tiles WHERE flight_id = ?");
      s.Bind(1, flight_id);
      Layer out(site.grid.rows, site.grid.cols);
      bool any = false;
      absl::Status st;
      while (s.Step(st)) {
        any = true;
        DIGMAP_RETURN_IF_ERROR(
            DecodeTile(s.Blob(2), static_cast<int>(s.Int(0)), static_cast<int>(s.Int(1)), out));
      }
      DIGMAP_RETURN_IF_ERROR(st);
      if (!any) return std::optional<Layer>();
      return std::optional<Layer>(std::move(out));
    });
  }

  absl::StatusOr<ModelRecord> SaveSurfaceModel(ModelRecord model) override {
    MutexLock lock(&write_mu_);
    model.created_unix = clock_.NowUnix();
    Stmt s(writer_.get(),
           "INSERT INTO surface_models(site_id, description, bytes, created_unix) "
           "VALUES(?,?,?,?)");
    s.Bind(1, model.site_id).Bind(2, model.description);
    s.BindBlob(3, model.bytes.data(), model.bytes.size()).Bind(4, model.created_unix);
    auto st = s.Run();
    if (absl::IsNotFound(st)) {
      return absl::NotFoundError(absl::StrCat("no site with id ", model.site_id));
    }
    DIGMAP_RETURN_IF_ERROR(st);
    model.id = sqlite3_last_insert_rowid(writer_.get());
    return model;
  }

  absl::StatusOr<std::optional<ModelRecord>> LoadSurfaceModel(std::int64_t site_id) override {
    return WithReader([&](sqlite3* db) -> absl::StatusOr<std::optional<ModelRecord>> {
      Stmt s(db,
             "SELECT id, site_id, description, bytes, created_unix FROM surface_models "
             "WHERE site_id = ? ORDER BY id DESC LIMIT 1");
      s.Bind(1, site_id);
      absl::Status st;
      if (!s.Step(st)) {
        DIGMAP_RETURN_IF_ERROR(st);
        return std::optional<ModelRecord>();
      }
      return std::optional<ModelRecord>(
          ModelRecord{s.Int(0), s.Int(1), s.Text(2), s.Blob(3), s.Int(4), {}});
    });
  }

  absl::Status SaveSparseMap(std::int64_t site_id, const std::string& text) override {
    MutexLock lock(&write_mu_);
    Stmt s(writer_.get(),
           "INSERT OR REPLACE INTO sparse_maps(site_id, map_text, created_unix) VALUES(?,?,?)");
    s.Bind(1, site_id).Bind(2, text).Bind(3, clock_.NowUnix());
    auto st = s.Run();
    if (absl::IsNotFound(st)) return absl::NotFoundError(absl::StrCat("no site with id ", site_id));
    return st;
  }

  absl::StatusOr<std::optional<std::string>> LoadSparseMap(std::int64_t site_id) override {
    return WithReader([&](sqlite3* db) -> absl::StatusOr<std::optional<std::string>> {
      Stmt s(db, "SELECT map_text FROM sparse_maps WHERE site_id = ?");
      s.Bind(1, site_id);
      absl::Status st;
      if (s.Step(st)) return std::optional<std::string>(s.Text(0));
      DIGMAP_RETURN_IF_ERROR(st);
      return std::optional<std::string>();
    });
  }

  absl::StatusOr<TokenRecord> CreateToken(TokenRecord token) override {
    if (token.hash.empty()) return absl::InvalidArgumentError("token hash is empty");
    std::string sites;
    for (std::int64_t id : token.site_ids) absl::StrAppend(&sites, sites.empty() ? "" : ",", id);
    MutexLock lock(&write_mu_);
    token.created_unix = clock_.NowUnix();
    token.revoked_unix = 0;
    Stmt s(writer_.get(),
           "INSERT INTO tokens(name, role, site_ids, hash, created_unix) VALUES(?,?,?,?,?)");
    s.Bind(1, token.name).Bind(2, token.role).Bind(3, sites).Bind(4, token.hash);
    s.Bind(5, token.created_unix);
    auto st = s.Run();
    if (absl::IsAlreadyExists(st)) return absl::AlreadyExistsError("a token with this hash exists");
    DIGMAP_RETURN_IF_ERROR(st);
    token.id = sqlite3_last_insert_rowid(writer_.get());
    return token;
  }

  absl::StatusOr<std::vector<TokenRecord>> ListTokens() override {
    return WithReader([&](sqlite3* db) -> absl::StatusOr<std::vector<TokenRecord>> {
      Stmt s(db,
             "SELECT id, name, role, site_ids, hash, created_unix, revoked_unix FROM tokens "
             "ORDER BY id");
      std::vector<TokenRecord> out;
      absl::Status st;
      while (s.Step(st)) {
        TokenRecord t{s.Int(0), s.Text(1), s.Text(2), {}, s.Text(4), s.Int(5), s.Int(6)};
        for (absl::string_view part : absl::StrSplit(s.Text(3), ',', absl::SkipEmpty())) {
          std::int64_t id = 0;
          if (!absl::SimpleAtoi(part, &id)) {
            return absl::DataLossError(absl::StrCat("token ", t.id, ": bad site list"));
          }
          t.site_ids.push_back(id);
        }
        out.push_back(std::move(t));
      }
      DIGMAP_RETURN_IF_ERROR(st);
      return out;
    });
  }

  absl::Status RevokeToken(std::int64_t token_id) override {
    MutexLock lock(&write_mu_);
    Stmt s(writer_.get(), "UPDATE tokens SET revoked_unix = ? WHERE id = ? AND revoked_unix = 0");
    // max(1, now): a clock at the epoch must still mark the token revoked.
    s.Bind(1, std::max<std::int64_t>(1, clock_.NowUnix())).Bind(2, token_id);
    DIGMAP_RETURN_IF_ERROR(s.Run());
    if (sqlite3_changes(writer_.get()) == 1) return absl::OkStatus();
    Stmt q(writer_.get(), "SELECT revoked_unix FROM tokens WHERE id = ?");
    q.Bind(1, token_id);
    absl::Status st;
    if (q.Step(st)) {
      return absl::FailedPreconditionError(absl::StrCat("token ", token_id, " is already revoked"));
    }
    DIGMAP_RETURN_IF_ERROR(st);
    return absl::NotFoundError(absl::StrCat("no token with id ", token_id));
  }

  absl::Status Check() override {
    MutexLock lock(&write_mu_);
    Stmt s(writer_.get(), "PRAGMA quick_check");
    absl::Status st;
    if (!s.Step(st)) return st.ok() ? absl::DataLossError("quick_check returned nothing") : st;
    const std::string result = s.Text(0);
    if (result != "ok") return absl::DataLossError(absl::StrCat("store integrity: ", result));
    return absl::OkStatus();
  }

  absl::StatusOr<BackupInfo> Backup(const std::string& dest_path) override {
    const auto start = std::chrono::steady_clock::now();
    BackupInfo info;
    {
      sqlite3* raw = nullptr;
      const int rc = sqlite3_open_v2(dest_path.c_str(), &raw,
                                     SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr);
      DbPtr out(raw);
      if (rc != SQLITE_OK) return SqlError(raw, rc, "backup: cannot create the copy");
      DIGMAP_RETURN_IF_ERROR(WithReader([&](sqlite3* db) -> absl::Status {
        sqlite3_backup* b = sqlite3_backup_init(out.get(), "main", db, "main");
        if (b == nullptr) {
          return SqlError(out.get(), sqlite3_errcode(out.get()), "backup: cannot start");
        }
        // All pages in one step: one read transaction, so one consistent snapshot; in WAL
        // mode the writer is not blocked meanwhile.
        const int step = sqlite3_backup_step(b, -1);
        info.pages = sqlite3_backup_pagecount(b);
        const int finish = sqlite3_backup_finish(b);
        if (step != SQLITE_DONE) return SqlError(out.get(), step, "backup: copy failed");
        if (finish != SQLITE_OK) return SqlError(out.get(), finish, "backup: copy failed");
        return absl::OkStatus();
      }));
      // The copy keeps WAL mode (page 1 is copied); fold it into one file.
      DIGMAP_RETURN_IF_ERROR(Exec(out.get(), "PRAGMA wal_checkpoint(TRUNCATE)"));
      DIGMAP_RETURN_IF_ERROR(Exec(out.get(), "PRAGMA journal_mode = DELETE"));
    }
    DIGMAP_ASSIGN_OR_RETURN(DbPtr copy, OpenConnection(dest_path, /*writer=*/false, 1000));
    absl::Status st;
    {
      Stmt s(copy.get(), "PRAGMA quick_check");
      if (!s.Step(st)) return st.ok() ? absl::DataLossError("backup: quick_check returned nothing") : st;
      info.quick_check = s.Text(0);
    }
    if (info.quick_check != "ok") {
      return absl::DataLossError(absl::StrCat("backup: the copy fails quick_check: ",
                                              info.quick_check.substr(0, 200)));
    }
    {
      Stmt s(copy.get(), "SELECT (SELECT COUNT(*) FROM sites), (SELECT COUNT(*) FROM flights)");
      if (!s.Step(st)) return st.ok() ? absl::DataLossError("backup: the copy has no tables") : st;
      info.sites = s.Int(0);
      info.flights = s.Int(1);
    }
    std::error_code ec;
    info.bytes = static_cast<std::int64_t>(std::filesystem::file_size(dest_path, ec));
    info.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return info;
  }

 private:
  // Replaces the tiles of one layer of a committed flight in one transaction: `remove`
  // binds (flight_id[, name]); `insert` binds (flight_id, [name,] row, col, data). `name`
  // null: the statements have no layer column. NOT_FOUND for an unknown flight,
  // INVALID_ARGUMENT when the layer does not match its site's grid.
  absl::Status WriteLayerTiles(std::int64_t flight_id, const Layer& layer, const char* remove,
                               const char* insert, const std::string* name) {
    DIGMAP_ASSIGN_OR_RETURN(auto flight, GetFlight(flight_id));
    DIGMAP_ASSIGN_OR_RETURN(auto site, GetSite(flight.site_id));
    if (layer.rows() != site.grid.rows || layer.cols() != site.grid.cols) {
      return absl::InvalidArgumentError(absl::StrCat("layer of ", layer.rows(), " x ", layer.cols(),
                                                     " cells for a site of ", site.grid.rows, " x ",
                                                     site.grid.cols));
    }
    const auto tiles = EncodeLayerTiles(layer);  // outside the lock
    const int tile_cols = TileCols(layer);
    MutexLock lock(&write_mu_);
    Transaction tx(writer_.get());
    DIGMAP_RETURN_IF_ERROR(tx.begin_status());
    {
      Stmt d(writer_.get(), remove);
      d.Bind(1, flight_id);
      if (name != nullptr) d.Bind(2, *name);
      DIGMAP_RETURN_IF_ERROR(d.Run());
    }
    Stmt t(writer_.get(), insert);
    for (std::size_t k = 0; k < tiles.size(); ++k) {
      const int row = static_cast<int>(k) / tile_cols, col = static_cast<int>(k) % tile_cols;
      t.Reset();
      const int i = name != nullptr ? 3 : 2;  // first parameter after flight_id[, layer]
      t.Bind(1, flight_id);
      if (name != nullptr) t.Bind(2, *name);
      t.Bind(i, row);
      t.Bind(i + 1, col);
      t.BindBlob(i + 2, tiles[k].data(), tiles[k].size());
      DIGMAP_RETURN_IF_ERROR(t.Run());
    }
    return tx.Commit();
  }

  absl::Status LoadVehicles(sqlite3* db, SiteRecord& r) {
    Stmt v(db,
           "SELECT name, object_class, length_m, width_m, margin_m, max_slope_deg FROM vehicles "
           "WHERE site_id = ? ORDER BY name");
    v.Bind(1, r.id);
    absl::Status st;
    while (v.Step(st)) {
      auto cls = ObjectClassFromInt(static_cast<int>(v.Int(1)));
      if (!cls) return absl::DataLossError("bad vehicle class");
      r.vehicles.push_back({v.Text(0), *cls, v.Real(2), v.Real(3), v.Real(4), v.Real(5)});
    }
    return st;
  }

  // Runs `fn` on a reader connection (the writer when there are none, e.g. ":memory:").
  template <typename Fn>
  auto WithReader(Fn&& fn) -> decltype(fn(static_cast<sqlite3*>(nullptr))) {
    if (readers_.empty()) {
      MutexLock lock(&write_mu_);
      return fn(writer_.get());
    }
    const std::size_t n = readers_.size();
    const std::size_t start = next_reader_.fetch_add(1) % n;
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = (start + k) % n;
      if (TryMutexLock lock(&reader_mus_[i]); lock.held()) return fn(readers_[i].get());
    }
    MutexLock lock(&reader_mus_[start]);
    return fn(readers_[start].get());
  }

  static int WalHook(void* self, sqlite3* /*db*/, const char* /*name*/, int pages) {
    // Called by the committing thread (write lock held): hand the checkpoint over.
    if (pages >= kCheckpointPages) {
      auto* store = static_cast<SqliteStore*>(self);
      MutexLock lock(&store->checkpoint_mu_);
      store->checkpoint_wanted_ = true;
    }
    return SQLITE_OK;
  }

  void CheckpointLoop() {
    // Nice 19, not SCHED_IDLE: the thread takes the write lock, and a SCHED_IDLE holder
    // could starve a writer RPC on a busy machine.
    (void)setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 19);
    while (true) {
      {
        MutexLock lock(&checkpoint_mu_);
        Await(checkpoint_mu_,
              [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(checkpoint_mu_) { return CheckpointDue(); });
        if (stopping_) return;
        checkpoint_wanted_ = false;
      }
      MutexLock write_lock(&write_mu_);
      // PASSIVE: copies what no reader still needs; the next commit after a complete
      // checkpoint restarts the WAL from its beginning.
      (void)sqlite3_wal_checkpoint_v2(writer_.get(), nullptr, SQLITE_CHECKPOINT_PASSIVE,
                                      nullptr, nullptr);
    }
  }

  bool CheckpointDue() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(checkpoint_mu_) {
    return stopping_ || checkpoint_wanted_;
  }

  static constexpr int kCheckpointPages = 1000;  // SQLite's default autocheckpoint size

  std::string path_;
  Clock& clock_;
  // Every write and checkpoint (one writer connection; see sqlite_store.h).
  absl::Mutex write_mu_;
  DbPtr writer_ ABSL_GUARDED_BY(write_mu_);
  std::int64_t next_flight_id_ ABSL_GUARDED_BY(write_mu_);
  std::vector<DbPtr> readers_;
  std::unique_ptr<absl::Mutex[]> reader_mus_;  // one per reader connection
  std::atomic<std::size_t> next_reader_{0};
  absl::Mutex checkpoint_mu_;
  bool checkpoint_wanted_ ABSL_GUARDED_BY(checkpoint_mu_) = false;
  bool stopping_ ABSL_GUARDED_BY(checkpoint_mu_) = false;
  std::thread checkpointer_;
};

}  // namespace

absl::StatusOr<std::unique_ptr<Store>> OpenSqliteStore(const std::string& path,
                                                       const SqliteStoreOptions& options) {
  auto writer = OpenConnection(path, /*writer=*/true, options.busy_timeout_ms);
  if (!writer.ok()) return writer.status();
  sqlite3* db = writer->get();
  // Version check and migrations in one transaction, with foreign keys off: a migration that
  // rebuilds a table drops the old one, which must not cascade (SQLite's recipe; the check
  // before the commit proves every reference still holds).
  DIGMAP_RETURN_IF_ERROR(Exec(db, "PRAGMA foreign_keys = OFF"));
  {
    Transaction tx(db);
    DIGMAP_RETURN_IF_ERROR(tx.begin_status());
    DIGMAP_RETURN_IF_ERROR(Exec(db, "CREATE TABLE IF NOT EXISTS schema_version(version INTEGER NOT NULL)"));
    int version = 0;
    {
      Stmt s(db, "SELECT version FROM schema_version");
      absl::Status st;
      if (s.Step(st)) version = static_cast<int>(s.Int(0));
      DIGMAP_RETURN_IF_ERROR(st);
    }
    if (version > kSchemaVersion) {
      return absl::FailedPreconditionError(
          absl::StrCat("store '", path, "' has schema version ", version,
                       ", newer than this build's ", kSchemaVersion));
    }
    for (int v = version; v < kSchemaVersion; ++v) {
      auto st = Exec(db, kMigrations[v]);
      if (!st.ok()) {
        return absl::Status(st.code(), absl::StrCat("migration to schema version ", v + 1,
                                                    " failed: ", st.message()));
      }
    }
    DIGMAP_RETURN_IF_ERROR(Exec(db, "DELETE FROM schema_version"));
    {
      Stmt s(db, "INSERT INTO schema_version(version) VALUES(?)");
      s.Bind(1, kSchemaVersion);
      DIGMAP_RETURN_IF_ERROR(s.Run());
    }
    {
      Stmt fk(db, "PRAGMA foreign_key_check");
      absl::Status st;
      if (fk.Step(st)) {
        return absl::DataLossError(absl::StrCat("store '", path, "': table ", fk.Text(0), " row ",
                                                fk.Int(1), " refers to a missing ", fk.Text(2)));
      }
      DIGMAP_RETURN_IF_ERROR(st);
    }
    DIGMAP_RETURN_IF_ERROR(tx.Commit());
  }
  DIGMAP_RETURN_IF_ERROR(Exec(db, "PRAGMA foreign_keys = ON"));
  // Flight ids are reserved before their commit (Store::ReserveFlightId): the next one
  // follows every id ever used (AUTOINCREMENT keeps that in sqlite_sequence).
  std::int64_t next_flight_id = 1;
  {
    Stmt s(db,
           "SELECT MAX(COALESCE((SELECT seq FROM sqlite_sequence WHERE name = 'flights'), 0), "
           "COALESCE((SELECT MAX(id) FROM flights), 0))");
    absl::Status st;
    if (s.Step(st)) next_flight_id = s.Int(0) + 1;
    DIGMAP_RETURN_IF_ERROR(st);
  }
  std::vector<DbPtr> readers;
  if (path != ":memory:" && path.rfind("file::memory:", 0) != 0) {
    for (int i = 0; i < options.reader_connections; ++i) {
      auto r = OpenConnection(path, /*writer=*/false, options.busy_timeout_ms);
      if (!r.ok()) return r.status();
      readers.push_back(std::move(*r));
    }
  }
  Clock& clock = options.clock != nullptr ? *options.clock : RealClock();
  auto store = std::make_unique<SqliteStore>(path, std::move(*writer), std::move(readers), clock,
                                             next_flight_id);
  if (auto st = store->Check(); !st.ok()) return st;
  return store;
}

}  // namespace digmap::server
