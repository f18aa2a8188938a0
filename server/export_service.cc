// ExportService: request -> core layers -> core/export encoders -> chunked stream.
#include "server/export_service.h"

#include <algorithm>
#include <deque>
#include <cctype>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/common/status_macros.h"
#include "core/export/feature_writer.h"
#include "core/export/geotiff_writer.h"
#include "core/export/nav2_map.h"
#include "core/export/window.h"
#include "core/grid/raster.h"
#include "core/sitemap/latest_flight.h"
#include "server/convert.h"
#include "server/semantic_map_service.h"
#include "server/status_util.h"

namespace digmap::server {
namespace {

struct ExportFile {
  std::string name;
  std::string media_type;
  std::vector<std::uint8_t> bytes;
};

constexpr char kGeoTiffType[] = "image/tiff; application=geotiff";
constexpr char kCogType[] = "image/tiff; application=geotiff; profile=cloud-optimized";


// Letters, digits, '-', '_', '.' (not leading), at most 64: safe in any file system and URL.
absl::Status CheckName(const std::string& name) {
  if (name.size() > 64) return absl::InvalidArgumentError("name: at most 64 characters");
  const bool ok = std::all_of(name.begin(), name.end(), [](unsigned char c) {
    return std::isalnum(c) || c == '-' || c == '_' || c == '.';
  });
  if (!ok || (!name.empty() && name.front() == '.')) {
    return absl::InvalidArgumentError(
        "name: only letters, digits, '-', '_' and '.' (not first) are allowed");
  }
  return absl::OkStatus();
}

// A user-defined name (a vehicle's) as a file-name part.
std::string Slug(std::string_view text) {
  std::string out;
  for (unsigned char c : text.substr(0, 32)) {
    out += (std::isalnum(c) || c == '-' || c == '_') ? static_cast<char>(c) : '_';
  }
  return out;
}

absl::StatusOr<std::optional<exporting::CellWindow>> WindowOf(const v1::ExportWindow& w,
                                                              const SiteGrid& grid) {
  std::optional<exporting::CellWindow> window;
  switch (w.window_case()) {
    case v1::ExportWindow::kCells:
      window = exporting::CellWindow{w.cells().row(), w.cells().col(), w.cells().rows(),
                                     w.cells().cols()};
      break;
    case v1::ExportWindow::kBounds: {
      const auto& b = w.bounds();
      auto found = exporting::WindowFromBounds(grid, b.min_x(), b.min_y(), b.max_x(), b.max_y());
      if (!found.ok()) {
        return absl::InvalidArgumentError(absl::StrCat("window.bounds: ", found.status().message()));
      }
      window = *found;
      break;
    }
    case v1::ExportWindow::WINDOW_NOT_SET: return window;
  }
  if (auto g = exporting::WindowGrid(grid, *window); !g.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("window: ", g.status().message()));
  }
  return window;
}

std::int64_t CellsOf(const SiteGrid& grid, const std::optional<exporting::CellWindow>& w) {
  return w ? std::int64_t{w->rows} * w->cols : grid.num_cells();
}

absl::Status CheckSize(const SiteGrid& grid, const std::optional<exporting::CellWindow>& w,
                       std::size_t bands) {
  const std::int64_t values = CellsOf(grid, w) * static_cast<std::int64_t>(bands);
  if (values > kMaxExportValues) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "the export holds ", values, " values, more than the limit of ", kMaxExportValues,
        ": export a window, or one class at a time"));
  }
  return absl::OkStatus();
}

// The site's flight the request names: 0 = the latest. NOT_FOUND for a flight of another
// site; FAILED_PRECONDITION when the site has no processed flight.
absl::StatusOr<std::int64_t> FlightOf(const SiteSnapshot& snap, std::int64_t flight_id) {
  if (flight_id == 0) {
    if (!snap.latest) {
      return absl::FailedPreconditionError(
          absl::StrCat("site ", snap.site.id, " has no processed flight yet: upload one first"));
    }
    return snap.latest->flight_id;
  }
  for (const auto& f : snap.flights) {
    if (f.id == flight_id) return flight_id;
  }
  return absl::NotFoundError(
      absl::StrCat("flight ", flight_id, " is not a flight of site ", snap.site.id));
}

// Layers of the site's current map answer for its latest flight only.
absl::Status CheckCurrentMap(const SiteSnapshot& snap, std::int64_t f, const char* what) {
  if (f != 0 && (!snap.latest || snap.latest->flight_id != f)) {
    return absl::InvalidArgumentError(absl::StrCat(
        what, " come from the site's current map (its latest flight): leave flight_id 0"));
  }
  return absl::OkStatus();
}

absl::StatusOr<const Layer*> NeedLayer(const LayeredRaster& layers, std::string_view name,
                                       std::int64_t flight_id, const char* hint) {
  auto found = layers.Get(name);
  if (!found.ok()) {
    return absl::FailedPreconditionError(
        absl::StrCat("flight ", flight_id, " has no ", std::string(name), " layer", hint));
  }
  return *found;
}


// One export call: the request, its site's snapshot, the call's token.
class Exporter {
 public:
  Exporter(const SiteState& sites, SiteQueries& queries, const v1::ExportRequest& request,
           std::shared_ptr<const SiteSnapshot> snap, const CancelToken& cancel)
      : sites_(sites), queries_(queries), request_(request), snap_(std::move(snap)),
        cancel_(cancel) {}

  absl::StatusOr<std::vector<ExportFile>> Run() {
    switch (request_.kind_case()) {
      case v1::ExportRequest::kRaster: {
        DIGMAP_ASSIGN_OR_RETURN(ExportFile f, Raster());
        return std::vector<ExportFile>{std::move(f)};
      }
      case v1::ExportRequest::kVector: {
        DIGMAP_ASSIGN_OR_RETURN(ExportFile f, Vector());
        return std::vector<ExportFile>{std::move(f)};
      }
      case v1::ExportRequest::kNav2: return Nav2();
      case v1::ExportRequest::KIND_NOT_SET: break;
    }
    return absl::InvalidArgumentError("give one of raster, vector or nav2");
  }

 private:
  const SiteGrid& grid() const { return snap_->site.grid; }

  // `name` if the request gave none: "site<ID>_<suffix>".
  std::string Stem(std::string_view suffix) const {
    return request_.name().empty() ? absl::StrCat("site", snap_->site.id, "_", std::string(suffix))
                                   : request_.name();
  }

  absl::Status LoadFlight() {
    DIGMAP_ASSIGN_OR_RETURN(flight_id_, FlightOf(*snap_, request_.flight_id()));
    DIGMAP_ASSIGN_OR_RETURN(layers_, sites_.FlightLayers(flight_id_, {}));
    return absl::OkStatus();
  }

  absl::StatusOr<std::shared_ptr<const fuse::SemanticMap>> Map(const char* what) {
    DIGMAP_RETURN_IF_ERROR(CheckCurrentMap(*snap_, request_.flight_id(), what));
    DIGMAP_ASSIGN_OR_RETURN(auto found,
                            MapFor(sites_, request_.site_id(), request_.options(), cancel_));
    return found.second;
  }

  // The current map's costmap for the site's vehicle `name`, on a snapshot with a map.
  absl::StatusOr<std::shared_ptr<const plan::Costmap>> VehicleCostmap(const std::string& name,
                                                                      const char* what) {
    DIGMAP_RETURN_IF_ERROR(CheckCurrentMap(*snap_, request_.flight_id(), what));
    DIGMAP_ASSIGN_OR_RETURN(ready_, queries_.ReadySite(request_.site_id()));
    DIGMAP_ASSIGN_OR_RETURN(const VehicleProfile vehicle, SiteQueries::Vehicle(*ready_, name));
    vehicle_name_ = vehicle.name;
    return SiteQueries::Costmap(*ready_, vehicle, 0.0, cancel_);
  }

  absl::StatusOr<ExportFile> Raster() {
    const v1::RasterExport& r = request_.raster();
    exporting::GeoTiffOptions options;
    options.compress = r.compress().empty() ? "DEFLATE" : r.compress();
    options.cog = r.cog();
    DIGMAP_ASSIGN_OR_RETURN(options.window, WindowOf(request_.window(), grid()));
    DIGMAP_RETURN_IF_ERROR(options.Validate());
    ExportFile file{.name = "", .media_type = r.cog() ? kCogType : kGeoTiffType, .bytes = {}};
    std::deque<Layer> owned;              // layers made for this export (stable addresses)
    std::vector<const Layer*> bands;      // what is written
    std::vector<std::string> band_names;  // parallel to bands
    std::string suffix;
    options.overview_resampling = "AVERAGE";  // heights and potentials
    switch (r.layer()) {
      case v1::RASTER_LAYER_DEM: {
        DIGMAP_RETURN_IF_ERROR(LoadFlight());
        const bool three = layers_->Has(layers::kMax) && layers_->Has(layers::kMin) &&
                           layers_->Has(layers::kMean);
        DIGMAP_RETURN_IF_ERROR(CheckSize(grid(), options.window, three ? 3 : 1));
        DIGMAP_ASSIGN_OR_RETURN(file.bytes, exporting::EncodeDemGeoTiff(*layers_, options));
        file.name = Stem("dem") + ".tif";
        return file;
      }
      case v1::RASTER_LAYER_GROUND: {
        DIGMAP_RETURN_IF_ERROR(LoadFlight());
        DIGMAP_ASSIGN_OR_RETURN(const Layer* g, NeedLayer(*layers_, layers::kGround, flight_id_, ""));
        bands = {g};
        band_names = {"ground"};
        suffix = "ground";
        break;
      }
      case v1::RASTER_LAYER_HEIGHT_ABOVE_GROUND: {
        DIGMAP_RETURN_IF_ERROR(LoadFlight());
        DIGMAP_ASSIGN_OR_RETURN(Layer hag, sitemap::HeightAboveGround(*layers_));
        owned.push_back(std::move(hag));
        bands = {&owned.back()};
        band_names = {"height_above_ground"};
        suffix = "height_above_ground";
        break;
      }
      case v1::RASTER_LAYER_SURFACE_CLASSES: {
        DIGMAP_RETURN_IF_ERROR(LoadFlight());
        DIGMAP_ASSIGN_OR_RETURN(const Layer* s,
                                NeedLayer(*layers_, layers::kSurface, flight_id_,
                                          " (it was uploaded without an orthophoto)"));
        bands = {s};
        band_names = {"surface_class"};
        suffix = "surface_classes";
        options.overview_resampling = "NEAREST";  // class indices
        break;
      }
      case v1::RASTER_LAYER_FIELD: {
        DIGMAP_ASSIGN_OR_RETURN(auto map, Map("fields"));
        std::vector<ObjectClass> classes(kAllObjectClasses.begin(), kAllObjectClasses.end());
        suffix = "fields";
        if (r.object_class() != v1::OBJECT_CLASS_UNSPECIFIED) {
          DIGMAP_ASSIGN_OR_RETURN(const ObjectClass c, FromProto(r.object_class(), "object_class"));
          classes = {c};
          suffix = absl::StrCat("field_", std::string(ObjectClassName(c)));
        }
        DIGMAP_RETURN_IF_ERROR(CheckSize(grid(), options.window, classes.size()));
        for (ObjectClass c : classes) {
          owned.push_back(map->field(c).ToLayer());
          bands.push_back(&owned.back());
          band_names.emplace_back(ObjectClassName(c));
        }
        break;
      }
      case v1::RASTER_LAYER_COSTMAP: {
        DIGMAP_ASSIGN_OR_RETURN(auto costmap, VehicleCostmap(r.vehicle(), "costmaps"));
        owned.push_back(costmap->CostLayer(/*semantic=*/!r.obstacle_only()));
        bands = {&owned.back()};
        band_names = {r.obstacle_only() ? "obstacle_cost" : "cost"};
        suffix = absl::StrCat("costmap_", Slug(vehicle_name_));
        options.overview_resampling = "NEAREST";  // inf stays inf, not a mean with it
        break;
      }
      default:
        return absl::InvalidArgumentError(
            "raster.layer: one of DEM, GROUND, HEIGHT_ABOVE_GROUND, FIELD, COSTMAP, "
            "SURFACE_CLASSES");
    }
    DIGMAP_RETURN_IF_ERROR(CheckSize(grid(), options.window, bands.size()));
    DIGMAP_ASSIGN_OR_RETURN(file.bytes,
                            exporting::EncodeFloatGeoTiff(grid(), bands, band_names, options));
    file.name = Stem(suffix) + ".tif";
    return file;
  }

  absl::StatusOr<ExportFile> Vector() {
    const v1::VectorExport& v = request_.vector();
    exporting::VectorOptions options;
    options.format = v.format() == v1::VECTOR_FORMAT_GEOJSON ? exporting::VectorFormat::kGeoJson
                                                             : exporting::VectorFormat::kGeoPackage;
    for (const std::string& name : v.layers()) {
      const auto layer = exporting::FeatureLayerFromName(name);
      if (!layer) {
        std::vector<std::string> known;
        for (auto l : exporting::kAllFeatureLayers) {
          known.emplace_back(exporting::FeatureLayerName(l));
        }
        return absl::InvalidArgumentError(absl::StrCat(
            "vector.layers: unknown layer '", name.substr(0, 64), "' (one of ",
            absl::StrJoin(known, ", "), ")"));
      }
      options.layers.push_back(*layer);
    }
    DIGMAP_RETURN_IF_ERROR(options.Validate());
    if (v.paths_size() > 10) return absl::InvalidArgumentError("vector.paths: at most 10");
    auto wanted = [&](exporting::FeatureLayer l) {
      return options.layers.empty() ||
             std::find(options.layers.begin(), options.layers.end(), l) != options.layers.end();
    };
    exporting::FeatureSet features;
    features.grid = grid();
    std::vector<Detection> stored;  // a flight other than the latest
    if (wanted(exporting::FeatureLayer::kDetections) ||
        wanted(exporting::FeatureLayer::kDetectionBoxes)) {
      DIGMAP_ASSIGN_OR_RETURN(const std::int64_t flight, FlightOf(*snap_, request_.flight_id()));
      if (snap_->latest && flight == snap_->latest->flight_id) {
        features.detections = snap_->latest->detections;
      } else {
        DIGMAP_ASSIGN_OR_RETURN(FlightDetections found, sites_.Detections(flight));
        stored = std::move(found.detections);
        features.detections = stored;
      }
    }
    std::shared_ptr<const fuse::SemanticMap> map;
    if (wanted(exporting::FeatureLayer::kRegions)) {
      DIGMAP_ASSIGN_OR_RETURN(map, Map("regions"));
      features.regions = map->regions;
    }
    std::optional<ParkingReply> parking;
    if (wanted(exporting::FeatureLayer::kParkingPoses) ||
        wanted(exporting::FeatureLayer::kParkingFootprints)) {
      v1::SuggestParkingRequest query = v.parking();
      if (!v.has_parking()) query.set_k(5);
      query.set_site_id(request_.site_id());
      auto reply = queries_.SuggestParking(query, cancel_);
      // Asked for (a parking query or a parking layer named): its error is the answer. Part
      // of "all layers": a site without a goal still exports its other layers, with empty
      // parking layers.
      if (!reply.ok() && (v.has_parking() || !options.layers.empty())) return reply.status();
      if (reply.ok()) {
        parking = *std::move(reply);
        features.parking = parking->answer.result.poses;
        features.parking_class = parking->vehicle.object_class;
      }
    }
    std::vector<plan::PlannedPath> paths;
    if (wanted(exporting::FeatureLayer::kPaths)) {
      for (int i = 0; i < v.paths_size(); ++i) {
        v1::PlanPathRequest query = v.paths(i);
        query.set_site_id(request_.site_id());
        auto reply = queries_.PlanPath(query, cancel_);
        if (!reply.ok()) {
          return absl::Status(reply.status().code(),
                              absl::StrCat("vector.paths[", i, "]: ", reply.status().message()));
        }
        paths.push_back(std::move(reply->report.semantic));
        features.path_names.push_back(absl::StrCat("path_", i + 1));
      }
      features.paths = paths;
    }
    if (snap_->sparse_map) features.nodes = &snap_->sparse_map->map();
    ExportFile file;
    DIGMAP_ASSIGN_OR_RETURN(file.bytes, exporting::EncodeFeatures(features, options));
    if (options.format == exporting::VectorFormat::kGeoJson) {
      file.name = Stem(exporting::FeatureLayerName(options.layers.front())) + ".geojson";
      file.media_type = "application/geo+json";
    } else {
      file.name = Stem("features") + ".gpkg";
      file.media_type = "application/geopackage+sqlite3";
    }
    return file;
  }

  absl::StatusOr<std::vector<ExportFile>> Nav2() {
    const v1::Nav2Export& n = request_.nav2();
    exporting::OccupancyMap occupancy;
    exporting::Nav2MapOptions options;
    std::optional<exporting::Nav2Mask> mask;
    std::string suffix;
    switch (n.layer()) {
      case v1::NAV2_LAYER_UNSPECIFIED:
      case v1::NAV2_LAYER_OCCUPANCY: {
        DIGMAP_ASSIGN_OR_RETURN(auto costmap, VehicleCostmap(n.vehicle(), "nav2 maps"));
        DIGMAP_ASSIGN_OR_RETURN(occupancy, exporting::OccupancyFromCostmap(
                                               *costmap, &ready_->latest->elevation, n.inflated()));
        suffix = "occupancy";
        break;
      }
      case v1::NAV2_LAYER_KEEPOUT:
      case v1::NAV2_LAYER_SPEED: {
        DIGMAP_ASSIGN_OR_RETURN(auto map, Map("nav2 masks"));
        const bool keepout = n.layer() == v1::NAV2_LAYER_KEEPOUT;
        mask = keepout ? exporting::Nav2Mask::kKeepout : exporting::Nav2Mask::kSpeedPercent;
        if (keepout) {
          DIGMAP_ASSIGN_OR_RETURN(occupancy, exporting::KeepoutMask(*map));
        } else {
          DIGMAP_ASSIGN_OR_RETURN(occupancy, exporting::SpeedMask(*map));
        }
        options = exporting::Nav2MaskOptions(*mask);
        suffix = keepout ? "keepout_mask" : "speed_mask";
        break;
      }
      default: return absl::InvalidArgumentError("nav2.layer: OCCUPANCY, KEEPOUT or SPEED");
    }
    DIGMAP_ASSIGN_OR_RETURN(options.window, WindowOf(request_.window(), grid()));
    if (n.has_frame_origin()) {
      DIGMAP_ASSIGN_OR_RETURN(options.frame_origin,
                              FromProto(n.frame_origin(), "nav2.frame_origin"));
    }
    const std::string stem = Stem(suffix);
    DIGMAP_ASSIGN_OR_RETURN(exporting::Nav2MapFiles files,
                            exporting::EncodeNav2Map(occupancy, stem + ".pgm", options));
    std::vector<ExportFile> out;
    out.push_back({stem + ".yaml", "application/yaml",
                   std::vector<std::uint8_t>(files.yaml.begin(), files.yaml.end())});
    out.push_back({stem + ".pgm", "image/x-portable-graymap", std::move(files.pgm)});
    if (mask) {
      const std::string topic = *mask == exporting::Nav2Mask::kKeepout ? "keepout" : "speed";
      const std::string params = exporting::CostmapFilterInfoParams(
          *mask, absl::StrCat("/", topic, "_filter_mask"),
          absl::StrCat("/", topic, "_costmap_filter_info"));
      out.push_back({stem + "_filter_info.yaml", "application/yaml",
                     std::vector<std::uint8_t>(params.begin(), params.end())});
    }
    return out;
  }

  const SiteState& sites_;
  SiteQueries& queries_;
  const v1::ExportRequest& request_;
  std::shared_ptr<const SiteSnapshot> snap_;
  const CancelToken& cancel_;
  std::int64_t flight_id_ = 0;
  std::optional<LayeredRaster> layers_;              // LoadFlight
  std::shared_ptr<const SiteSnapshot> ready_;        // VehicleCostmap
  std::string vehicle_name_;                         // VehicleCostmap
};

// Streams `file` in chunks of at most kExportChunkBytes; CANCELLED when the client left.
absl::Status Send(const ExportFile& file, grpc::ServerContext* context,
                  grpc::ServerWriter<v1::ExportChunk>* writer) {
  std::size_t offset = 0;
  do {
    v1::ExportChunk chunk;
    if (offset == 0) {
      chunk.set_file_name(file.name);
      chunk.set_file_bytes(static_cast<std::int64_t>(file.bytes.size()));
      chunk.set_media_type(file.media_type);
    }
    const std::size_t n = std::min(kExportChunkBytes, file.bytes.size() - offset);
    chunk.set_data(reinterpret_cast<const char*>(file.bytes.data()) + offset, n);
    if (context->IsCancelled() || !writer->Write(chunk)) {
      return absl::CancelledError("the client went away during the export");
    }
    offset += n;
  } while (offset < file.bytes.size());
  return absl::OkStatus();
}

}  // namespace

grpc::Status ExportService::Export(grpc::ServerContext* context, const v1::ExportRequest* request,
                                   grpc::ServerWriter<v1::ExportChunk>* writer) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  const CallWatcher::Watch call = calls_.Begin(context);
  auto run = [&]() -> absl::Status {
    DIGMAP_RETURN_IF_ERROR(CheckName(request->name()));
    DIGMAP_ASSIGN_OR_RETURN(auto snap, sites_.Get(request->site_id()));
    DIGMAP_RETURN_IF_ERROR(Admit(memory_, "an export"));
    Exporter exporter(sites_, queries_, *request, std::move(snap), call.token());
    DIGMAP_ASSIGN_OR_RETURN(const std::vector<ExportFile> files, exporter.Run());
    for (const ExportFile& f : files) DIGMAP_RETURN_IF_ERROR(Send(f, context, writer));
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

}  // namespace digmap::server
