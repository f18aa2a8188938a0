// digmapd configuration: defaults, a "key = value" config file, and command-line flags.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace digmap::server {

struct ServerConfig {
  std::string listen_address = "127.0.0.1:50051";  // host:port; port 0 picks a free one
  std::string data_dir = "./digmap-data";          // SQLite store and logs
  std::string log_level = "info";                  // trace|debug|info|warn|error|off
  int workers = 1;                                 // ingest worker threads
  // gRPC sync server threads that wait for calls: at least / at most this many. A call
  // that leaves fewer than rpc_min_pollers waiting starts a thread; more than
  // rpc_max_pollers idle ones exit. gRPC's default max of 2 makes every burst of 3+
  // concurrent calls create and destroy threads (~50-100 us each on the call's path).
  int rpc_min_pollers = 2;
  int rpc_max_pollers = 16;
  std::int64_t max_message_bytes = 64 << 20;              // largest gRPC message accepted
  std::int64_t max_upload_bytes = std::int64_t{2} << 30;  // largest flight upload
  std::int64_t max_site_cells = std::int64_t{1} << 26;    // largest site grid (64M cells)
  // How long Shutdown waits for in-flight calls before cancelling them. Note: gRPC 1.51's
  // sync server also waits this long when a client that made a call keeps its channel open.
  int shutdown_grace_ms = 2000;
  // Model files written by digmap-train-default; empty = <exe_dir>/../<name> (build tree)
  // or <exe_dir>/../share/digmap/<name> (install), see server/model_files.h.
  std::string default_model_file;
  std::string default_surface_model_file;
  std::string port_file;  // if set, the bound port is written here once serving
  int backup_keep = 7;    // OperationsService.Backup keeps the newest this many copies
  // Uploads waiting for an ingest worker; one more answers RESOURCE_EXHAUSTED.
  int max_queued_uploads = 32;
  // An upload stream that sends nothing for this long is cancelled [s].
  int upload_idle_timeout_s = 60;
  // Resident memory above this [MiB] refuses new uploads, exports, training, model imports
  // and queries that need a new costmap (RESOURCE_EXHAUSTED) until it drops; cheap queries
  // and health still answer. 0 = off.
  std::int64_t max_rss_mb = 0;
  // Prometheus metrics over HTTP (GET /metrics) on host:port; empty = off.
  std::string metrics_address;

  // Access (docs/security.md). auth: "on" (every call needs a token, except health),
  // "off" (no checks), "auto" (on once the store holds a token, revoked ones included: the
  // first `digmapd token create` turns it on for good, so a fresh demo needs none).
  std::string auth = "auto";
  // TLS: PEM files of the server's certificate chain and key (both or neither); with
  // tls_client_ca, clients must present a certificate signed by it (mTLS).
  std::string tls_cert;
  std::string tls_key;
  std::string tls_client_ca;
  // Without TLS digmapd binds loopback addresses only, unless told the network is trusted.
  bool trusted_network = false;

  // INVALID_ARGUMENT naming the bad key.
  [[nodiscard]] absl::Status Validate() const;
};

// Applies one "key = value" setting (keys as the fields above, dashes or underscores).
[[nodiscard]] absl::Status ApplySetting(ServerConfig& config, absl::string_view key,
                                        absl::string_view value);

// Reads a config file: one "key = value" per line, '#' starts a comment, blank lines ignored.
// Errors name the file and line.
[[nodiscard]] absl::StatusOr<ServerConfig> LoadConfigFile(const std::string& path,
                                                          ServerConfig base = {});

// Parses flags "--key=value" / "--key value"; "--config FILE" is read first, so flags win
// over the file. "--help" yields a status with the usage text (code CANCELLED).
[[nodiscard]] absl::StatusOr<ServerConfig> ParseCommandLine(const std::vector<std::string>& args);

[[nodiscard]] std::string UsageText();

}  // namespace digmap::server
