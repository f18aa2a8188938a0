// Test helper: runs the real digmapd as a child process on a free loopback port.
#pragma once

#include <arpa/inet.h>
#include <fcntl.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "core/grid/site_grid.h"
#include "digmap/v1/flight.grpc.pb.h"
#include "digmap/v1/site.grpc.pb.h"
#include "grpc/health/v1/health.grpc.pb.h"

extern char** environ;

namespace digmap::server {

// Starts digmapd with --listen 127.0.0.1:0 and a fresh data dir, reads the bound port from
// --port-file. Kills the child on destruction if it still runs.
class DaemonProcess {
 public:
  explicit DaemonProcess(std::string binary, std::vector<std::string> extra_args = {},
                         std::string data_dir = "")
      : binary_(std::move(binary)), extra_(std::move(extra_args)) {
    char tmpl[] = "/tmp/digmapd_test_XXXXXX";
    work_dir_ = mkdtemp(tmpl);
    data_dir_ = data_dir.empty() ? work_dir_ + "/data" : data_dir;
  }
  ~DaemonProcess() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    std::error_code ec;
    std::filesystem::remove_all(work_dir_, ec);
  }

  // Spawns and waits (up to 20 s) until the port file appears. False if the child died.
  bool Start() {
    Spawn();
    const auto port_file = work_dir_ + "/port";
    for (int i = 0; i < 400; ++i) {
      std::ifstream in(port_file);
      int port = 0;
      if (in >> port && port > 0) {
        port_ = port;
        return true;
      }
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return false;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
  }

  // Spawns and waits for exit; returns the exit code (or 128 + signal).
  int RunToExit() {
    Spawn();
    return Reap();
  }

  // Sends `sig` and returns the exit code.
  int Stop(int sig) {
    kill(pid_, sig);
    return Reap();
  }

  // From the next Start on, the child runs under RLIMIT_FSIZE = `bytes` (0: no limit): no
  // file it writes, its store and log included, grows past that. What the daemon does on
  // SIGXFSZ is its own (the signal's disposition is not changed here).
  void set_file_size_limit(std::int64_t bytes) { file_size_limit_ = bytes; }
  [[nodiscard]] pid_t pid() const { return pid_; }
  // Whether the child still runs (false once it exited; it is then reaped).
  [[nodiscard]] bool Running() {
    if (pid_ <= 0) return false;
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return false;
    }
    return true;
  }

  [[nodiscard]] std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  [[nodiscard]] const std::string& data_dir() const { return data_dir_; }
  [[nodiscard]] std::string log() const {
    std::ifstream in(work_dir_ + "/log");
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }

 private:
  void Spawn() {
    std::vector<std::string> args = {binary_,   "--listen",    "127.0.0.1:0",       "--data-dir",
                                     data_dir_, "--port-file", work_dir_ + "/port", "--log-level",
                                     "debug"};
#ifdef DIGMAP_DEFAULT_MODEL
    // The model trained at build time: daemons start without training one.
    args.insert(args.end(), {"--default-model-file", DIGMAP_DEFAULT_MODEL});
#endif
    args.insert(args.end(), extra_.begin(), extra_.end());
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    const std::string log_path = work_dir_ + "/log";
    if (file_size_limit_ > 0) {
      // fork + exec: posix_spawn sets no rlimit. Only async-signal-safe calls in the child.
      const rlimit limit{static_cast<rlim_t>(file_size_limit_),
                         static_cast<rlim_t>(file_size_limit_)};
      pid_ = fork();
      if (pid_ == 0) {
        const int fd = open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
        if (fd < 0 || dup2(fd, 1) < 0 || dup2(fd, 2) < 0 || setrlimit(RLIMIT_FSIZE, &limit) != 0) {
          _exit(127);
        }
        execve(binary_.c_str(), argv.data(), environ);
        _exit(127);
      }
      return;
    }
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    posix_spawn(&pid_, binary_.c_str(), &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
  }
  int Reap() {
    int status = 0;
    for (int i = 0; i < 400; ++i) {
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return -1;  // still running after 20 s
  }

  std::string binary_;
  std::vector<std::string> extra_;
  std::string work_dir_;
  std::string data_dir_;
  pid_t pid_ = -1;
  int port_ = 0;
  std::int64_t file_size_limit_ = 0;
};

// A client context whose call expires `seconds` from now.
// Runs a shell command line; its exit status and stdout (stderr goes to the test's).
struct CommandResult {
  int status = -1;
  std::string out;
};
inline CommandResult RunCommand(const std::string& command) {
  CommandResult r;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return r;
  char buf[4096];
  std::size_t n = 0;
  while ((n = fread(buf, 1, sizeof(buf), pipe)) > 0) r.out.append(buf, n);
  const int status = pclose(pipe);
  r.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// `digmapd token create` on a data dir no daemon runs on; the token ("" on failure).
inline std::string CreateTokenOffline(const std::string& digmapd, const std::string& data_dir,
                                      const std::string& role_and_sites) {
  const CommandResult r =
      RunCommand(digmapd + " token create --data-dir " + data_dir + " " + role_and_sites);
  if (r.status != 0) return "";
  std::string token = r.out;
  while (!token.empty() && (token.back() == '\n' || token.back() == '\r')) token.pop_back();
  return token;
}

inline std::unique_ptr<grpc::ClientContext> DeadlineContext(int seconds = 60) {
  auto c = std::make_unique<grpc::ClientContext>();
  c->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(seconds));
  return c;
}

// grpc.health.v1 Check; returns the status name ("SERVING") or the RPC error text.
inline std::string HealthCheck(const std::shared_ptr<grpc::Channel>& channel,
                               const std::string& service) {
  auto stub = grpc::health::v1::Health::NewStub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  grpc::health::v1::HealthCheckRequest req;
  req.set_service(service);
  grpc::health::v1::HealthCheckResponse resp;
  auto st = stub->Check(&ctx, req, &resp);
  if (!st.ok()) return "error: " + st.error_message();
  return grpc::health::v1::HealthCheckResponse::ServingStatus_Name(resp.status());
}

// Streams `bytes` as a GeoTIFF flight upload in 1 MiB chunks, then `ortho` (an RGB
// GeoTIFF; empty: none) the same way (deadline 120 s).
// A CreateSite request for `grid` with its entrance at `entrance` heading `entrance_yaw`.
inline digmap::v1::CreateSiteRequest SiteRequest(const std::string& name, const SiteGrid& grid,
                                                 WorldPoint entrance, double entrance_yaw) {
  digmap::v1::CreateSiteRequest req;
  req.set_name(name);
  auto* g = req.mutable_grid();
  g->set_crs(grid.crs);
  g->set_origin_x(grid.origin_x);
  g->set_origin_y(grid.origin_y);
  g->set_cell_size(grid.cell_size);
  g->set_rows(grid.rows);
  g->set_cols(grid.cols);
  req.mutable_entrance()->set_x(entrance.x);
  req.mutable_entrance()->set_y(entrance.y);
  req.mutable_entrance()->set_yaw(entrance_yaw);
  return req;
}

// One upload of any format; `crs` goes into the header (empty: none).
inline grpc::Status UploadFile(const std::shared_ptr<grpc::Channel>& channel, std::int64_t site_id,
                               const std::string& bytes, const std::string& capture_time,
                               digmap::v1::UploadFlightResponse* response,
                               const std::string& ortho, digmap::v1::FlightFormat format,
                               const std::string& crs = "") {
  auto stub = digmap::v1::FlightService::NewStub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
  auto writer = stub->UploadFlight(&ctx, response);
  digmap::v1::UploadFlightRequest msg;
  msg.mutable_header()->set_site_id(site_id);
  msg.mutable_header()->set_capture_time(capture_time);
  msg.mutable_header()->set_format(format);
  msg.mutable_header()->set_crs(crs);
  msg.mutable_header()->set_total_bytes(static_cast<std::int64_t>(bytes.size()));
  msg.mutable_header()->set_ortho_bytes(static_cast<std::int64_t>(ortho.size()));
  writer->Write(msg);
  for (std::size_t off = 0; off < bytes.size(); off += 1 << 20) {
    msg.set_chunk(bytes.substr(off, 1 << 20));
    if (!writer->Write(msg)) break;
  }
  for (std::size_t off = 0; off < ortho.size(); off += 1 << 20) {
    msg.set_ortho_chunk(ortho.substr(off, 1 << 20));
    if (!writer->Write(msg)) break;
  }
  writer->WritesDone();
  return writer->Finish();
}

inline grpc::Status UploadGeoTiff(const std::shared_ptr<grpc::Channel>& channel,
                                  std::int64_t site_id, const std::string& bytes,
                                  const std::string& capture_time,
                                  digmap::v1::UploadFlightResponse* response,
                                  const std::string& ortho = "") {
  return UploadFile(channel, site_id, bytes, capture_time, response, ortho,
                    digmap::v1::FLIGHT_FORMAT_GEOTIFF);
}

// A free loopback TCP port (bound and released; the daemon binds it next).
inline int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof(addr);
  bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr));
  getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  close(fd);
  return ntohs(addr.sin_port);
}

// GET `path` from 127.0.0.1:port; the whole response (status line, headers, body).
inline std::string HttpGet(int port, const std::string& path) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    close(fd);
    return "";
  }
  const std::string req = "GET " + path + " HTTP/1.0\r\nHost: localhost\r\n\r\n";
  (void)!write(fd, req.data(), req.size());
  std::string out;
  char buf[4096];
  for (ssize_t n; (n = read(fd, buf, sizeof(buf))) > 0;) out.append(buf, static_cast<std::size_t>(n));
  close(fd);
  return out;
}

}  // namespace digmap::server
