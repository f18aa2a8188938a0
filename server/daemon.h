// The digmapd lifecycle: configure -> serve -> shutdown, with health and reflection.
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "server/config.h"

namespace grpc {
class Server;
}

namespace digmap::server {

class Services;
class MetricsHttpServer;

// One daemon per data dir: an exclusive flock on <data_dir>/digmapd.lock holding the pid
// (two would serve diverging views of one store, and Debian's SQLite has a WAL bug with two
// writers). flock goes with the process, even on SIGKILL, so a crash leaves no stale lock.
// Returns the fd that holds it (close it to release); FAILED_PRECONDITION naming the holder's
// pid when another process holds it. The token commands take it too.
[[nodiscard]] absl::StatusOr<int> LockDataDir(const std::string& data_dir);

// Owns the gRPC server and the services. States: kNew -> (Configure) kConfigured ->
// (Start) kServing -> (Shutdown) kStopped. Thread-safe: Shutdown may be called from any
// thread (a signal thread) while another thread is in Wait().
class Daemon {
 public:
  explicit Daemon(ServerConfig config);
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  // Prepares the data dir (creates it, checks it is writable; FAILED_PRECONDITION when
  // not), opens and migrates the store, loads the default models and opens every site
  // (SiteState::Open: a site whose data is corrupt is served degraded, not fatal).
  [[nodiscard]] absl::Status Configure();

  // Binds and starts serving; health (the server's and each service's by its full name) is
  // SERVING from then until Shutdown. UNAVAILABLE when the address cannot be bound.
  [[nodiscard]] absl::Status Start();

  // The port actually bound (after Start); useful with port 0.
  [[nodiscard]] int bound_port() const { return bound_port_; }

  // Blocks until Shutdown has completed.
  void Wait();

  // Marks health NOT_SERVING, stops accepting calls, waits up to `grace` for in-flight
  // calls, then cancels the rest. Idempotent.
  void Shutdown(std::chrono::milliseconds grace = std::chrono::milliseconds(5000));

 private:
  ServerConfig config_;
  int lock_fd_ = -1;  // the data dir's digmapd.lock, held (flock) while the daemon lives
  std::unique_ptr<Services> services_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<MetricsHttpServer> metrics_;  // when metrics_address is set
  int bound_port_ = 0;
  absl::Mutex mu_;
  bool shut_down_ ABSL_GUARDED_BY(mu_) = false;
};

}  // namespace digmap::server
