// digmap: command-line client of digmapd. Every RPC is a subcommand; --json prints the raw
// response as JSON, otherwise a human summary.
#include <google/protobuf/util/json_util.h>
#include <grpcpp/grpcpp.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "digmap/v1/detection.grpc.pb.h"
#include "digmap/v1/flight.grpc.pb.h"
#include "digmap/v1/query.grpc.pb.h"
#include "digmap/v1/reloc.grpc.pb.h"
#include "digmap/v1/semantic_map.grpc.pb.h"
#include "digmap/v1/server.grpc.pb.h"
#include "digmap/v1/site.grpc.pb.h"
#include "digmap/v1/surface.grpc.pb.h"
#include "grpc/health/v1/health.grpc.pb.h"

namespace {

namespace v1 = digmap::v1;

// Parsed "--key value" / "--key=value" options and positional arguments.
struct Args {
  std::map<std::string, std::string> opts;
  std::vector<std::string> pos;

  [[nodiscard]] bool Has(const std::string& k) const { return opts.count(k) > 0; }
  [[nodiscard]] std::string Get(const std::string& k, const std::string& def = "") const {
    auto it = opts.find(k);
    return it == opts.end() ? def : it->second;
  }
  [[nodiscard]] std::string Need(const std::string& k) const {
    auto it = opts.find(k);
    if (it == opts.end()) throw std::runtime_error("missing --" + k);
    return it->second;
  }
  [[nodiscard]] double Num(const std::string& k, double def) const {
    return Has(k) ? std::stod(Get(k)) : def;
  }
  [[nodiscard]] std::int64_t Int(const std::string& k) const { return std::stoll(Need(k)); }
};

// Flags that take no value.
const char* kSwitches[] = {"json", "help", "with-path", "compare", "detections"};

Args Parse(int argc, char** argv, int first) {
  Args a;
  for (int i = first; i < argc; ++i) {
    std::string s = argv[i];
    if (s.rfind("--", 0) == 0) {
      s = s.substr(2);
      if (auto eq = s.find('='); eq != std::string::npos) {
        a.opts[s.substr(0, eq)] = s.substr(eq + 1);
        continue;
      }
      bool is_switch = false;
      for (const char* sw : kSwitches) is_switch |= (s == sw);
      if (is_switch || i + 1 >= argc) {
        a.opts[s] = "1";
      } else {
        a.opts[s] = argv[++i];
      }
    } else {
      a.pos.push_back(s);
    }
  }
  return a;
}

std::pair<double, double> ParsePair(const std::string& s) {
  const auto comma = s.find(',');
  if (comma == std::string::npos) throw std::runtime_error("expected X,Y but got '" + s + "'");
  return {std::stod(s.substr(0, comma)), std::stod(s.substr(comma + 1))};
}

v1::ObjectClass ParseClass(const std::string& name) {
  std::string upper = "OBJECT_CLASS_";
  for (char c : name) upper += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  v1::ObjectClass c;
  if (!v1::ObjectClass_Parse(upper, &c) || c == v1::OBJECT_CLASS_UNSPECIFIED) {
    throw std::runtime_error("unknown class '" + name + "'");
  }
  return c;
}

std::string ClassName(v1::ObjectClass c) {
  std::string n = v1::ObjectClass_Name(c);
  if (n.rfind("OBJECT_CLASS_", 0) == 0) n = n.substr(13);
  for (auto& ch : n) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return n;
}

class Client {
 public:
  explicit Client(const Args& args) : args_(args) {
    grpc::ChannelArguments ch;
    ch.SetMaxReceiveMessageSize(256 << 20);
    channel_ = grpc::CreateCustomChannel(args.Get("server", "127.0.0.1:50051"),
                                         grpc::InsecureChannelCredentials(), ch);
    timeout_s_ = args.Num("timeout", 600);
  }

  std::unique_ptr<grpc::ClientContext> Ctx() const {
    auto ctx = std::make_unique<grpc::ClientContext>();
    ctx->set_deadline(std::chrono::system_clock::now() +
                      std::chrono::milliseconds(static_cast<long>(timeout_s_ * 1000)));
    return ctx;
  }
  std::shared_ptr<grpc::Channel> channel() const { return channel_; }
  bool json() const { return args_.Has("json"); }

  // Prints the message as JSON (with --json) or runs `human`. Returns the exit code.
  int Print(const grpc::Status& st, const google::protobuf::Message& msg,
            const std::function<void()>& human) const {
    if (!st.ok()) {
      std::fprintf(stderr, "error: %s: %s\n", StatusName(st.error_code()),
                   st.error_message().c_str());
      return 1;
    }
    if (json()) {
      std::string out;
      google::protobuf::util::JsonPrintOptions opts;
      opts.add_whitespace = true;
      opts.preserve_proto_field_names = true;
      (void)google::protobuf::util::MessageToJsonString(msg, &out, opts);
      std::cout << out;
    } else {
      human();
    }
    return 0;
  }

  static const char* StatusName(grpc::StatusCode c) {
    static const char* names[] = {"OK", "CANCELLED", "UNKNOWN", "INVALID_ARGUMENT",
                                  "DEADLINE_EXCEEDED", "NOT_FOUND", "ALREADY_EXISTS",
                                  "PERMISSION_DENIED", "RESOURCE_EXHAUSTED",
                                  "FAILED_PRECONDITION", "ABORTED", "OUT_OF_RANGE",
                                  "UNIMPLEMENTED", "INTERNAL", "UNAVAILABLE", "DATA_LOSS",
                                  "UNAUTHENTICATED"};
    const int i = static_cast<int>(c);
    return i >= 0 && i < 17 ? names[i] : "?";
  }

 private:
  const Args& args_;
  std::shared_ptr<grpc::Channel> channel_;
  double timeout_s_ = 600;
};

void PrintSite(const v1::Site& s) {
  std::printf("site %lld '%s': %s, origin (%.3f, %.3f), %d x %d cells of %.3f m, %d flights\n",
              static_cast<long long>(s.id()), s.name().c_str(), s.grid().crs().c_str(),
              s.grid().origin_x(), s.grid().origin_y(), s.grid().rows(), s.grid().cols(),
              s.grid().cell_size(), s.num_flights());
}

void PrintFlight(const v1::Flight& f) {
  std::printf("flight %lld (site %lld) %s %s: %lld detections, hash %.12s\n",
              static_cast<long long>(f.id()), static_cast<long long>(f.site_id()),
              f.capture_time().c_str(), v1::FlightState_Name(f.state()).c_str(),
              static_cast<long long>(f.num_detections()), f.content_hash().c_str());
}

void PrintPath(const char* label, const v1::PathResult& p) {
  std::printf("%s: %zu points, length %.1f m, cost %.1f, %.1f%% in frequently occupied areas, "
              "%.1f%% on site roads, %lld expansions, %.1f ms\n",
              label, static_cast<std::size_t>(p.points_size()), p.length_m(), p.cost(),
              100.0 * p.occupied_share(), 100.0 * p.road_share(),
              static_cast<long long>(p.expansions()), p.plan_ms());
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

v1::FlightFormat FormatOf(const std::string& path, const std::string& given) {
  std::string f = given;
  if (f.empty()) {
    const auto dot = path.rfind('.');
    f = dot == std::string::npos ? "" : path.substr(dot + 1);
  }
  if (f == "tif" || f == "tiff" || f == "geotiff") return v1::FLIGHT_FORMAT_GEOTIFF;
  if (f == "pcd") return v1::FLIGHT_FORMAT_PCD;
  if (f == "ply") return v1::FLIGHT_FORMAT_PLY;
  if (f == "las") return v1::FLIGHT_FORMAT_LAS;
  throw std::runtime_error("unknown format '" + f + "' (use --format geotiff|pcd|ply|las)");
}

int Upload(const Client& c, const Args& a) {
  const std::string file = ReadFile(a.Need("file"));
  const std::string ortho = a.Has("ortho") ? ReadFile(a.Get("ortho")) : "";
  auto stub = v1::FlightService::NewStub(c.channel());
  const std::int64_t site_id = a.Int("site");

  // Progress of the server-side stages, from WatchUploads, on a second thread.
  std::atomic<bool> finished{false};
  grpc::ClientContext watch_ctx;
  std::thread watcher;
  const bool show = !c.json() && isatty(fileno(stderr));
  if (show) {
    watcher = std::thread([&] {
      v1::WatchUploadsRequest req;
      req.set_site_id(site_id);
      auto reader = stub->WatchUploads(&watch_ctx, req);
      v1::UploadProgress p;
      while (!finished && reader->Read(&p)) {
        const int width = 30, filled = static_cast<int>(p.fraction() * width);
        std::fprintf(stderr, "\r[%s%s] %3.0f%% %-12s", std::string(filled, '#').c_str(),
                     std::string(width - filled, '.').c_str(), 100 * p.fraction(),
                     p.message().c_str());
      }
    });
  }
  v1::UploadFlightResponse resp;
  auto ctx = c.Ctx();
  auto writer = stub->UploadFlight(ctx.get(), &resp);
  v1::UploadFlightRequest msg;
  auto* h = msg.mutable_header();
  h->set_site_id(site_id);
  h->set_capture_time(a.Get("time", "unknown"));
  h->set_format(FormatOf(a.Need("file"), a.Get("format")));
  h->set_total_bytes(static_cast<std::int64_t>(file.size()));
  h->set_ortho_bytes(static_cast<std::int64_t>(ortho.size()));
  bool ok = writer->Write(msg);
  constexpr std::size_t kChunk = 1 << 20;
  for (std::size_t off = 0; ok && off < file.size(); off += kChunk) {
    msg.set_chunk(file.substr(off, kChunk));
    ok = writer->Write(msg);
  }
  for (std::size_t off = 0; ok && off < ortho.size(); off += kChunk) {
    msg.set_ortho_chunk(ortho.substr(off, kChunk));
    ok = writer->Write(msg);
  }
  writer->WritesDone();
  const grpc::Status st = writer->Finish();
  finished = true;
  if (watcher.joinable()) {
    watch_ctx.TryCancel();
    watcher.join();
    std::fprintf(stderr, "\n");
  }
  return c.Print(st, resp, [&] {
    PrintFlight(resp.flight());
    std::printf("%s in %.2f s\n", resp.duplicate() ? "already stored (duplicate)" : "processed",
                resp.processing_seconds());
  });
}

int Usage() {
  std::printf(
      "usage: digmap [--server HOST:PORT] [--json] [--timeout S] COMMAND ...\n"
      "  health | info\n"
      "  site create --name N --origin X,Y (--size-m W,H | --rows R --cols C) [--cell 0.25]\n"
      "              [--crs EPSG:6691] [--entrance X,Y,YAW]\n"
      "  site list | site get ID | site delete ID\n"
      "  upload --site ID --file F [--time ISO] [--format geotiff|pcd|ply|las] [--ortho F]\n"
      "  flights --site ID | flight get ID | flight delete ID\n"
      "  detections --flight ID [--class C] [--min-confidence P]\n"
      "  label --flight ID DET=CLASS ...\n"
      "  train --site ID | model --site ID\n"
      "  surface label --flight ID [--raster FILE] [CLASS=X,Y;X,Y;X,Y ...]\n"
      "  surface train --site ID | surface model --site ID\n"
      "  map --site ID [--window N] [--half-life D] [--threshold T]\n"
      "  render --site ID --out FILE.png [--detections] [--window N]\n"
      "  park --site ID [--vehicle dump_truck] [--k 3] [--target X,Y] [--with-path]\n"
      "  path --site ID --from X,Y --to X,Y [--vehicle V] [--semantic-weight W] [--compare]\n"
      "  sparse-map get|export --site ID | sparse-map import --site ID --file F\n"
      "  reloc start --site ID | reloc observe --session S [--left CAT:D] [--right CAT:D]\n"
      "        [--odom F,L,YAW] | reloc end --session S\n");
  return 2;
}

int Run(int argc, char** argv) {
  // Global options come before the command.
  int i = 1;
  Args global;
  while (i < argc && std::string(argv[i]).rfind("--", 0) == 0) {
    std::string s = argv[i] + 2;
    if (auto eq = s.find('='); eq != std::string::npos) {
      global.opts[s.substr(0, eq)] = s.substr(eq + 1);
    } else if (s == "json" || s == "help") {
      global.opts[s] = "1";
    } else if (i + 1 < argc) {
      global.opts[s] = argv[++i];
    }
    ++i;
  }
  if (i >= argc || global.Has("help")) return Usage();
  const std::string cmd = argv[i++];
  Args a = Parse(argc, argv, i);
  for (const auto& [k, v] : global.opts) a.opts.emplace(k, v);
  const Client c(a);
  const std::string sub = a.pos.empty() ? "" : a.pos[0];

  if (cmd == "health") {
    auto stub = grpc::health::v1::Health::NewStub(c.channel());
    grpc::health::v1::HealthCheckResponse resp;
    auto st = stub->Check(c.Ctx().get(), {}, &resp);
    return c.Print(st, resp, [&] {
      std::printf("%s\n", grpc::health::v1::HealthCheckResponse::ServingStatus_Name(resp.status()).c_str());
    });
  }
  if (cmd == "info") {
    auto stub = v1::ServerInfo::NewStub(c.channel());
    v1::GetServerInfoResponse resp;
    auto st = stub->GetServerInfo(c.Ctx().get(), {}, &resp);
    return c.Print(st, resp, [&] {
      std::printf("digmapd %s, up %lld s, data dir %s\n", resp.version().c_str(),
                  static_cast<long long>(resp.uptime_seconds()), resp.data_dir().c_str());
    });
  }
  if (cmd == "site") {
    auto stub = v1::SiteService::NewStub(c.channel());
    if (sub == "create") {
      v1::CreateSiteRequest req;
      req.set_name(a.Need("name"));
      auto* g = req.mutable_grid();
      g->set_crs(a.Get("crs", "EPSG:6691"));
      const auto [ox, oy] = ParsePair(a.Need("origin"));
      g->set_origin_x(ox);
      g->set_origin_y(oy);
      g->set_cell_size(a.Num("cell", 0.25));
      if (a.Has("size-m")) {
        const auto [w, h] = ParsePair(a.Get("size-m"));
        g->set_cols(static_cast<int>(std::lround(w / g->cell_size())));
        g->set_rows(static_cast<int>(std::lround(h / g->cell_size())));
      } else {
        g->set_rows(static_cast<int>(a.Int("rows")));
        g->set_cols(static_cast<int>(a.Int("cols")));
      }
      if (a.Has("entrance")) {
        std::stringstream ss(a.Get("entrance"));
        std::string x, y, yaw;
        std::getline(ss, x, ',');
        std::getline(ss, y, ',');
        std::getline(ss, yaw, ',');
        req.mutable_entrance()->set_x(std::stod(x));
        req.mutable_entrance()->set_y(std::stod(y));
        req.mutable_entrance()->set_yaw(yaw.empty() ? 0.0 : std::stod(yaw));
      }
      v1::Site resp;
      auto st = stub->CreateSite(c.Ctx().get(), req, &resp);
      return c.Print(st, resp, [&] { PrintSite(resp); });
    }
    if (sub == "list") {
      v1::ListSitesResponse resp;
      auto st = stub->ListSites(c.Ctx().get(), {}, &resp);
      return c.Print(st, resp, [&] {
        for (const auto& s : resp.sites()) PrintSite(s);
      });
    }
    if ((sub == "get" || sub == "delete") && a.pos.size() >= 2) {
      const std::int64_t id = std::stoll(a.pos[1]);
      if (sub == "get") {
        v1::GetSiteRequest req;
        req.set_site_id(id);
        v1::Site resp;
        auto st = stub->GetSite(c.Ctx().get(), req, &resp);
        return c.Print(st, resp, [&] { PrintSite(resp); });
      }
      v1::DeleteSiteRequest req;
      req.set_site_id(id);
      v1::DeleteSiteResponse resp;
      auto st = stub->DeleteSite(c.Ctx().get(), req, &resp);
      return c.Print(st, resp, [&] { std::printf("deleted site %lld\n", static_cast<long long>(id)); });
    }
    return Usage();
  }
  if (cmd == "upload") return Upload(c, a);
  if (cmd == "flights" || cmd == "flight") {
    auto stub = v1::FlightService::NewStub(c.channel());
    if (cmd == "flights") {
      v1::ListFlightsRequest req;
      req.set_site_id(a.Int("site"));
      v1::ListFlightsResponse resp;
      auto st = stub->ListFlights(c.Ctx().get(), req, &resp);
      return c.Print(st, resp, [&] {
        for (const auto& f : resp.flights()) PrintFlight(f);
      });
    }
    if (a.pos.size() < 2) return Usage();
    const std::int64_t id = std::stoll(a.pos[1]);
    if (sub == "get") {
      v1::GetFlightRequest req;
      req.set_flight_id(id);
      v1::Flight resp;
      auto st = stub->GetFlight(c.Ctx().get(), req, &resp);
      return c.Print(st, resp, [&] { PrintFlight(resp); });
    }
    if (sub == "delete") {
      v1::DeleteFlightRequest req;
      req.set_flight_id(id);
      v1::DeleteFlightResponse resp;
      auto st = stub->DeleteFlight(c.Ctx().get(), req, &resp);
      return c.Print(st, resp, [&] { std::printf("deleted flight %lld\n", static_cast<long long>(id)); });
    }
    return Usage();
  }
  if (cmd == "detections" || cmd == "label" || cmd == "train" || cmd == "model") {
    auto stub = v1::DetectionService::NewStub(c.channel());
    if (cmd == "detections") {
      v1::ListDetectionsRequest req;
      req.set_flight_id(a.Int("flight"));
      if (a.Has("class")) req.add_classes(ParseClass(a.Get("class")));
      req.set_min_confidence(static_cast<float>(a.Num("min-confidence", 0)));
      v1::ListDetectionsResponse resp;
      auto st = stub->ListDetections(c.Ctx().get(), req, &resp);
      return c.Print(st, resp, [&] {
        for (const auto& d : resp.detections()) {
          std::printf("%4lld %-22s %.2f  at (%.2f, %.2f)  %.1f x %.1f m, %.2f m high\n",
                      static_cast<long long>(d.id()), ClassName(d.object_class()).c_str(),
                      d.confidence(), d.box().center().x(), d.box().center().y(), d.box().length(),
                      d.box().width(), d.max_height());
        }
      });
    }
    if (cmd == "label") {
      v1::LabelDetectionsRequest req;
      req.set_flight_id(a.Int("flight"));
      for (const auto& p : a.pos) {
        const auto eq = p.find('=');
        if (eq == std::string::npos) throw std::runtime_error("labels are DET=CLASS, got " + p);
        auto* l = req.add_labels();
        l->set_detection_id(std::stoll(p.substr(0, eq)));
        l->set_object_class(ParseClass(p.substr(eq + 1)));
      }
      v1::LabelDetectionsResponse resp;
      auto st = stub->LabelDetections(c.Ctx().get(), req, &resp);
      return c.Print(st, resp, [&] { std::printf("labelled %d detections\n", resp.labelled()); });
    }
    v1::ModelInfo resp;
    grpc::Status st;
    if (cmd == "train") {
      v1::TrainClassifierRequest req;
      req.set_site_id(a.Int("site"));
      st = stub->TrainClassifier(c.Ctx().get(), req, &resp);
    } else {
      v1::GetModelInfoRequest req;
      req.set_site_id(a.Int("site"));
      st = stub->GetModelInfo(c.Ctx().get(), req, &resp);
    }
    return c.Print(st, resp, [&] {
      std::printf("model %lld (site %lld): %s, mean IoU %.3f\n",
                  static_cast<long long>(resp.model_id()), static_cast<long long>(resp.site_id()),
                  resp.description().c_str(), resp.mean_iou());
    });
  }
  if (cmd == "surface") {
    auto stub = v1::SurfaceService::NewStub(c.channel());
    const std::string sub = a.pos.empty() ? "" : a.pos[0];
    if (sub == "label") {
      // Regions as CLASS=X,Y;X,Y;X,Y (world coordinates); a raster file: one byte per cell.
      v1::LabelSurfaceRequest req;
      req.set_flight_id(a.Int("flight"));
      if (a.Has("raster")) req.set_raster(ReadFile(a.Get("raster")));
      for (std::size_t k = 1; k < a.pos.size(); ++k) {
        const std::string& p = a.pos[k];
        const auto eq = p.find('=');
        if (eq == std::string::npos)
          throw std::runtime_error("regions are CLASS=X,Y;X,Y;..., got " + p);
        auto* r = req.add_regions();
        r->set_surface_class(p.substr(0, eq));
        std::size_t start = eq + 1;
        while (start <= p.size()) {
          const std::size_t end = std::min(p.find(';', start), p.size());
          const auto [x, y] = ParsePair(p.substr(start, end - start));
          auto* v = r->mutable_polygon()->add_vertices();
          v->set_x(x);
          v->set_y(y);
          start = end + 1;
        }
      }
      v1::LabelSurfaceResponse resp;
      auto st = stub->LabelSurface(c.Ctx().get(), req, &resp);
      return c.Print(st, resp, [&] {
        std::printf("labelled %lld cells\n", static_cast<long long>(resp.labelled_cells()));
      });
    }
    if (sub != "train" && sub != "model") return Usage();
    v1::SurfaceModelInfo resp;
    grpc::Status st;
    if (sub == "train") {
      v1::TrainSurfaceClassifierRequest req;
      req.set_site_id(a.Int("site"));
      st = stub->TrainSurfaceClassifier(c.Ctx().get(), req, &resp);
    } else {
      v1::GetSurfaceModelInfoRequest req;
      req.set_site_id(a.Int("site"));
      st = stub->GetSurfaceModelInfo(c.Ctx().get(), req, &resp);
    }
    return c.Print(st, resp, [&] {
      std::printf("surface model of site %lld (%s): %s; %lld trained cells\n",
                  static_cast<long long>(resp.site_id()), resp.site_model() ? "site" : "default",
                  resp.description().c_str(), static_cast<long long>(resp.trained_cells()));
    });
  }
  if (cmd == "map" || cmd == "render") {
    auto stub = v1::SemanticMapService::NewStub(c.channel());
    v1::FusionOptions opts;
    opts.set_window_days(static_cast<int>(a.Num("window", 0)));
    opts.set_half_life_days(a.Num("half-life", 0));
    opts.set_region_threshold(static_cast<float>(a.Num("threshold", 0)));
    if (cmd == "map") {
      v1::GetSemanticMapRequest req;
      req.set_site_id(a.Int("site"));
      *req.mutable_options() = opts;
      v1::GetSemanticMapResponse resp;
      auto st = stub->GetSemanticMap(c.Ctx().get(), req, &resp);
      return c.Print(st, resp, [&] {
        std::printf("%d days fused, %d regions\n", resp.days_used(), resp.regions_size());
        for (const auto& r : resp.regions()) {
          std::printf("  %-22s %8.1f m2  mean %.2f  max %.2f  seen on %d days\n",
                      ClassName(r.object_class()).c_str(), r.area_m2(), r.mean_potential(),
                      r.max_potential(), r.days_observed());
        }
      });
    }
    v1::RenderMapRequest req;
    req.set_site_id(a.Int("site"));
    *req.mutable_options() = opts;
    req.set_with_detections(a.Has("detections"));
    v1::RenderMapResponse resp;
    auto st = stub->RenderMap(c.Ctx().get(), req, &resp);
    if (st.ok()) {
      std::ofstream(a.Need("out"), std::ios::binary) << resp.png();
    }
    return c.Print(st, v1::RenderMapResponse(), [&] {
      std::printf("wrote %s (%d x %d)\n", a.Need("out").c_str(), resp.width(), resp.height());
    });
  }
  if (cmd == "park" || cmd == "path") {
    auto stub = v1::QueryService::NewStub(c.channel());
    if (cmd == "park") {
      v1::SuggestParkingRequest req;
      req.set_site_id(a.Int("site"));
      req.set_vehicle(a.Get("vehicle", "dump_truck"));
      req.set_k(static_cast<int>(a.Num("k", 3)));
      req.set_with_path(a.Has("with-path"));
      if (a.Has("target")) {
        const auto [x, y] = ParsePair(a.Get("target"));
        req.mutable_target()->set_x(x);
        req.mutable_target()->set_y(y);
      }
      v1::SuggestParkingResponse resp;
      auto st = stub->SuggestParking(c.Ctx().get(), req, &resp);
      return c.Print(st, resp, [&] {
        if (resp.suggestions().empty()) std::printf("no parking spot: %s\n", resp.reason().c_str());
        for (const auto& s : resp.suggestions()) {
          std::printf("park at (%.2f, %.2f) heading %.0f deg: score %.3f, potential %.2f - %s\n",
                      s.pose().x(), s.pose().y(), s.pose().yaw() * 180.0 / M_PI, s.score(),
                      s.potential(), s.reason().c_str());
        }
        if (resp.has_path()) PrintPath("path", resp.path());
      });
    }
    v1::PlanPathRequest req;
    req.set_site_id(a.Int("site"));
    const auto [fx, fy] = ParsePair(a.Need("from"));
    const auto [tx, ty] = ParsePair(a.Need("to"));
    req.mutable_start()->set_x(fx);
    req.mutable_start()->set_y(fy);
    req.mutable_goal()->set_x(tx);
    req.mutable_goal()->set_y(ty);
    req.set_vehicle(a.Get("vehicle", "dump_truck"));
    req.set_semantic_weight(a.Num("semantic-weight", 1.0));
    req.set_compare_obstacle_only(a.Has("compare"));
    v1::PlanPathResponse resp;
    auto st = stub->PlanPath(c.Ctx().get(), req, &resp);
    return c.Print(st, resp, [&] {
      PrintPath("semantic path", resp.path());
      if (resp.has_obstacle_only()) PrintPath("obstacle-only path", resp.obstacle_only());
    });
  }
  if (cmd == "sparse-map" || cmd == "reloc") {
    auto stub = v1::RelocalizationService::NewStub(c.channel());
    if (cmd == "sparse-map") {
      if (sub == "import") {
        v1::ImportSparseMapRequest req;
        req.set_site_id(a.Int("site"));
        req.set_map_file(ReadFile(a.Need("file")));
        v1::SparseMap resp;
        auto st = stub->ImportSparseMap(c.Ctx().get(), req, &resp);
        return c.Print(st, resp, [&] { std::printf("imported %d nodes\n", resp.nodes_size()); });
      }
      v1::GetSparseMapRequest req;
      req.set_site_id(a.Int("site"));
      if (sub == "export") {
        v1::ExportSparseMapResponse resp;
        auto st = stub->ExportSparseMap(c.Ctx().get(), req, &resp);
        return c.Print(st, resp, [&] { std::printf("%s", resp.map_file().c_str()); });
      }
      v1::SparseMap resp;
      auto st = stub->GetSparseMap(c.Ctx().get(), req, &resp);
      return c.Print(st, resp, [&] {
        for (const auto& n : resp.nodes()) {
          std::printf("%3d %-22s (%.2f, %.2f)\n", n.index(), n.category().c_str(),
                      n.position().x(), n.position().y());
        }
      });
    }
    if (sub == "start") {
      v1::StartRelocalizationRequest req;
      req.set_site_id(a.Int("site"));
      v1::StartRelocalizationResponse resp;
      auto st = stub->StartRelocalization(c.Ctx().get(), req, &resp);
      return c.Print(st, resp, [&] {
        std::printf("session %s over %d nodes\n", resp.session_id().c_str(), resp.num_nodes());
      });
    }
    if (sub == "observe") {
      v1::ObserveRequest req;
      req.set_session_id(a.Need("session"));
      auto side = [&](const std::string& key, v1::SideObservation* out) {
        const std::string v = a.Get(key);
        const auto colon = v.rfind(':');
        if (colon == std::string::npos) throw std::runtime_error("--" + key + " is CATEGORY:DIST");
        out->set_category(v.substr(0, colon));
        out->set_distance_m(std::stod(v.substr(colon + 1)));
      };
      if (a.Has("left")) side("left", req.mutable_left());
      if (a.Has("right")) side("right", req.mutable_right());
      if (a.Has("odom")) {
        std::stringstream ss(a.Get("odom"));
        std::string f, l, y;
        std::getline(ss, f, ',');
        std::getline(ss, l, ',');
        std::getline(ss, y, ',');
        req.set_odom_forward_m(std::stod(f));
        req.set_odom_left_m(l.empty() ? 0 : std::stod(l));
        req.set_odom_yaw_rad(y.empty() ? 0 : std::stod(y));
      }
      v1::ObserveResponse resp;
      auto st = stub->Observe(c.Ctx().get(), req, &resp);
      return c.Print(st, resp, [&] {
        std::printf(
            "step %d: %d candidates%s; best (%.2f, %.2f) +- %.2f m, heading %.3f rad, score "
            "%.0f, margin %.0f\n",
            resp.step(), resp.candidates_size(), resp.converged() ? ", converged" : "",
            resp.best().pose().x(), resp.best().pose().y(), resp.best().position_sigma_m(),
            resp.best().pose().yaw(), resp.best().score(), resp.margin());
      });
    }
    if (sub == "end") {
      v1::EndRelocalizationRequest req;
      req.set_session_id(a.Need("session"));
      v1::EndRelocalizationResponse resp;
      auto st = stub->EndRelocalization(c.Ctx().get(), req, &resp);
      return c.Print(st, resp, [&] { std::printf("ended\n"); });
    }
    return Usage();
  }
  return Usage();
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return Run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "digmap: %s\n", e.what());
    return 2;
  }
}
