// Tests for the SQLite store: CRUD, round trips, atomicity under a real crash, corruption.
#include "server/store/sqlite_store.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include <gtest/gtest.h>
#include <zlib.h>

#include <cstring>

#include "server/store/tile_codec.h"

namespace digmap::server {
namespace {

class TempDir {
 public:
  TempDir() {
    char tmpl[] = "/tmp/digmap_store_test_XXXXXX";
    path_ = mkdtemp(tmpl);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  [[nodiscard]] std::string file(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

SiteRecord TestSite(const std::string& name = "sanbongi", int rows = 300, int cols = 520) {
  SiteRecord s;
  s.name = name;
  s.grid = {"EPSG:6691", 381000.0, 3951000.0, 0.25, rows, cols};
  s.entrance = {381001.0, 3951010.0};
  s.entrance_yaw = 0.5;
  s.vehicles = {{"dump_truck", ObjectClass::kDumpTruck, 8.0, 2.5, 0.5, 15.0},
                {"car", ObjectClass::kPersonalVehicle, 4.5, 1.8, 0.3, 20.0}};
  return s;
}

FlightData TestFlight(const SiteRecord& site, const std::string& hash, std::uint32_t seed = 1) {
  FlightData f;
  f.record.site_id = site.id;
  f.record.capture_time = "2026-04-01T10:00:00Z";
  f.record.content_hash = hash;
  f.record.format = InputFormat::kGeoTiff;
  f.layers = LayeredRaster(site.grid);
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0.0f, 0.03f);
  Layer& e = f.layers.Add("elevation");
  for (int r = 0; r < site.grid.rows; ++r)
    for (int c = 0; c < site.grid.cols; ++c)
      e.at(r, c) = (r * 7 + c) % 97 == 0 ? kMissing : 12.0f + 0.01f * r + noise(rng);
  f.layers.Add("ground", 11.5f);
  for (int i = 1; i <= 3; ++i) {
    Detection d;
    d.id = i;
    d.object_class = static_cast<ObjectClass>(i);
    d.confidence = 0.5f + 0.1f * i;
    d.probabilities.fill(0.0f);
    d.probabilities[i] = d.confidence;
    d.footprint.cells = {{i, i}, {i, i + 1}, {i + 1, i}};
    d.box = {{381002.0 + i, 3951003.0}, 8.0, 2.5, 0.25 * i};
    d.max_height = 3.0f;
    f.detections.push_back(d);
  }
  return f;
}

TEST(TileCodecTest, RoundTripIsBitExactIncludingEdgesAndNaN) {
  Layer l(300, 520);
  for (int r = 0; r < 300; ++r)
    for (int c = 0; c < 520; ++c) l.at(r, c) = (r + c) % 5 ? 0.001f * r * c : kMissing;
  Layer back(300, 520, 0.0f);
  for (int tr = 0; tr < 2; ++tr)
    for (int tc = 0; tc < 3; ++tc) ASSERT_TRUE(DecodeTile(EncodeTile(l, tr, tc), tr, tc, back).ok());
  EXPECT_TRUE(l == back);
}

// Tiles written by builds that compressed with zlib's compress2 (level 1) still read: the
// format is one zlib stream after the raw size, whichever library wrote it.
TEST(TileCodecTest, ReadsTilesWrittenWithZlib) {
  Layer l(300, 520);
  for (int r = 0; r < 300; ++r)
    for (int c = 0; c < 520; ++c) l.at(r, c) = (r * 3 + c) % 11 ? 100.0f + 0.01f * r - 0.002f * c : kMissing;
  auto zlib_tile = [&](int tr, int tc) {
    const int rows = std::min(kTileSize, 300 - tr * kTileSize);
    const int cols = std::min(kTileSize, 520 - tc * kTileSize);
    const std::size_t n = static_cast<std::size_t>(rows) * cols;
    std::vector<std::uint8_t> shuffled(n * 4);
    std::size_t i = 0;
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c, ++i) {
        std::uint32_t bits;
        const float v = l.at(tr * kTileSize + r, tc * kTileSize + c);
        std::memcpy(&bits, &v, 4);
        for (int b = 0; b < 4; ++b) shuffled[b * n + i] = static_cast<std::uint8_t>(bits >> (8 * b));
      }
    }
    uLongf len = compressBound(static_cast<uLong>(shuffled.size()));
    std::vector<std::uint8_t> out(len + 4);
    const auto raw = static_cast<std::uint32_t>(shuffled.size());
    std::memcpy(out.data(), &raw, 4);
    EXPECT_EQ(compress2(out.data() + 4, &len, shuffled.data(), static_cast<uLong>(shuffled.size()), 1),
              Z_OK);
    out.resize(len + 4);
    return out;
  };
  Layer back(300, 520, 0.0f);
  for (int tr = 0; tr < 2; ++tr)
    for (int tc = 0; tc < 3; ++tc) ASSERT_TRUE(DecodeTile(zlib_tile(tr, tc), tr, tc, back).ok());
  EXPECT_TRUE(l == back);
  // And the other way round: zlib reads what this build writes.
  const auto ours = EncodeTile(l, 1, 2);
  std::uint32_t raw = 0;
  std::memcpy(&raw, ours.data(), 4);
  std::vector<std::uint8_t> plain(raw);
  uLongf len = raw;
  EXPECT_EQ(uncompress(plain.data(), &len, ours.data() + 4, static_cast<uLong>(ours.size() - 4)), Z_OK);
  EXPECT_EQ(len, raw);
}

TEST(TileCodecTest, CorruptTileIsDataLoss) {
  Layer l(10, 10, 1.0f);
  auto bytes = EncodeTile(l, 0, 0);
  bytes[bytes.size() / 2] ^= 0xff;
  bytes.resize(bytes.size() - 3);
  Layer back(10, 10);
  EXPECT_EQ(DecodeTile(bytes, 0, 0, back).code(), absl::StatusCode::kDataLoss);
  Layer wrong(20, 20);
  EXPECT_EQ(DecodeTile(EncodeTile(l, 0, 0), 0, 0, wrong).code(), absl::StatusCode::kDataLoss);
}

TEST(SqliteStoreTest, SitesCrud) {
  TempDir dir;
  auto store = OpenSqliteStore(dir.file("digmap.db"));
  ASSERT_TRUE(store.ok()) << store.status();
  auto site = (*store)->CreateSite(TestSite());
  ASSERT_TRUE(site.ok()) << site.status();
  EXPECT_GT(site->id, 0);
  EXPECT_EQ((*store)->CreateSite(TestSite()).status().code(), absl::StatusCode::kAlreadyExists);
  auto bad = TestSite("bad");
  bad.grid.cell_size = -1;
  EXPECT_EQ((*store)->CreateSite(bad).status().code(), absl::StatusCode::kInvalidArgument);

  auto got = (*store)->GetSite(site->id);
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(got->grid, site->grid);
  EXPECT_DOUBLE_EQ(got->entrance.x, 381001.0);
  ASSERT_EQ(got->vehicles.size(), 2u);
  EXPECT_EQ(got->vehicles[0].name, "car");  // ordered by name
  EXPECT_EQ(got->vehicles[1].object_class, ObjectClass::kDumpTruck);

  EXPECT_EQ((*store)->GetSite(999).status().code(), absl::StatusCode::kNotFound);
  ASSERT_TRUE((*store)->CreateSite(TestSite("kami")).ok());
  EXPECT_EQ((*store)->ListSites()->size(), 2u);
  EXPECT_TRUE((*store)->DeleteSite(site->id).ok());
  EXPECT_EQ((*store)->DeleteSite(site->id).code(), absl::StatusCode::kNotFound);
  EXPECT_EQ((*store)->ListSites()->size(), 1u);
}

TEST(SqliteStoreTest, FlightRoundTripAndIdempotencyKey) {
  TempDir dir;
  auto store = *OpenSqliteStore(dir.file("digmap.db"));
  auto site = *store->CreateSite(TestSite());
  const FlightData flight = TestFlight(site, "abc123");
  auto rec = store->CommitFlight(flight);
  ASSERT_TRUE(rec.ok()) << rec.status();
  EXPECT_EQ(rec->num_detections, 3);

  auto again = store->CommitFlight(flight);
  EXPECT_EQ(again.status().code(), absl::StatusCode::kAlreadyExists);
  auto found = store->FindFlightByHash(site.id, "abc123");
  ASSERT_TRUE(found.ok() && found->has_value());
  EXPECT_EQ((*found)->id, rec->id);
  EXPECT_FALSE(store->FindFlightByHash(site.id, "other")->has_value());

  auto layers = store->LoadLayers(rec->id);
  ASSERT_TRUE(layers.ok()) << layers.status();
  EXPECT_TRUE(layers->at("elevation") == flight.layers.at("elevation"));
  EXPECT_TRUE(layers->at("ground") == flight.layers.at("ground"));
  auto only = store->LoadLayers(rec->id, {"ground"});
  ASSERT_TRUE(only.ok());
  EXPECT_EQ(only->LayerNames(), std::vector<std::string>{"ground"});
  EXPECT_EQ(store->LoadLayers(rec->id, {"nope"}).status().code(), absl::StatusCode::kNotFound);

  auto dets = store->LoadDetections(rec->id);
  ASSERT_TRUE(dets.ok());
  ASSERT_EQ(dets->size(), 3u);
  EXPECT_EQ((*dets)[1].object_class, flight.detections[1].object_class);
  EXPECT_EQ((*dets)[1].footprint.cells, flight.detections[1].footprint.cells);
  EXPECT_DOUBLE_EQ((*dets)[2].box.center.x, flight.detections[2].box.center.x);
  EXPECT_EQ((*dets)[2].probabilities, flight.detections[2].probabilities);
}

// Layers whose tiles the caller encoded already (the server does it while perception runs)
// are stored as given; the others are encoded by the commit.
TEST(SqliteStoreTest, CommitUsesPreEncodedTiles) {
  TempDir dir;
  auto store = *OpenSqliteStore(dir.file("digmap.db"));
  auto site = *store->CreateSite(TestSite());
  FlightData flight = TestFlight(site, "pre");
  flight.encoded_tiles["elevation"] = EncodeLayerTiles(flight.layers.at("elevation"));
  ASSERT_EQ(flight.encoded_tiles["elevation"].size(), 6u);  // 2 x 3 tiles of 300 x 520
  auto rec = store->CommitFlight(flight);
  ASSERT_TRUE(rec.ok()) << rec.status();
  auto layers = store->LoadLayers(rec->id);
  ASSERT_TRUE(layers.ok()) << layers.status();
  EXPECT_TRUE(layers->at("elevation") == flight.layers.at("elevation"));
  EXPECT_TRUE(layers->at("ground") == flight.layers.at("ground"));
  auto two = store->LoadLayers(rec->id, {"ground", "elevation"});
  ASSERT_TRUE(two.ok()) << two.status();
  EXPECT_EQ(two->LayerNames().size(), 2u);
}

// Checkpoints run off the committing thread: after large commits the WAL is copied back
// into the database file and restarted, so it does not grow without bound.
TEST(SqliteStoreTest, WalIsCheckpointedInTheBackground) {
  TempDir dir;
  auto store = *OpenSqliteStore(dir.file("digmap.db"));
  auto site = *store->CreateSite(TestSite("big", 1024, 1024));
  std::uintmax_t largest = 0;
  for (int i = 0; i < 6; ++i) {
    FlightData f = TestFlight(site, "h" + std::to_string(i), static_cast<std::uint32_t>(i + 1));
    ASSERT_TRUE(store->CommitFlight(f).ok());
    // Give the checkpointer a moment, as the next upload's processing would.
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    largest = std::max(largest, std::filesystem::file_size(dir.file("digmap.db-wal")));
  }
  const auto one_flight = std::filesystem::file_size(dir.file("digmap.db")) / 6;
  // Without checkpoints the WAL would hold all six flights.
  EXPECT_LT(largest, 3 * one_flight) << "db " << std::filesystem::file_size(dir.file("digmap.db"));
  for (int i = 0; i < 6; ++i) {
    auto found = store->FindFlightByHash(site.id, "h" + std::to_string(i));
    ASSERT_TRUE(found.ok() && found->has_value());
  }
}

TEST(SqliteStoreTest, FlightForUnknownSiteIsRejectedAndNothingStored) {
  TempDir dir;
  auto store = *OpenSqliteStore(dir.file("digmap.db"));
  auto site = *store->CreateSite(TestSite());
  SiteRecord ghost = site;
  ghost.id = 42;
  // A site that does not exist is NOT_FOUND, not a misleading ALREADY_EXISTS.
  auto st = store->CommitFlight(TestFlight(ghost, "h")).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kNotFound) << st;
  EXPECT_NE(st.message().find("no site with id 42"), std::string_view::npos) << st;
  EXPECT_TRUE(store->ListFlights(42)->empty());
  EXPECT_EQ(store->SaveSparseMap(42, "pole, 0, 0: 0\n").code(), absl::StatusCode::kNotFound);
}

// Ids of deleted sites, flights and models are never handed out again (AUTOINCREMENT), also
// after a reopen: a client holding an old id never addresses a new object.
TEST(SqliteStoreTest, IdsAreNeverReused) {
  TempDir dir;
  std::int64_t site_a = 0, flight_a = 0, model_a = 0, surface_a = 0;
  {
    auto store = *OpenSqliteStore(dir.file("digmap.db"));
    auto site = *store->CreateSite(TestSite("a"));
    site_a = site.id;
    flight_a = store->CommitFlight(TestFlight(site, "fa"))->id;
    model_a = store->SaveModel({0, site.id, "m", {1}, 0, {}})->id;
    surface_a = store->SaveSurfaceModel({0, site.id, "s", {1}, 0, {}})->id;
    ASSERT_TRUE(store->DeleteFlight(flight_a).ok());
    ASSERT_TRUE(store->DeleteSite(site_a).ok());
  }
  auto store = *OpenSqliteStore(dir.file("digmap.db"));
  auto site = *store->CreateSite(TestSite("b"));
  EXPECT_GT(site.id, site_a);
  const std::int64_t reserved = *store->ReserveFlightId();
  EXPECT_GT(reserved, flight_a);
  FlightData f = TestFlight(site, "fb");
  f.record.id = reserved;
  auto committed = store->CommitFlight(f);
  ASSERT_TRUE(committed.ok()) << committed.status();
  EXPECT_EQ(committed->id, reserved);
  EXPECT_EQ(store->GetFlight(reserved)->content_hash, "fb");
  // A flight committed without a reserved id gets a fresh one too.
  EXPECT_GT(store->CommitFlight(TestFlight(site, "fc"))->id, reserved);
  EXPECT_GT(store->SaveModel({0, site.id, "m", {1}, 0, {}})->id, model_a);
  EXPECT_GT(store->SaveSurfaceModel({0, site.id, "s", {1}, 0, {}})->id, surface_a);
  EXPECT_EQ(store->GetFlight(flight_a).status().code(), absl::StatusCode::kNotFound);
}

// The in-memory store (":memory:") is the SQLite adapter on one connection: the unit tests
// of the site state and the services run on it.
TEST(SqliteStoreTest, InMemoryStoreWorks) {
  auto store = OpenSqliteStore(":memory:");
  ASSERT_TRUE(store.ok()) << store.status();
  auto site = *(*store)->CreateSite(TestSite());
  auto rec = (*store)->CommitFlight(TestFlight(site, "mem"));
  ASSERT_TRUE(rec.ok()) << rec.status();
  EXPECT_EQ((*store)->LoadDetections(rec->id)->size(), 3u);
  EXPECT_EQ((*store)->ListFlights(site.id)->size(), 1u);
}

// Created times come from the injected clock.
TEST(SqliteStoreTest, TimestampsComeFromTheClock) {
  ManualClock clock(std::chrono::system_clock::time_point(std::chrono::seconds(1'800'000'000)));
  SqliteStoreOptions options;
  options.clock = &clock;
  auto store = *OpenSqliteStore(":memory:", options);
  EXPECT_EQ(store->CreateSite(TestSite())->created_unix, 1'800'000'000);
  clock.Advance(std::chrono::seconds(60));
  auto site = *store->GetSite(1);
  EXPECT_EQ(store->CommitFlight(TestFlight(site, "t"))->created_unix, 1'800'000'060);
}

TEST(SqliteStoreTest, DuplicateDetectionIdRollsBackWholeFlight) {
  TempDir dir;
  auto store = *OpenSqliteStore(dir.file("digmap.db"));
  auto site = *store->CreateSite(TestSite());
  FlightData f = TestFlight(site, "dup");
  f.detections[2].id = f.detections[0].id;
  EXPECT_EQ(store->CommitFlight(f).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(store->ListFlights(site.id)->empty());
  EXPECT_FALSE(store->FindFlightByHash(site.id, "dup")->has_value());
}

TEST(SqliteStoreTest, LabelsRejectUnknownDetectionsAtomically) {
  TempDir dir;
  auto store = *OpenSqliteStore(dir.file("digmap.db"));
  auto site = *store->CreateSite(TestSite());
  auto rec = *store->CommitFlight(TestFlight(site, "h"));
  EXPECT_EQ(store->SetLabels(rec.id, {{1, ObjectClass::kNoise}, {99, ObjectClass::kBackhoe}}).code(),
            absl::StatusCode::kNotFound);
  EXPECT_TRUE(store->GetLabels(rec.id)->empty());
  ASSERT_TRUE(store->SetLabels(rec.id, {{2, ObjectClass::kNoise}, {1, ObjectClass::kSediment}}).ok());
  auto labels = *store->GetLabels(rec.id);
  ASSERT_EQ(labels.size(), 2u);
  EXPECT_EQ(labels[0].first, 1);
  EXPECT_EQ(labels[0].second, ObjectClass::kSediment);
}

TEST(SqliteStoreTest, DeletesCascade) {
  TempDir dir;
  auto store = *OpenSqliteStore(dir.file("digmap.db"));
  auto site = *store->CreateSite(TestSite());
  auto a = *store->CommitFlight(TestFlight(site, "a"));
  auto b = *store->CommitFlight(TestFlight(site, "b"));
  ASSERT_TRUE(store->SetLabels(a.id, {{1, ObjectClass::kNoise}}).ok());
  ASSERT_TRUE(store->DeleteFlight(a.id).ok());
  EXPECT_EQ(store->GetFlight(a.id).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(store->DeleteFlight(a.id).code(), absl::StatusCode::kNotFound);
  EXPECT_TRUE(store->GetFlight(b.id).ok());
  ASSERT_TRUE(store->DeleteSite(site.id).ok());
  EXPECT_EQ(store->GetFlight(b.id).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(store->LoadDetections(b.id).status().code(), absl::StatusCode::kNotFound);
}

TEST(SqliteStoreTest, ModelsPreferSiteThenGlobal) {
  TempDir dir;
  auto store = *OpenSqliteStore(dir.file("digmap.db"));
  EXPECT_EQ(store->LoadActiveModel(1).status().code(), absl::StatusCode::kNotFound);
  ASSERT_TRUE(store->SaveModel({0, 0, "default", {1, 2, 3}, 0, {}}).ok());
  EXPECT_EQ(store->LoadActiveModel(1)->description, "default");
  ASSERT_TRUE(store->SaveModel({0, 1, "site-1", {4}, 0, {}}).ok());
  ASSERT_TRUE(store->SaveModel({0, 0, "default-v2", {5}, 0, {}}).ok());
  EXPECT_EQ(store->LoadActiveModel(1)->description, "site-1");
  EXPECT_EQ(store->LoadActiveModel(2)->description, "default-v2");
  EXPECT_EQ(store->LoadActiveModel(2)->bytes, std::vector<std::uint8_t>{5});
}

TEST(SqliteStoreTest, PersistsAcrossReopen) {
  TempDir dir;
  std::int64_t flight_id = 0;
  {
    auto store = *OpenSqliteStore(dir.file("digmap.db"));
    auto site = *store->CreateSite(TestSite());
    flight_id = store->CommitFlight(TestFlight(site, "persist"))->id;
  }
  auto store = *OpenSqliteStore(dir.file("digmap.db"));
  EXPECT_EQ(store->ListSites()->size(), 1u);
  EXPECT_EQ(store->LoadDetections(flight_id)->size(), 3u);
  EXPECT_TRUE(store->Check().ok());
}

TEST(SqliteStoreTest, GarbageFileIsDataLoss) {
  TempDir dir;
  std::ofstream(dir.file("bad.db")) << std::string(8192, 'x');
  auto store = OpenSqliteStore(dir.file("bad.db"));
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.status().code(), absl::StatusCode::kDataLoss) << store.status();
}

TEST(SqliteStoreTest, NewerSchemaIsRefused) {
  TempDir dir;
  { ASSERT_TRUE(OpenSqliteStore(dir.file("digmap.db")).ok()); }
  // Bump the version with the sqlite3 CLI while no store is open.
  std::string cmd = "sqlite3 " + dir.file("digmap.db") + " 'UPDATE schema_version SET version = 99'";
  if (std::system("command -v sqlite3 >/dev/null") != 0) GTEST_SKIP() << "sqlite3 CLI missing";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  auto store = OpenSqliteStore(dir.file("digmap.db"));
  EXPECT_EQ(store.status().code(), absl::StatusCode::kFailedPrecondition) << store.status();
}

// A child process commits large flights and is SIGKILLed at a random moment; after each
// crash the store must open cleanly and hold only complete flights.
TEST(SqliteStoreTest, CrashDuringCommitLeavesAllOrNothing) {
  TempDir dir;
  const std::string path = dir.file("crash.db");
  std::int64_t site_id = 0;
  {
    auto store = *OpenSqliteStore(path);
    site_id = store->CreateSite(TestSite("crash", 1024, 1024))->id;
  }
  std::mt19937 rng(7);
  std::size_t stored = 0;
  for (int round = 0; round < 4; ++round) {
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      auto store = OpenSqliteStore(path);
      if (!store.ok()) _exit(3);
      auto site = (*store)->GetSite(site_id);
      for (int i = 0;; ++i) {
        auto rec = (*store)->CommitFlight(
            TestFlight(*site, "r" + std::to_string(round) + "-" + std::to_string(i), i));
        if (!rec.ok()) _exit(4);
      }
    }
    // Wait until the child has committed one more flight (progress), then kill it at a random
    // moment of a later commit.
    {
      auto watcher = *OpenSqliteStore(path);
      for (int i = 0; i < 1500 && watcher->ListFlights(site_id)->size() <= stored; ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(rng() % 300));
    kill(pid, SIGKILL);
    int status = 0;
    waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFSIGNALED(status)) << "child exited early with " << WEXITSTATUS(status);

    auto store = OpenSqliteStore(path);
    ASSERT_TRUE(store.ok()) << store.status();
    auto flights = (*store)->ListFlights(site_id);
    ASSERT_TRUE(flights.ok()) << flights.status();
    for (const FlightRecord& f : flights.value()) {
      auto layers = (*store)->LoadLayers(f.id);
      ASSERT_TRUE(layers.ok()) << layers.status();
      EXPECT_EQ(layers->LayerNames().size(), 2u);
      EXPECT_EQ((*store)->LoadDetections(f.id)->size(), 3u);
    }
    stored = flights->size();
  }
  // Every round made progress, so the kills hit a store under load; each flight is 8 MiB of
  // tiles, so most kills land inside a commit.
  EXPECT_GE(stored, 4u);
}

}  // namespace
}  // namespace digmap::server

namespace digmap::server {
namespace {

TEST(SqliteStoreTest, SparseMapsPerSite) {
  char tmpl[] = "/tmp/digmap_store_sparse_XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  auto store = *OpenSqliteStore(dir + "/digmap.db");
  auto site = *store->CreateSite(TestSite());
  EXPECT_FALSE(store->LoadSparseMap(site.id)->has_value());
  ASSERT_TRUE(store->SaveSparseMap(site.id, "backhoe, 1, 2: 0\n").ok());
  ASSERT_TRUE(store->SaveSparseMap(site.id, "pole, 3, 4: 0\n").ok());
  EXPECT_EQ(**store->LoadSparseMap(site.id), "pole, 3, 4: 0\n");
  EXPECT_EQ(store->SaveSparseMap(999, "x").code(), absl::StatusCode::kNotFound);
  ASSERT_TRUE(store->DeleteSite(site.id).ok());
  EXPECT_FALSE(store->LoadSparseMap(site.id)->has_value());
  std::filesystem::remove_all(dir);
}

// Orthophotos are kept with their flight; surface labels and replaced layers round-trip;
// surface models are per site, the newest active; everything goes with its flight or site.
TEST(SqliteStoreTest, OrthophotosSurfaceLabelsAndSurfaceModels) {
  TempDir dir;
  auto store = *OpenSqliteStore(dir.file("digmap.db"));
  auto site = *store->CreateSite(TestSite());
  FlightData with = TestFlight(site, "with-ortho");
  with.orthophoto = {'I', 'I', 42, 0, 7, 255};
  auto a = *store->CommitFlight(with);
  auto b = *store->CommitFlight(TestFlight(site, "without"));
  EXPECT_EQ(**store->LoadOrthophoto(a.id), with.orthophoto);
  EXPECT_FALSE(store->LoadOrthophoto(b.id)->has_value());
  EXPECT_TRUE(*store->HasOrthophoto(a.id));
  EXPECT_FALSE(*store->HasOrthophoto(b.id));
  EXPECT_EQ(store->HasOrthophoto(999).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(store->LoadOrthophoto(999).status().code(), absl::StatusCode::kNotFound);

  EXPECT_FALSE(store->LoadSurfaceLabels(a.id)->has_value());
  Layer labels(site.grid.rows, site.grid.cols);  // NaN: unlabelled
  for (int c = 0; c < 300; ++c) labels.at(17, c) = 1.0f;
  labels.at(299, 519) = 3.0f;
  ASSERT_TRUE(store->SetSurfaceLabels(a.id, &labels).ok());
  labels.at(0, 0) = 2.0f;  // replaced as a whole
  ASSERT_TRUE(store->SetSurfaceLabels(a.id, &labels).ok());
  auto back = store->LoadSurfaceLabels(a.id);
  ASSERT_TRUE(back.ok() && back->has_value()) << back.status();
  EXPECT_TRUE(**back == labels);
  EXPECT_FALSE(store->LoadSurfaceLabels(b.id)->has_value());
  Layer wrong(10, 10);
  EXPECT_EQ(store->SetSurfaceLabels(a.id, &wrong).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(store->SetSurfaceLabels(999, &labels).code(), absl::StatusCode::kNotFound);
  EXPECT_TRUE(**store->LoadSurfaceLabels(a.id) == labels);  // the failed calls changed nothing

  Layer surface(site.grid.rows, site.grid.cols, 4.0f);
  ASSERT_TRUE(store->ReplaceFlightLayer(a.id, "surface", surface).ok());
  ASSERT_TRUE(store->ReplaceFlightLayer(a.id, "ground", surface).ok());
  auto layers = store->LoadLayers(a.id);
  ASSERT_TRUE(layers.ok());
  EXPECT_TRUE(layers->at("surface") == surface);
  EXPECT_TRUE(layers->at("ground") == surface);
  EXPECT_TRUE(layers->at("elevation") == with.layers.at("elevation"));

  EXPECT_FALSE(store->LoadSurfaceModel(site.id)->has_value());
  ASSERT_TRUE(store->SaveSurfaceModel({0, site.id, "first", {1, 2}, 0, {}}).ok());
  ASSERT_TRUE(store->SaveSurfaceModel({0, site.id, "second", {3}, 0, {}}).ok());
  EXPECT_EQ((*store->LoadSurfaceModel(site.id))->description, "second");
  EXPECT_EQ((*store->LoadSurfaceModel(site.id))->bytes, std::vector<std::uint8_t>{3});
  EXPECT_EQ(store->SaveSurfaceModel({0, 999, "x", {1}, 0, {}}).status().code(),
            absl::StatusCode::kNotFound);

  ASSERT_TRUE(store->SetSurfaceLabels(a.id, nullptr).ok());
  EXPECT_FALSE(store->LoadSurfaceLabels(a.id)->has_value());
  ASSERT_TRUE(store->SetSurfaceLabels(a.id, &labels).ok());
  ASSERT_TRUE(store->DeleteSite(site.id).ok());
  EXPECT_EQ(store->LoadOrthophoto(a.id).status().code(), absl::StatusCode::kNotFound);
  EXPECT_FALSE(store->LoadSurfaceModel(site.id)->has_value());
  EXPECT_TRUE(store->Check().ok());
}

// A store of schema version 3 (ids without AUTOINCREMENT) is migrated: rows, ids and the
// references between them are kept, deletes still cascade, and no id is reused afterwards.
TEST(SqliteStoreTest, MigratesVersion3StoreToIdsNeverReused) {
  if (std::system("command -v sqlite3 >/dev/null") != 0) GTEST_SKIP() << "sqlite3 CLI missing";
  TempDir dir;
  const std::string db = dir.file("digmap.db");
  std::int64_t flight = 0, site_id = 0;
  {
    auto store = *OpenSqliteStore(db);
    auto site = *store->CreateSite(TestSite());
    site_id = site.id;
    flight = store->CommitFlight(TestFlight(site, "v3"))->id;
    ASSERT_TRUE(store->SetLabels(flight, {{1, ObjectClass::kNoise}}).ok());
  }
  // Back to version 3: the same tables without AUTOINCREMENT, and no tokens (version 5).
  const std::string cmd =
      "sqlite3 " + db +
      " 'PRAGMA foreign_keys = OFF; DROP TABLE tokens; DROP TABLE site_models; "
      "CREATE TABLE s3 AS SELECT * FROM sites; DROP TABLE sites; "
      "CREATE TABLE sites(id INTEGER PRIMARY KEY, name TEXT NOT NULL UNIQUE, crs TEXT NOT NULL, "
      "origin_x REAL NOT NULL, origin_y REAL NOT NULL, cell_size REAL NOT NULL, rows INTEGER NOT "
      "NULL, cols INTEGER NOT NULL, entrance_x REAL NOT NULL, entrance_y REAL NOT NULL, "
      "entrance_yaw REAL NOT NULL, created_unix INTEGER NOT NULL); "
      "INSERT INTO sites SELECT * FROM s3; DROP TABLE s3; "
      "CREATE TABLE f3 AS SELECT * FROM flights; DROP TABLE flights; "
      "CREATE TABLE flights(id INTEGER PRIMARY KEY, site_id INTEGER NOT NULL REFERENCES "
      "sites(id) ON DELETE CASCADE, capture_time TEXT NOT NULL, content_hash TEXT NOT NULL, "
      "format TEXT NOT NULL, state INTEGER NOT NULL, num_detections INTEGER NOT NULL, "
      "created_unix INTEGER NOT NULL, error TEXT NOT NULL, UNIQUE(site_id, "
      "content_hash)); INSERT INTO flights SELECT * FROM f3; DROP TABLE f3; "
      "CREATE INDEX flights_by_site ON flights(site_id, capture_time, id); "
      "DELETE FROM sqlite_sequence; DROP TABLE area_labels; UPDATE schema_version SET version = 3'";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  auto store = OpenSqliteStore(db);
  ASSERT_TRUE(store.ok()) << store.status();
  EXPECT_EQ((*store)->GetSite(site_id)->name, "sanbongi");
  EXPECT_EQ((*store)->LoadLayers(flight)->LayerNames().size(), 2u);
  EXPECT_EQ((*store)->GetLabels(flight)->size(), 1u);
  // The newest flight deleted, a new one gets a new id.
  ASSERT_TRUE((*store)->DeleteFlight(flight).ok());
  auto site = *(*store)->GetSite(site_id);
  EXPECT_GT((*store)->CommitFlight(TestFlight(site, "after"))->id, flight);
  // Deletes still cascade through the rebuilt tables.
  ASSERT_TRUE((*store)->DeleteSite(site_id).ok());
  EXPECT_TRUE((*store)->ListFlights(site_id)->empty());
  EXPECT_GT((*store)->CreateSite(TestSite("next"))->id, site_id);
}

// Corrupt rows are DATA_LOSS naming the flight (and the layer or detection).
TEST(SqliteStoreTest, CorruptRowsNameTheirFlight) {
  if (std::system("command -v sqlite3 >/dev/null") != 0) GTEST_SKIP() << "sqlite3 CLI missing";
  TempDir dir;
  const std::string db = dir.file("digmap.db");
  std::int64_t flight = 0;
  {
    auto store = *OpenSqliteStore(db);
    auto site = *store->CreateSite(TestSite());
    flight = store->CommitFlight(TestFlight(site, "c"))->id;
  }
  const std::string cmd = "sqlite3 " + db +
                          " \"UPDATE tiles SET data = x'00ff' WHERE layer = 'ground'; "
                          "UPDATE detections SET probabilities = x'01' WHERE id = 2\"";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  auto store = *OpenSqliteStore(db);
  auto layers = store->LoadLayers(flight);
  EXPECT_EQ(layers.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(layers.status().message().find("flight " + std::to_string(flight) + ": layer 'ground'"),
            std::string_view::npos)
      << layers.status();
  auto dets = store->LoadDetections(flight);
  EXPECT_EQ(dets.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(dets.status().message().find("flight " + std::to_string(flight) + ": detection 2"),
            std::string_view::npos)
      << dets.status();
}

// A version-4 store (before API tokens) gets the tokens table; nothing else changes.
TEST(SqliteStoreTest, MigratesVersion4StoreToTokens) {
  if (std::system("command -v sqlite3 >/dev/null") != 0) GTEST_SKIP() << "sqlite3 CLI missing";
  TempDir dir;
  const std::string db = dir.file("digmap.db");
  std::int64_t site_id = 0;
  {
    auto store = *OpenSqliteStore(db);
    site_id = store->CreateSite(TestSite())->id;
  }
  const std::string cmd =
      "sqlite3 " + db + " 'DROP TABLE tokens; DROP TABLE site_models; ALTER TABLE models DROP COLUMN evaluation; DROP TABLE area_labels; UPDATE schema_version SET version = 4'";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  auto store = OpenSqliteStore(db);
  ASSERT_TRUE(store.ok()) << store.status();
  EXPECT_EQ((*store)->GetSite(site_id)->name, "sanbongi");
  EXPECT_TRUE((*store)->ListTokens()->empty());
  TokenRecord token;
  token.role = "vehicle";
  token.site_ids = {site_id, site_id + 7};
  token.hash = std::string(64, 'a');
  auto created = (*store)->CreateToken(token);
  ASSERT_TRUE(created.ok()) << created.status();
  EXPECT_EQ((*store)->CreateToken(token).status().code(), absl::StatusCode::kAlreadyExists);
  auto listed = (*store)->ListTokens();
  ASSERT_TRUE(listed.ok());
  ASSERT_EQ(listed->size(), 1u);
  EXPECT_EQ((*listed)[0].site_ids, (std::vector<std::int64_t>{site_id, site_id + 7}));
  EXPECT_EQ((*listed)[0].id, created->id);
}

// A version-6 store (before area labels) gets the area_labels table; a label round-trips,
// is refused for an unknown flight and goes with its flight.
TEST(SqliteStoreTest, MigratesVersion6StoreToAreaLabels) {
  if (std::system("command -v sqlite3 >/dev/null") != 0) GTEST_SKIP() << "sqlite3 CLI missing";
  TempDir dir;
  const std::string db = dir.file("digmap.db");
  std::int64_t flight_id = 0;
  {
    auto store = *OpenSqliteStore(db);
    const SiteRecord site = *store->CreateSite(TestSite());
    flight_id = store->CommitFlight(TestFlight(site, "f"))->id;
  }
  const std::string cmd =
      "sqlite3 " + db + " 'DROP TABLE area_labels; UPDATE schema_version SET version = 6'";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  auto store = OpenSqliteStore(db);
  ASSERT_TRUE(store.ok()) << store.status();
  EXPECT_TRUE((*store)->GetAreaLabels(flight_id)->empty());
  AreaLabelRecord label;
  label.flight_id = flight_id;
  label.object_class = ObjectClass::kDumpTruck;
  label.area = {{381001.5, 3951002.25}, {381004.0, 3951002.25}, {381004.0, 3951006.125}};
  auto added = (*store)->AddAreaLabel(label);
  ASSERT_TRUE(added.ok()) << added.status();
  EXPECT_GT(added->id, 0);
  label.flight_id = flight_id + 100;
  EXPECT_EQ((*store)->AddAreaLabel(label).status().code(), absl::StatusCode::kNotFound);
  const auto listed = (*store)->GetAreaLabels(flight_id).value();
  ASSERT_EQ(listed.size(), 1u);
  EXPECT_EQ(listed[0].id, added->id);
  EXPECT_EQ(listed[0].object_class, ObjectClass::kDumpTruck);
  ASSERT_EQ(listed[0].area.size(), 3u);
  EXPECT_EQ(listed[0].area[2].y, 3951006.125);
  ASSERT_TRUE((*store)->DeleteFlight(flight_id).ok());
  EXPECT_TRUE((*store)->GetAreaLabels(flight_id)->empty());
}

// A store written by schema version 1 (before sparse maps) is migrated on open.
TEST(SqliteStoreTest, MigratesVersion1Store) {
  if (std::system("command -v sqlite3 >/dev/null") != 0) GTEST_SKIP() << "sqlite3 CLI missing";
  char tmpl[] = "/tmp/digmap_store_v1_XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  const std::string db = dir + "/digmap.db";
  std::int64_t site_id = 0;
  {
    auto store = *OpenSqliteStore(db);
    site_id = store->CreateSite(TestSite())->id;
  }
  // Turn it back into a version-1 store: drop what migrations 2, 3, 5 and 6 added (4 rebuilds
  // the tables it changes, the models' evaluation column with them).
  const std::string cmd = "sqlite3 " + db +
                          " 'DROP TABLE site_models; DROP TABLE sparse_maps; "
                          "DROP TABLE orthophotos; "
                          "DROP TABLE surface_label_tiles; DROP TABLE surface_models; "
                          "DROP TABLE tokens; "
                          "DROP TABLE area_labels; UPDATE schema_version SET version = 1'";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  auto store = OpenSqliteStore(db);
  ASSERT_TRUE(store.ok()) << store.status();
  EXPECT_EQ((*store)->GetSite(site_id)->name, "sanbongi");
  EXPECT_TRUE((*store)->SaveSparseMap(site_id, "pole, 0, 0: 0\n").ok());
  std::filesystem::remove_all(dir);
}

// Model versions (migration 6): the activated model wins over the newest, the activation
// marks the site for re-classification until FinishReclassification names that model, and
// the class columns of a flight's detections are rewritten all or none.
TEST(SqliteStoreTest, ActiveModelsMarkersAndDetectionClasses) {
  TempDir dir;
  auto store = *OpenSqliteStore(dir.file("digmap.db"));
  const SiteRecord site = *store->CreateSite(TestSite("a"));
  const std::int64_t def = store->SaveModel({0, 0, "default", {1}, 0, {}})->id;
  const std::int64_t v1 = store->SaveModel({0, site.id, "v1", {2}, 0, "1 2 3"})->id;
  const std::int64_t v2 = store->SaveModel({0, site.id, "v2", {3}, 0, {}})->id;
  EXPECT_EQ(store->LoadActiveModel(site.id)->id, v2);  // the newest without an activation
  EXPECT_EQ(store->PendingReclassification(site.id).value(), 0);
  ASSERT_TRUE(store->SetActiveModel(site.id, v1).ok());
  EXPECT_EQ(store->LoadActiveModel(site.id)->id, v1);
  EXPECT_EQ(store->LoadActiveModel(site.id)->evaluation, "1 2 3");
  EXPECT_EQ(store->PendingReclassification(site.id).value(), v1);
  ASSERT_TRUE(store->SetActiveModel(site.id, def).ok());  // a roll back to the default
  EXPECT_EQ(store->LoadActiveModel(site.id)->id, def);
  ASSERT_TRUE(store->FinishReclassification(site.id, v1).ok());  // an older job: kept
  EXPECT_EQ(store->PendingReclassification(site.id).value(), def);
  ASSERT_TRUE(store->FinishReclassification(site.id, def).ok());
  EXPECT_EQ(store->PendingReclassification(site.id).value(), 0);
  EXPECT_EQ(store->SetActiveModel(site.id, 999).code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(store->SetActiveModel(site.id + 1, v1).code(), absl::StatusCode::kNotFound);
  const auto listed = store->ListModels(site.id).value();
  ASSERT_EQ(listed.size(), 3u);
  EXPECT_EQ(listed[1].description, "v1");
  EXPECT_TRUE(listed[1].bytes.empty());
  EXPECT_EQ(store->GetModel(v2)->bytes, std::vector<std::uint8_t>{3});

  const FlightRecord flight = *store->CommitFlight(TestFlight(site, "f"));
  ASSERT_TRUE(store->SetLabels(flight.id, {{2, ObjectClass::kBackhoe}}).ok());
  std::vector<Detection> dets = *store->LoadDetections(flight.id);
  for (Detection& d : dets) {
    d.object_class = ObjectClass::kNoise;
    d.confidence = 0.125f;
    d.footprint.cells.clear();  // not written: only the class columns are
  }
  std::vector<Detection> unknown = dets;
  unknown.back().id = 99;
  EXPECT_EQ(store->UpdateDetectionClasses(flight.id, unknown).code(),
            absl::StatusCode::kNotFound);
  EXPECT_EQ(store->LoadDetections(flight.id)->front().object_class, ObjectClass::kBackhoe)
      << "a refused update writes nothing";
  ASSERT_TRUE(store->UpdateDetectionClasses(flight.id, dets).ok());
  const std::vector<Detection> rewritten = *store->LoadDetections(flight.id);
  for (const Detection& d : rewritten) {
    EXPECT_EQ(d.object_class, ObjectClass::kNoise);
    EXPECT_EQ(d.confidence, 0.125f);
    EXPECT_EQ(d.footprint.cells.size(), 3u);
  }
  EXPECT_EQ(store->GetLabels(flight.id)->size(), 1u);
  ASSERT_TRUE(store->DeleteSite(site.id).ok());
  EXPECT_EQ(store->PendingReclassification(site.id).value(), 0);
}

// A re-detected flight's detections replace the stored ones (count included) in one
// transaction; a labelled flight's are refused and kept, as are duplicates' and unknowns'.
TEST(SqliteStoreTest, ReplaceDetectionsRewritesAnUnlabelledFlightOnly) {
  auto store = OpenSqliteStore(":memory:").value();
  const SiteRecord site = *store->CreateSite(TestSite("a"));
  const FlightRecord flight = *store->CommitFlight(TestFlight(site, "f"));
  const std::vector<Detection> stored = *store->LoadDetections(flight.id);
  ASSERT_GE(stored.size(), 2u);
  std::vector<Detection> fresh(1);
  fresh[0].id = 1;
  fresh[0].object_class = ObjectClass::kConstructionVehicle;
  fresh[0].confidence = 0.75f;
  fresh[0].footprint.cells = {{4, 5}, {4, 6}};
  fresh[0].box.length = 3.0;
  std::vector<Detection> twice = {fresh[0], fresh[0]};
  EXPECT_EQ(store->ReplaceDetections(flight.id, twice).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(store->LoadDetections(flight.id)->size(), stored.size()) << "all or none";
  EXPECT_EQ(store->ReplaceDetections(flight.id + 100, fresh).code(), absl::StatusCode::kNotFound);
  ASSERT_TRUE(store->ReplaceDetections(flight.id, fresh).ok());
  const std::vector<Detection> now = *store->LoadDetections(flight.id);
  ASSERT_EQ(now.size(), 1u);
  EXPECT_EQ(now[0].object_class, ObjectClass::kConstructionVehicle);
  EXPECT_EQ(now[0].confidence, 0.75f);
  EXPECT_EQ(now[0].footprint.cells.size(), 2u);
  EXPECT_EQ(now[0].box.length, 3.0);
  EXPECT_EQ(store->GetFlight(flight.id)->num_detections, 1);

  ASSERT_TRUE(store->SetLabels(flight.id, {{1, ObjectClass::kBackhoe}}).ok());
  EXPECT_EQ(store->ReplaceDetections(flight.id, {}).code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(store->LoadDetections(flight.id)->size(), 1u);
  EXPECT_EQ(store->GetLabels(flight.id)->size(), 1u);
}

}  // namespace
}  // namespace digmap::server
