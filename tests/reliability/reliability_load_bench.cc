// reliability_load_bench: the real digmapd under concurrent load. Starts the daemon on a
// simulated site with a few flights, then for --seconds runs --clients threads, each making
// a mix of query RPCs (SuggestParking, PlanPath, GetSemanticMap, ListDetections, a
// relocalization Observe step on its own session), while one more thread uploads flights
// back to back. Prints per RPC: calls, errors, p50, p99 and max latency [ms], and the
// overall throughput. Exits 1 when any call failed (every request is a valid one), so a
// short run is a ctest; latencies are printed, never asserted.
//
//   reliability_load_bench [--clients 8] [--seconds 30] [--flights 3] [--size-m 100]
//                          [--seed 15]
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "digmap/v1/detection.grpc.pb.h"
#include "digmap/v1/flight.grpc.pb.h"
#include "digmap/v1/query.grpc.pb.h"
#include "digmap/v1/reloc.grpc.pb.h"
#include "digmap/v1/semantic_map.grpc.pb.h"
#include "tests/reliability/reliability_util.h"
#include "tests/server/daemon_process.h"

namespace digmap::server {
namespace {

namespace v1 = digmap::v1;
using Clock = std::chrono::steady_clock;

struct Options {
  int clients = 8;
  double seconds = 30;
  int flights = 3;
  double size_m = 100;
  unsigned seed = 15;
};

// Latencies [ms] and errors of one RPC (kept per thread, merged at the end).
struct Samples {
  std::vector<double> ms;
  int errors = 0;
  std::string first_error;
  void Add(double latency_ms, const grpc::Status& st) {
    ms.push_back(latency_ms);
    if (!st.ok()) {
      if (errors++ == 0) first_error = absl::StrCat(st.error_code(), " ", st.error_message());
    }
  }
  void Merge(const Samples& o) {
    ms.insert(ms.end(), o.ms.begin(), o.ms.end());
    if (errors == 0 && o.errors > 0) first_error = o.first_error;
    errors += o.errors;
  }
  [[nodiscard]] double Pct(double p) const {
    if (ms.empty()) return 0;
    std::vector<double> s = ms;
    std::sort(s.begin(), s.end());
    return s[std::min(s.size() - 1, static_cast<std::size_t>(p * static_cast<double>(s.size())))];
  }
};
using Table = std::map<std::string, Samples>;

// Times one call.
template <class Fn>
void Timed(Table& table, const std::string& rpc, Fn&& fn) {
  const auto t0 = Clock::now();
  const grpc::Status st = fn();
  table[rpc].Add(std::chrono::duration<double, std::milli>(Clock::now() - t0).count(), st);
}

struct Site {
  std::shared_ptr<grpc::Channel> channel;
  std::int64_t id = 0;
  std::vector<std::int64_t> flights;
  std::vector<v1::Pose2D> goals;  // parking suggestions: reachable PlanPath goals
};

void QueryClient(const Site& site, int client, unsigned seed, Clock::time_point until,
                 Table& table) {
  std::mt19937 rng(seed + static_cast<unsigned>(client));
  auto queries = v1::QueryService::NewStub(site.channel);
  auto maps = v1::SemanticMapService::NewStub(site.channel);
  auto detections = v1::DetectionService::NewStub(site.channel);
  auto reloc = v1::RelocalizationService::NewStub(site.channel);
  std::string session;
  Timed(table, "StartRelocalization", [&] {
    v1::StartRelocalizationResponse r;
    auto st = reloc->StartRelocalization(DeadlineContext(30).get(),
                                         WithSite<v1::StartRelocalizationRequest>(site.id), &r);
    session = r.session_id();
    return st;
  });
  const char* categories[] = {"dump_truck", "backhoe", "construction_material", "sediment"};
  for (int k = 0; Clock::now() < until; ++k) {
    switch (k % 5) {
      case 0:
        Timed(table, "SuggestParking", [&] {
          auto req = WithSite<v1::SuggestParkingRequest>(site.id);
          req.set_vehicle(rng() % 2 ? "dump_truck" : "backhoe");
          v1::SuggestParkingResponse r;
          return queries->SuggestParking(DeadlineContext(30).get(), req, &r);
        });
        break;
      case 1:
        Timed(table, "PlanPath", [&] {
          auto req = WithSite<v1::PlanPathRequest>(site.id);
          req.set_vehicle("dump_truck");
          *req.mutable_goal() = site.goals[rng() % site.goals.size()];
          // Now and then new weights: a costmap the snapshot has not cached yet.
          if (rng() % 4 == 0) req.set_semantic_weight(1.0 + static_cast<double>(rng() % 8));
          v1::PlanPathResponse r;
          return queries->PlanPath(DeadlineContext(30).get(), req, &r);
        });
        break;
      case 2:
        Timed(table, "GetSemanticMap", [&] {
          v1::GetSemanticMapResponse r;
          return maps->GetSemanticMap(DeadlineContext(30).get(),
                                      WithSite<v1::GetSemanticMapRequest>(site.id), &r);
        });
        break;
      case 3:
        Timed(table, "ListDetections", [&] {
          v1::ListDetectionsResponse r;
          return detections->ListDetections(
              DeadlineContext(30).get(),
              WithFlight<v1::ListDetectionsRequest>(site.flights[rng() % site.flights.size()]), &r);
        });
        break;
      default:
        Timed(table, "Observe", [&] {
          v1::ObserveRequest req;
          req.set_session_id(session);
          req.mutable_left()->set_category(categories[rng() % 4]);
          req.mutable_left()->set_distance_m(2.0 + static_cast<double>(rng() % 20));
          req.set_odom_forward_m(0.5);
          v1::ObserveResponse r;
          return reloc->Observe(DeadlineContext(30).get(), req, &r);
        });
    }
  }
}

int Run(const Options& opt) {
  const SimSite sim = MakeSimSite(opt.size_m);
  DaemonProcess daemon(DIGMAPD_PATH, {"--log-level", "warn"});
  if (!daemon.Start()) {
    std::fprintf(stderr, "digmapd did not start:\n%s\n", daemon.log().c_str());
    return 2;
  }
  Site site;
  site.channel = grpc::CreateChannel(daemon.address(), grpc::InsecureChannelCredentials());
  site.id = CreateSimSite(site.channel, "load", sim);
  for (int k = 0; k < opt.flights; ++k) {
    v1::UploadFlightResponse up;
    auto st = UploadGeoTiff(site.channel, site.id, DistinctTiff(sim, k),
                            absl::StrFormat("2024-05-%02dT08:00:00Z", k + 1), &up);
    if (!st.ok()) {
      std::fprintf(stderr, "setup upload %d: %s\n", k, st.error_message().c_str());
      return 2;
    }
    site.flights.push_back(up.flight().id());
  }
  for (const char* vehicle : {"dump_truck", "backhoe"}) {
    auto req = WithSite<v1::SuggestParkingRequest>(site.id);
    req.set_vehicle(vehicle);
    req.set_k(5);
    v1::SuggestParkingResponse r;
    auto st =
        v1::QueryService::NewStub(site.channel)->SuggestParking(DeadlineContext().get(), req, &r);
    if (!st.ok()) {
      std::fprintf(stderr, "setup SuggestParking: %s\n", st.error_message().c_str());
      return 2;
    }
    for (const auto& s : r.suggestions()) site.goals.push_back(s.pose());
  }
  if (site.goals.empty()) {
    std::fprintf(stderr, "setup: no parking suggestion to plan paths to\n");
    return 2;
  }

  std::printf(
      "reliability_load_bench: %d clients + 1 uploader for %.0f s on a %.0f m site "
      "(%d x %d cells, %d flights stored, %zu path goals), %u cores\n",
      opt.clients, opt.seconds, opt.size_m, sim.grid.rows, sim.grid.cols, opt.flights,
      site.goals.size(), std::thread::hardware_concurrency());
  const auto t0 = Clock::now();
  const auto until =
      t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(opt.seconds));
  std::vector<Table> tables(static_cast<std::size_t>(opt.clients) + 1);
  std::vector<std::thread> threads;
  for (int c = 0; c < opt.clients; ++c) {
    threads.emplace_back(QueryClient, std::cref(site), c, opt.seed, until,
                         std::ref(tables[static_cast<std::size_t>(c)]));
  }
  threads.emplace_back([&] {
    Table& table = tables.back();
    for (int k = 100; Clock::now() < until; ++k) {
      Timed(table, "UploadFlight", [&] {
        v1::UploadFlightResponse up;
        return UploadGeoTiff(site.channel, site.id, DistinctTiff(sim, k),
                             absl::StrFormat("2024-06-%02dT%02d:00:00Z", k % 28 + 1, k % 24), &up);
      });
    }
  });
  for (auto& t : threads) t.join();
  const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();

  Table all;
  for (const Table& t : tables) {
    for (const auto& [rpc, s] : t) all[rpc].Merge(s);
  }
  std::printf("%-20s %8s %7s %9s %9s %9s\n", "rpc", "calls", "errors", "p50 ms", "p99 ms",
              "max ms");
  int calls = 0, errors = 0;
  for (const auto& [rpc, s] : all) {
    std::printf("%-20s %8zu %7d %9.2f %9.2f %9.2f\n", rpc.c_str(), s.ms.size(), s.errors,
                s.Pct(0.50), s.Pct(0.99),
                s.ms.empty() ? 0.0 : *std::max_element(s.ms.begin(), s.ms.end()));
    calls += static_cast<int>(s.ms.size());
    errors += s.errors;
  }
  std::printf("total: %d calls in %.1f s = %.0f calls/s, %d errors\n", calls, elapsed,
              calls / elapsed, errors);
  for (const auto& [rpc, s] : all) {
    if (s.errors > 0) std::printf("first %s error: %s\n", rpc.c_str(), s.first_error.c_str());
  }
  const std::string health = HealthCheck(site.channel, "");
  const int exit_code = daemon.Stop(SIGTERM);
  std::printf("after the run: health %s, daemon exit %d\n", health.c_str(), exit_code);
  // Every client made calls of every kind, none failed, the daemon served and stopped cleanly.
  const bool ok = errors == 0 && all.size() == 7 && health == "SERVING" && exit_code == 0;
  if (!ok) std::printf("FAILED: unexpected errors, a missing RPC kind, or an unhealthy daemon\n");
  return ok ? 0 : 1;
}

}  // namespace
}  // namespace digmap::server

int main(int argc, char** argv) {
  digmap::server::Options opt;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    const char* v = argv[i + 1];
    if (flag == "--clients") {
      opt.clients = std::max(1, std::atoi(v));
    } else if (flag == "--seconds") {
      opt.seconds = std::max(1.0, std::atof(v));
    } else if (flag == "--flights") {
      opt.flights = std::max(1, std::atoi(v));
    } else if (flag == "--size-m") {
      opt.size_m = std::max(20.0, std::atof(v));
    } else if (flag == "--seed") {
      opt.seed = static_cast<unsigned>(std::atoi(v));
    } else {
      std::fprintf(stderr, "unknown flag %s\n", flag.c_str());
      return 2;
    }
  }
  return digmap::server::Run(opt);
}
