// The persistence interface of digmapd: sites, flights (raw layers as tiles), detections,
// labels and models. Implementations: SQLite (sqlite_store.h; on ":memory:" for tests).
// Thread-safe. Ids of sites, flights and models are never reused, not even after deletion.
// A stored value that cannot be decoded is DATA_LOSS naming the flight (and layer,
// detection or model) it belongs to.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/input_format.h"
#include "core/common/object_class.h"
#include "core/grid/raster.h"
#include "core/grid/site_grid.h"
#include "core/objects/detection.h"

namespace digmap::server {

// A vehicle type known to a site: used for parking footprints and path inflation.
struct VehicleProfile {
  std::string name;                               // "dump_truck_10t"
  ObjectClass object_class = ObjectClass::kDumpTruck;
  double length_m = 8.0;
  double width_m = 2.5;
  double margin_m = 0.5;
  double max_slope_deg = 15.0;
};

struct SiteRecord {
  std::int64_t id = 0;  // assigned by the store, never reused
  std::string name;     // unique
  SiteGrid grid;
  WorldPoint entrance;
  double entrance_yaw = 0.0;  // [rad]
  std::vector<VehicleProfile> vehicles;
  std::int64_t created_unix = 0;
};

enum class FlightState : int { kProcessing = 0, kReady = 1, kFailed = 2 };

struct FlightRecord {
  std::int64_t id = 0;  // Store::ReserveFlightId, never reused
  std::int64_t site_id = 0;
  std::string capture_time;  // ISO 8601 as given by the operator
  std::string content_hash;  // hex SHA-256 of the uploaded bytes (idempotency key)
  InputFormat format = InputFormat::kGeoTiff;
  FlightState state = FlightState::kReady;
  std::int64_t num_detections = 0;
  std::int64_t created_unix = 0;
  std::string error;  // for kFailed
};

// A flight with everything the pipeline produced, committed in one transaction.
struct FlightData {
  FlightRecord record;
  LayeredRaster layers;  // raw DEM layers + ground + height above ground (on the site grid)
  std::vector<Detection> detections;
  // Optional: layers of `layers` whose tiles were already encoded (EncodeLayerTiles, e.g.
  // while perception ran); the commit encodes the others. Must match the layer's contents.
  std::map<std::string, std::vector<std::vector<std::uint8_t>>> encoded_tiles;
  // The uploaded orthophoto's bytes (empty: none), kept so that surface labels drawn later
  // can train the site's surface model.
  std::vector<std::uint8_t> orthophoto;
};

// An API token's record. The token itself is never stored: only the hex SHA-256 of it
// (server/access.h makes tokens and hashes them). Revoked tokens are kept (revoked_unix > 0)
// so that `digmapd token list` shows them and auth stays on once a token ever existed.
struct TokenRecord {
  std::int64_t id = 0;  // assigned by the store, never reused
  std::string name;     // what the token is for ("truck 12"); may be empty
  std::string role;     // "admin" | "operator" | "vehicle" (validated by server/access.h)
  std::vector<std::int64_t> site_ids;  // the sites it may touch; empty for admin (global)
  std::string hash;                    // hex SHA-256 of the token, unique
  std::int64_t created_unix = 0;
  std::int64_t revoked_unix = 0;  // 0: active
};

// An operator's area label of a flight: the object of `object_class` inside `area` (world
// coordinates; validated by the caller, pipeline::ValidateAreaPolygon).
struct AreaLabelRecord {
  std::int64_t id = 0;  // assigned by the store, never reused
  std::int64_t flight_id = 0;
  ObjectClass object_class = ObjectClass::kNoise;
  std::vector<WorldPoint> area;
  std::int64_t created_unix = 0;
};

// A trained classifier.
struct ModelRecord {
  std::int64_t id = 0;
  std::int64_t site_id = 0;  // 0 = the global default model
  std::string description;
  std::vector<std::uint8_t> bytes;
  std::int64_t created_unix = 0;
  // The score its training measured (EncodeModelEvaluation, server/model_provider.h); empty
  // when none was measured (the default model, an import).
  std::string evaluation;
};

// What Store::Backup wrote and found in the copy.
struct BackupInfo {
  std::int64_t bytes = 0;   // the copy's file size
  std::int64_t pages = 0;   // database pages copied
  std::int64_t sites = 0;   // rows in the copy
  std::int64_t flights = 0;
  std::string quick_check;  // "ok"
  double seconds = 0.0;     // copy and check
};

class Store {
 public:
  virtual ~Store() = default;

  // ALREADY_EXISTS when the name is taken; INVALID_ARGUMENT for a bad grid.
  [[nodiscard]] virtual absl::StatusOr<SiteRecord> CreateSite(SiteRecord site) = 0;
  // NOT_FOUND for an unknown id.
  [[nodiscard]] virtual absl::StatusOr<SiteRecord> GetSite(std::int64_t site_id) = 0;
  [[nodiscard]] virtual absl::StatusOr<std::vector<SiteRecord>> ListSites() = 0;
  // Deletes the site and all of its flights, detections and models. NOT_FOUND if unknown.
  [[nodiscard]] virtual absl::Status DeleteSite(std::int64_t site_id) = 0;

  // The flight of `site_id` with this content hash, if any (idempotent uploads).
  [[nodiscard]] virtual absl::StatusOr<std::optional<FlightRecord>> FindFlightByHash(
      std::int64_t site_id, const std::string& content_hash) = 0;
  // An id for a flight about to be committed: never the id of a committed or deleted
  // flight, nor one this store object handed out before. (An id reserved but never
  // committed may be handed out again after a restart: nobody saw it.)
  [[nodiscard]] virtual absl::StatusOr<std::int64_t> ReserveFlightId() = 0;
  // Stores the flight, its layers (as compressed tiles) and detections atomically: when this
  // returns OK all of it is durable; on any error or crash none of it is visible.
  // `flight.record.id` is a reserved id (0: the store reserves one). Returns the record as
  // stored. ALREADY_EXISTS for a repeated content hash; NOT_FOUND for an unknown site.
  [[nodiscard]] virtual absl::StatusOr<FlightRecord> CommitFlight(const FlightData& flight) = 0;
  [[nodiscard]] virtual absl::StatusOr<FlightRecord> GetFlight(std::int64_t flight_id) = 0;
  // Flights of a site ordered by capture time, then id.
  [[nodiscard]] virtual absl::StatusOr<std::vector<FlightRecord>> ListFlights(
      std::int64_t site_id) = 0;
  // Named layers of a flight (all when `names` is empty). NOT_FOUND for unknown flight/layer.
  [[nodiscard]] virtual absl::StatusOr<LayeredRaster> LoadLayers(
      std::int64_t flight_id, const std::vector<std::string>& names = {}) = 0;
  [[nodiscard]] virtual absl::StatusOr<std::vector<Detection>> LoadDetections(
      std::int64_t flight_id) = 0;
  [[nodiscard]] virtual absl::Status DeleteFlight(std::int64_t flight_id) = 0;

  // Operator labels: the true class of detections of a flight. NOT_FOUND for unknown ids
  // (then nothing is written).
  [[nodiscard]] virtual absl::Status SetLabels(
      std::int64_t flight_id, const std::vector<std::pair<std::int64_t, ObjectClass>>& labels) = 0;
  [[nodiscard]] virtual absl::StatusOr<std::vector<std::pair<std::int64_t, ObjectClass>>> GetLabels(
      std::int64_t flight_id) = 0;

  // Area labels of a flight (deleted with it). AddAreaLabel assigns id and created_unix;
  // NOT_FOUND for an unknown flight. GetAreaLabels: by id, oldest first (none for an unknown
  // flight).
  [[nodiscard]] virtual absl::StatusOr<AreaLabelRecord> AddAreaLabel(AreaLabelRecord label) = 0;
  [[nodiscard]] virtual absl::StatusOr<std::vector<AreaLabelRecord>> GetAreaLabels(
      std::int64_t flight_id) = 0;

  [[nodiscard]] virtual absl::StatusOr<ModelRecord> SaveModel(ModelRecord model) = 0;
  // The model SetActiveModel made the site's; without one, the newest model of the site,
  // else the newest global one; NOT_FOUND when none.
  [[nodiscard]] virtual absl::StatusOr<ModelRecord> LoadActiveModel(std::int64_t site_id) = 0;
  // The site's own models and the global ones (site 0), by id, bytes cleared.
  [[nodiscard]] virtual absl::StatusOr<std::vector<ModelRecord>> ListModels(
      std::int64_t site_id) = 0;
  // One model with its bytes. NOT_FOUND for an unknown id.
  [[nodiscard]] virtual absl::StatusOr<ModelRecord> GetModel(std::int64_t model_id) = 0;
  // Makes `model_id` the site's active model and, in the same statement, records that the
  // site's stored detections are to be re-classified with it (PendingReclassification):
  // after a crash the marker says that the work is not done. NOT_FOUND for an unknown site
  // or model.
  [[nodiscard]] virtual absl::Status SetActiveModel(std::int64_t site_id,
                                                    std::int64_t model_id) = 0;
  // The model the site's stored detections are still to be re-classified with; 0: none.
  [[nodiscard]] virtual absl::StatusOr<std::int64_t> PendingReclassification(
      std::int64_t site_id) = 0;
  // Clears the marker when it still names `model_id` (a newer activation keeps its own).
  [[nodiscard]] virtual absl::Status FinishReclassification(std::int64_t site_id,
                                                            std::int64_t model_id) = 0;
  // Rewrites the class, confidence and probabilities of stored detections of a flight (by
  // id; cells, boxes and labels untouched) in one transaction: all or none. NOT_FOUND for an
  // unknown flight or detection id.
  [[nodiscard]] virtual absl::Status UpdateDetectionClasses(
      std::int64_t flight_id, const std::vector<Detection>& detections) = 0;

  // Replaces every stored detection of a flight (and its detection count) in one
  // transaction: all or none. FAILED_PRECONDITION when any detection of the flight is
  // labelled (a label names a detection id, whose cells must keep their meaning; nothing is
  // written); NOT_FOUND for an unknown flight; INVALID_ARGUMENT for a repeated id.
  [[nodiscard]] virtual absl::Status ReplaceDetections(
      std::int64_t flight_id, const std::vector<Detection>& detections) = 0;

  // The orthophoto uploaded with a flight; nullopt when it had none. NOT_FOUND for an
  // unknown flight.
  [[nodiscard]] virtual absl::StatusOr<std::optional<std::vector<std::uint8_t>>> LoadOrthophoto(
      std::int64_t flight_id) = 0;
  // Whether a flight has a stored orthophoto, without reading it. NOT_FOUND as above.
  [[nodiscard]] virtual absl::StatusOr<bool> HasOrthophoto(std::int64_t flight_id) = 0;
  // Replaces (or adds) layer `name` of a committed flight, atomically. NOT_FOUND for an
  // unknown flight; INVALID_ARGUMENT when the layer does not match the site grid.
  [[nodiscard]] virtual absl::Status ReplaceFlightLayer(std::int64_t flight_id,
                                                        const std::string& name,
                                                        const Layer& layer) = 0;
  // Operator labels of a flight's orthophoto: a surface class index per cell (NaN:
  // unlabelled) on the site grid, replacing earlier ones; null removes them. Errors as
  // ReplaceFlightLayer. LoadSurfaceLabels: nullopt when there are none.
  [[nodiscard]] virtual absl::Status SetSurfaceLabels(std::int64_t flight_id,
                                                      const Layer* labels) = 0;
  [[nodiscard]] virtual absl::StatusOr<std::optional<Layer>> LoadSurfaceLabels(
      std::int64_t flight_id) = 0;
  // A site's surface (colour+depth) models; the newest is active. NOT_FOUND when saving for
  // an unknown site; nullopt when the site has none (the default model applies).
  [[nodiscard]] virtual absl::StatusOr<ModelRecord> SaveSurfaceModel(ModelRecord model) = 0;
  [[nodiscard]] virtual absl::StatusOr<std::optional<ModelRecord>> LoadSurfaceModel(
      std::int64_t site_id) = 0;

  // The sparse node map imported for a site (the paper's text format), replacing the one
  // derived from its semantic regions; nullopt when none was imported.
  [[nodiscard]] virtual absl::Status SaveSparseMap(std::int64_t site_id, const std::string& text) = 0;
  [[nodiscard]] virtual absl::StatusOr<std::optional<std::string>> LoadSparseMap(
      std::int64_t site_id) = 0;

  // API tokens. CreateToken assigns id and created_unix (ALREADY_EXISTS for a repeated
  // hash); ListTokens returns every token, revoked ones too, by id; RevokeToken marks one
  // revoked (NOT_FOUND for an unknown id, FAILED_PRECONDITION when already revoked).
  [[nodiscard]] virtual absl::StatusOr<TokenRecord> CreateToken(TokenRecord token) = 0;
  [[nodiscard]] virtual absl::StatusOr<std::vector<TokenRecord>> ListTokens() = 0;
  [[nodiscard]] virtual absl::Status RevokeToken(std::int64_t token_id) = 0;

  // Runs the store's integrity check. DATA_LOSS when it fails.
  [[nodiscard]] virtual absl::Status Check() = 0;

  // Copies the whole store, online, into a new database file at `dest_path` (SQLite's
  // backup API from a reader connection: one consistent snapshot, writers go on), then
  // opens the copy read-only and checks it (quick_check, counts). UNAVAILABLE when the copy
  // cannot be written (disk full, I/O), DATA_LOSS when the copy fails its check; the file
  // is then left for the caller to remove.
  [[nodiscard]] virtual absl::StatusOr<BackupInfo> Backup(const std::string& dest_path) = 0;
};

}  // namespace digmap::server
