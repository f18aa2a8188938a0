// Prometheus metrics of digmapd: RPC counts and latencies by method and status code (a gRPC
// server interceptor), upload stage times, and gauges read at scrape time (ingest queue,
// memory, sites, snapshot ages), served as text exposition format 0.0.4 over HTTP
// (GET /metrics) on `metrics_address`.
#pragma once

#include <grpcpp/support/server_interceptor.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"

namespace digmap::server {

// A gauge sample: name, help, labels ("site=\"3\"" or ""), value.
struct GaugeSample {
  std::string name;
  std::string help;
  std::string labels;
  double value = 0.0;
};

class Metrics {
 public:
  // Latency buckets [s]: 1 ms .. 10 min (uploads of large flights take minutes).
  static constexpr std::array<double, 12> kBuckets = {0.001, 0.005, 0.01, 0.05, 0.1, 0.25,
                                                      0.5,   1.0,   2.5,  10.0, 60.0, 600.0};

  // The process' registry (the interceptor and the pipeline record into it).
  static Metrics& Global();

  void ObserveRpc(const std::string& method, int code, double seconds) ABSL_LOCKS_EXCLUDED(mu_);
  // One stage of an upload's processing ("decode", "perception", ...).
  void ObserveStage(const std::string& stage, double seconds) ABSL_LOCKS_EXCLUDED(mu_);

  // The exposition text; `gauges` are appended (grouped by name, in order).
  [[nodiscard]] std::string Render(const std::vector<GaugeSample>& gauges) const
      ABSL_LOCKS_EXCLUDED(mu_);

 private:
  struct Histogram {
    std::array<std::uint64_t, kBuckets.size()> buckets{};  // non-cumulative
    std::uint64_t count = 0;
    double sum = 0.0;
    void Add(double v);
  };
  mutable absl::Mutex mu_;
  std::map<std::pair<std::string, int>, std::uint64_t> calls_ ABSL_GUARDED_BY(mu_);
  std::map<std::string, Histogram> latency_ ABSL_GUARDED_BY(mu_);
  std::map<std::string, Histogram> stages_ ABSL_GUARDED_BY(mu_);
};

// Records every call's method, status code and wall time into Metrics::Global().
class MetricsInterceptorFactory final
    : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override;
};

// The resident set size of this process [bytes] (/proc/self/statm); 0 when unreadable.
[[nodiscard]] std::int64_t ResidentBytes();

// GET /metrics on host:port (cpp-httplib, its own threads): Metrics::Global().Render with
// the samples `gauges()` returns at that moment. Anything else is 404.
class MetricsHttpServer {
 public:
  using GaugeFn = std::function<std::vector<GaugeSample>()>;
  MetricsHttpServer();
  ~MetricsHttpServer();  // Stop()
  MetricsHttpServer(const MetricsHttpServer&) = delete;
  MetricsHttpServer& operator=(const MetricsHttpServer&) = delete;

  // Binds `address` ("127.0.0.1:9464"; port 0 picks one) and serves in a thread.
  // INVALID_ARGUMENT for a malformed address, UNAVAILABLE when it cannot be bound.
  [[nodiscard]] absl::Status Start(const std::string& address, GaugeFn gauges);
  [[nodiscard]] int port() const { return port_; }
  void Stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::thread thread_;
  int port_ = 0;
};

}  // namespace digmap::server
