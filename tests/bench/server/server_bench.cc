// digmap-bench-server: starts the real digmapd on loopback, uploads simulated days and
// measures upload-to-fused-map latency, then query latency and throughput (SuggestParking,
// PlanPath, Observe) with concurrent clients, idle and while an upload runs, next to a raw
// loopback TCP round trip as the floor. Prints a table.
//
//   digmap-bench-server [--size-m 500] [--days 3] [--clients 4] [--seconds 5] [--ortho 0|1]
//                       [--digmapd PATH] [--data-dir DIR]
// --digmapd runs another daemon binary (A/B against a saved baseline build); --data-dir
// keeps the store after the run (default: a temporary dir, removed at exit).
#include <arpa/inet.h>
#include <grpcpp/grpcpp.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>
#include <vector>

#include "core/export/geotiff_writer.h"
#include "core/reloc/map_file.h"
#include "core/reloc/semantic_map.h"
#include "core/sim/site_simulator.h"
#include "digmap/v1/flight.grpc.pb.h"
#include "digmap/v1/query.grpc.pb.h"
#include "digmap/v1/reloc.grpc.pb.h"
#include "digmap/v1/site.grpc.pb.h"
#include "tests/server/daemon_process.h"

namespace {

using Clock = std::chrono::steady_clock;
namespace v1 = digmap::v1;

double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

struct Latencies {
  std::vector<double> ms;
  double seconds = 0;
  [[nodiscard]] double Pct(double p) const {
    if (ms.empty()) return 0;
    std::vector<double> s = ms;
    std::sort(s.begin(), s.end());
    return s[std::min(s.size() - 1, static_cast<std::size_t>(p * s.size()))];
  }
};

// Raw TCP echo round trip of 64 bytes on loopback: the floor for any RPC.
Latencies TcpFloor(int rounds) {
  const int srv = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(srv, reinterpret_cast<sockaddr*>(&addr), sizeof(addr));
  socklen_t len = sizeof(addr);
  getsockname(srv, reinterpret_cast<sockaddr*>(&addr), &len);
  listen(srv, 1);
  std::thread echo([&] {
    const int c = accept(srv, nullptr, nullptr);
    int one = 1;
    setsockopt(c, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
    char buf[64];
    for (int i = 0; i < rounds; ++i) {
      if (recv(c, buf, sizeof(buf), MSG_WAITALL) != 64) break;
      send(c, buf, 64, 0);
    }
    close(c);
  });
  const int cl = socket(AF_INET, SOCK_STREAM, 0);
  connect(cl, reinterpret_cast<sockaddr*>(&addr), sizeof(addr));
  int one = 1;
  setsockopt(cl, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
  Latencies lat;
  char buf[64] = {};
  const auto t0 = Clock::now();
  for (int i = 0; i < rounds; ++i) {
    const auto a = Clock::now();
    send(cl, buf, 64, 0);
    recv(cl, buf, 64, MSG_WAITALL);
    lat.ms.push_back(Ms(Clock::now() - a));
  }
  lat.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  close(cl);
  echo.join();
  close(srv);
  return lat;
}

grpc::Status Upload(const std::shared_ptr<grpc::Channel>& ch, std::int64_t site,
                    const std::string& bytes, const std::string& time,
                    const std::string& ortho = "") {
  v1::UploadFlightResponse resp;
  return digmap::server::UploadGeoTiff(ch, site, bytes, time, &resp, ortho);
}

// Runs `call` from `clients` threads for `seconds`, each on its own channel.
template <typename Call>
// Calls `call` from `clients` threads for `seconds`, or until *while_set turns false.
Latencies Drive(const std::string& address, int clients, double seconds, Call call,
                const std::atomic<bool>* while_set = nullptr) {
  std::vector<Latencies> per(clients);
  std::vector<std::thread> threads;
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  const auto t0 = Clock::now();
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&, c] {
      grpc::ChannelArguments args;
      args.SetInt("grpc.channel_id", c);  // distinct channels (no subchannel sharing)
      auto ch = grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args);
      int i = 0;
      while (Clock::now() < end && (while_set == nullptr || while_set->load())) {
        const auto a = Clock::now();
        if (!call(ch, c, i++)) break;
        per[c].ms.push_back(Ms(Clock::now() - a));
      }
    });
  }
  for (auto& t : threads) t.join();
  Latencies all;
  for (auto& p : per) all.ms.insert(all.ms.end(), p.ms.begin(), p.ms.end());
  all.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return all;
}

std::string LoadAverage() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return a + " " + b + " " + c;
}

void Row(const char* name, const Latencies& l) {
  std::printf("| %-40s | %8zu | %9.0f | %8.3f | %8.3f |\n", name, l.ms.size(),
              l.ms.size() / std::max(l.seconds, 1e-9), l.Pct(0.5), l.Pct(0.99));
}

}  // namespace

int main(int argc, char** argv) {
  double size_m = 500, seconds = 5;
  int days = 3, clients = 4;
  bool with_ortho = false;
  std::string digmapd = DIGMAPD_PATH, data_dir;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    if (k == "--size-m") size_m = std::stod(argv[i + 1]);
    if (k == "--days") days = std::stoi(argv[i + 1]);
    if (k == "--clients") clients = std::stoi(argv[i + 1]);
    if (k == "--seconds") seconds = std::stod(argv[i + 1]);
    if (k == "--digmapd") digmapd = argv[i + 1];
    if (k == "--data-dir") data_dir = argv[i + 1];
    if (k == "--ortho") with_ortho = std::string(argv[i + 1]) == "1";
  }
  auto cfg = digmap::sim::SimConfig::Default();
  cfg.width_m = size_m;
  cfg.height_m = size_m;
  cfg.num_days = days + 1;  // one more for the upload under load
  cfg.with_ortho = with_ortho;
  auto sim = digmap::sim::SiteSimulator::Create(cfg);
  if (!sim.ok()) {
    std::fprintf(stderr, "%s\n", sim.status().ToString().c_str());
    return 1;
  }
  std::vector<std::string> tiffs, orthos;
  for (int d = 0; d <= days; ++d) {
    auto day = sim->Day(d);
    auto bytes = digmap::exporting::EncodeDemGeoTiff(day->dem);
    if (!bytes.ok()) return 1;
    tiffs.emplace_back(bytes->begin(), bytes->end());
    orthos.emplace_back();
    if (with_ortho) {
      auto ortho = digmap::exporting::EncodeRgbGeoTiff(sim->site().grid, day->ortho->rgb);
      if (!ortho.ok()) return 1;
      orthos.back().assign(ortho->begin(), ortho->end());
    }
  }

  digmap::server::DaemonProcess daemon(digmapd, {"--log-level", "info", "--workers", "1"},
                                       data_dir);
  if (!daemon.Start()) {
    std::fprintf(stderr, "digmapd did not start:\n%s\n", daemon.log().c_str());
    return 1;
  }
  auto ch = grpc::CreateChannel(daemon.address(), grpc::InsecureChannelCredentials());
  const auto& site = sim->site();
  const v1::CreateSiteRequest req =
      digmap::server::SiteRequest("bench", site.grid, site.entrance.position, site.entrance.yaw);
  v1::Site created;
  grpc::ClientContext cctx;
  if (!v1::SiteService::NewStub(ch)->CreateSite(&cctx, req, &created).ok()) return 1;

  std::printf("site %d x %d cells (%.1f M), %d days, %d clients, %.0f s per query row\n",
              site.grid.rows, site.grid.cols, site.grid.num_cells() / 1e6, days, clients, seconds);
  // The machine's load: other processes share the cores and move every number here.
  std::printf("daemon %s, load average at start: %s\n", digmapd.c_str(), LoadAverage().c_str());
  char ortho_note[64] = "";
  if (with_ortho)
    std::snprintf(ortho_note, sizeof(ortho_note), " + orthophoto %.1f MB", orthos[0].size() / 1e6);
  std::printf("| upload (GeoTIFF %.1f MB%s) -> durable + fused | seconds |\n|---|---|\n",
              tiffs[0].size() / 1e6, ortho_note);
  for (int d = 0; d < days; ++d) {
    const auto a = Clock::now();
    auto st = Upload(ch, created.id(), tiffs[d], site.dates[d], orthos[d]);
    if (!st.ok()) {
      std::fprintf(stderr, "upload failed: %s\n", st.error_message().c_str());
      return 1;
    }
    std::printf("| day %d | %.2f |\n", d, Ms(Clock::now() - a) / 1000.0);
  }

  // Sparse map from the simulator's landmarks, for Observe.
  std::vector<digmap::reloc::Landmark> lms;
  for (const auto& l : site.landmarks) lms.push_back({l.category, l.position});
  auto nodes = digmap::reloc::BuildNodeMap({}, lms);
  {
    v1::ImportSparseMapRequest imp;
    imp.set_site_id(created.id());
    imp.set_map_file(digmap::reloc::ExportMapText(nodes->map));
    v1::SparseMap out;
    grpc::ClientContext ctx;
    if (!v1::RelocalizationService::NewStub(ch)->ImportSparseMap(&ctx, imp, &out).ok()) return 1;
  }
  const auto drive = sim->Drive();
  auto parking = [&](const std::shared_ptr<grpc::Channel>& c, int, int) {
    v1::SuggestParkingRequest r;
    r.set_site_id(created.id());
    r.set_vehicle("dump_truck");
    v1::SuggestParkingResponse out;
    grpc::ClientContext ctx;
    return v1::QueryService::NewStub(c)->SuggestParking(&ctx, r, &out).ok();
  };
  auto path = [&](const std::shared_ptr<grpc::Channel>& c, int, int i) {
    v1::PlanPathRequest r;
    r.set_site_id(created.id());
    const auto& p = drive[static_cast<std::size_t>(i * 7) % drive.size()].pose.position;
    r.mutable_goal()->set_x(p.x);
    r.mutable_goal()->set_y(p.y);
    v1::PlanPathResponse out;
    grpc::ClientContext ctx;
    auto st = v1::QueryService::NewStub(c)->PlanPath(&ctx, r, &out);
    return st.ok() || st.error_code() == grpc::StatusCode::FAILED_PRECONDITION;
  };
  std::vector<std::string> sessions(clients);
  for (int c = 0; c < clients; ++c) {
    v1::StartRelocalizationRequest r;
    r.set_site_id(created.id());
    v1::StartRelocalizationResponse out;
    grpc::ClientContext ctx;
    if (!v1::RelocalizationService::NewStub(ch)->StartRelocalization(&ctx, r, &out).ok()) return 1;
    sessions[c] = out.session_id();
  }
  auto observe = [&](const std::shared_ptr<grpc::Channel>& c, int client, int i) {
    const auto& step = drive[static_cast<std::size_t>(i) % drive.size()];
    v1::ObserveRequest r;
    r.set_session_id(sessions[client]);
    if (step.left_landmark >= 0) {
      r.mutable_left()->set_category(site.landmarks[step.left_landmark].category);
      r.mutable_left()->set_distance_m(step.left_distance);
    }
    if (step.right_landmark >= 0) {
      r.mutable_right()->set_category(site.landmarks[step.right_landmark].category);
      r.mutable_right()->set_distance_m(step.right_distance);
    }
    r.set_odom_forward_m(step.odom_forward);
    v1::ObserveResponse out;
    grpc::ClientContext ctx;
    return v1::RelocalizationService::NewStub(c)->Observe(&ctx, r, &out).ok();
  };

  std::printf("\n| query | calls | calls/s | p50 ms | p99 ms |\n|---|---|---|---|---|\n");
  Row("raw loopback TCP round trip (floor)", TcpFloor(20000));
  Row("Observe, 1 client, idle", Drive(daemon.address(), 1, seconds, observe));
  Row("Observe, idle", Drive(daemon.address(), clients, seconds, observe));
  Row("SuggestParking (cached costmap), idle", Drive(daemon.address(), clients, seconds, parking));
  Row("PlanPath, idle", Drive(daemon.address(), clients, seconds, path));
  // The same while an upload runs.
  std::atomic<bool> uploading{true};
  std::thread up([&] {
    (void)Upload(ch, created.id(), tiffs[days], site.dates[days], orthos[days]);
    uploading = false;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  // Both rows stop when the upload returns: every call counted overlapped it.
  Row("Observe, during an upload", Drive(daemon.address(), clients, 1.0, observe, &uploading));
  Row("SuggestParking, during an upload",
      Drive(daemon.address(), clients, 1.0, parking, &uploading));
  up.join();
  std::printf("\n(the upload under load %s before the rows ended; load average now %s)\n",
              uploading ? "was still running" : "had finished", LoadAverage().c_str());
  // Where the upload time goes, from the daemon's log.
  std::printf("\ndaemon stage timings:\n");
  std::istringstream log(daemon.log());
  for (std::string line; std::getline(log, line);) {
    if (line.find(": process ") != std::string::npos ||
        line.find("flight of site") != std::string::npos ||
        line.find("surface model") != std::string::npos) {
      std::printf("  %s\n", line.c_str() + std::min<std::size_t>(line.size(), 24));
    }
  }
  return daemon.Stop(SIGTERM) == 0 ? 0 : 1;
}
