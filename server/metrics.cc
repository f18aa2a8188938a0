// Metrics: the registry, the interceptor, the exposition text and its HTTP server.
#include "server/metrics.h"

#include <httplib.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "server/sync.h"

namespace digmap::server {
namespace {

// A label value escaped as the exposition format wants (\\, \", \n).
std::string Escape(const std::string& v) {
  std::string out;
  for (char c : v) {
    if (c == '\\' || c == '"') out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out;
}

std::string Num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.9g", v);
  return buf;
}

constexpr const char* kCodeNames[] = {
    "OK",      "CANCELLED",         "UNKNOWN",        "INVALID_ARGUMENT", "DEADLINE_EXCEEDED",
    "NOT_FOUND", "ALREADY_EXISTS",  "PERMISSION_DENIED", "RESOURCE_EXHAUSTED",
    "FAILED_PRECONDITION", "ABORTED", "OUT_OF_RANGE", "UNIMPLEMENTED", "INTERNAL",
    "UNAVAILABLE", "DATA_LOSS",     "UNAUTHENTICATED"};

std::string CodeName(int code) {
  return code >= 0 && code < static_cast<int>(std::size(kCodeNames)) ? kCodeNames[code]
                                                                     : absl::StrCat(code);
}

class MetricsInterceptor final : public grpc::experimental::Interceptor {
 public:
  explicit MetricsInterceptor(grpc::experimental::ServerRpcInfo* info)
      : method_(info->method() ? info->method() : "unknown"),
        start_(std::chrono::steady_clock::now()) {}

  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(
            grpc::experimental::InterceptionHookPoints::PRE_SEND_STATUS)) {
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
      Metrics::Global().ObserveRpc(method_, methods->GetSendStatus().error_code(), seconds);
    }
    methods->Proceed();
  }

 private:
  std::string method_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace

Metrics& Metrics::Global() {
  static Metrics* metrics = new Metrics();  // never destroyed: threads may record at exit
  return *metrics;
}

void Metrics::Histogram::Add(double v) {
  std::size_t b = 0;
  while (b < kBuckets.size() && v > kBuckets[b]) ++b;
  if (b < kBuckets.size()) ++buckets[b];
  ++count;
  sum += v;
}

void Metrics::ObserveRpc(const std::string& method, int code, double seconds) {
  MutexLock lock(&mu_);
  ++calls_[{method, code}];
  latency_[method].Add(seconds);
}

void Metrics::ObserveStage(const std::string& stage, double seconds) {
  MutexLock lock(&mu_);
  stages_[stage].Add(seconds);
}

std::string Metrics::Render(const std::vector<GaugeSample>& gauges) const {
  std::string out;
  auto histograms = [&](const char* name, const char* help, const char* label,
                        const std::map<std::string, Histogram>& by) {
    absl::StrAppend(&out, "# HELP ", name, " ", help, "\n# TYPE ", name, " histogram\n");
    for (const auto& [key, h] : by) {
      const std::string l = absl::StrCat(label, "=\"", Escape(key), "\"");
      std::uint64_t cumulative = 0;
      for (std::size_t b = 0; b < kBuckets.size(); ++b) {
        cumulative += h.buckets[b];
        absl::StrAppend(&out, name, "_bucket{", l, ",le=\"", Num(kBuckets[b]), "\"} ", cumulative,
                        "\n");
      }
      absl::StrAppend(&out, name, "_bucket{", l, ",le=\"+Inf\"} ", h.count, "\n");
      absl::StrAppend(&out, name, "_sum{", l, "} ", Num(h.sum), "\n");
      absl::StrAppend(&out, name, "_count{", l, "} ", h.count, "\n");
    }
  };
  {
    MutexLock lock(&mu_);
    absl::StrAppend(&out,
                    "# HELP digmap_rpc_calls_total gRPC calls answered, by method and status "
                    "code.\n# TYPE digmap_rpc_calls_total counter\n");
    for (const auto& [key, n] : calls_) {
      absl::StrAppend(&out, "digmap_rpc_calls_total{method=\"", Escape(key.first), "\",code=\"",
                      CodeName(key.second), "\"} ", n, "\n");
    }
    histograms("digmap_rpc_latency_seconds", "gRPC call wall time, by method.", "method",
               latency_);
    histograms("digmap_upload_stage_seconds",
               "Time of each processing stage of an upload (decode, previous grounds, "
               "perception, orthophoto, commit).",
               "stage", stages_);
  }
  std::string last;
  for (const GaugeSample& g : gauges) {
    if (g.name != last) {
      absl::StrAppend(&out, "# HELP ", g.name, " ", g.help, "\n# TYPE ", g.name, " gauge\n");
      last = g.name;
    }
    absl::StrAppend(&out, g.name, g.labels.empty() ? "" : "{", g.labels,
                    g.labels.empty() ? "" : "}", " ", Num(g.value), "\n");
  }
  return out;
}

grpc::experimental::Interceptor* MetricsInterceptorFactory::CreateServerInterceptor(
    grpc::experimental::ServerRpcInfo* info) {
  return new MetricsInterceptor(info);
}

std::int64_t ResidentBytes() {
  std::ifstream in("/proc/self/statm");
  std::int64_t size = 0, resident = 0;
  if (!(in >> size >> resident)) return 0;
  return resident * static_cast<std::int64_t>(sysconf(_SC_PAGESIZE));
}

struct MetricsHttpServer::Impl {
  httplib::Server server;
};

MetricsHttpServer::MetricsHttpServer() : impl_(std::make_unique<Impl>()) {}

MetricsHttpServer::~MetricsHttpServer() { Stop(); }

absl::Status MetricsHttpServer::Start(const std::string& address, GaugeFn gauges) {
  const auto colon = address.rfind(':');
  int port = -1;
  if (colon == std::string::npos || !absl::SimpleAtoi(address.substr(colon + 1), &port) ||
      port < 0 || port > 65535) {
    return absl::InvalidArgumentError(
        absl::StrCat("metrics_address '", address.substr(0, 100), "' is not HOST:PORT"));
  }
  std::string host = address.substr(0, colon);
  if (host.size() > 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
  }
  impl_->server.Get("/metrics", [gauges = std::move(gauges)](const httplib::Request&,
                                                              httplib::Response& res) {
    res.set_content(Metrics::Global().Render(gauges ? gauges() : std::vector<GaugeSample>{}),
                    "text/plain; version=0.0.4; charset=utf-8");
  });
  // Slow or idle scrapers do not hold a thread for long.
  impl_->server.set_read_timeout(5, 0);
  impl_->server.set_write_timeout(5, 0);
  impl_->server.set_payload_max_length(1 << 16);
  port_ = port == 0 ? impl_->server.bind_to_any_port(host) : port;
  if (port != 0 && !impl_->server.bind_to_port(host, port)) port_ = -1;
  if (port_ <= 0) {
    port_ = 0;
    return absl::UnavailableError(absl::StrCat("cannot listen for metrics on '", address, "'"));
  }
  thread_ = std::thread([this] { impl_->server.listen_after_bind(); });
  return absl::OkStatus();
}

void MetricsHttpServer::Stop() {
  if (!thread_.joinable()) return;
  impl_->server.stop();
  thread_.join();
}

}  // namespace digmap::server
