// digmapd: the digmap map server.
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include "server/config.h"
#include "server/daemon.h"
#include "server/token_cli.h"

namespace {

// glibc's malloc backs its large blocks with transparent huge pages only when the
// glibc.malloc.hugetlb tunable says so, and tunables are read at process start. Without it
// the first 4M-cell upload after a start spends ~0.4 s in page faults on a virtual machine
// (1.03 s vs 0.63 s for a first GeoTIFF decode, 2.1-2.5 s vs 1.8 s for the upload). So
// digmapd re-executes itself once with the tunable added (same PID; environment
// DIGMAP_NO_HUGEPAGES=1 opts out). If exec fails it goes on without.
void EnsureHugePageMalloc(char** argv) {
  if (std::getenv("DIGMAP_NO_HUGEPAGES") != nullptr) return;
  const char* current = std::getenv("GLIBC_TUNABLES");
  std::string tunables = current != nullptr ? current : "";
  if (tunables.find("glibc.malloc.hugetlb") != std::string::npos) return;
  tunables += tunables.empty() ? "glibc.malloc.hugetlb=1" : ":glibc.malloc.hugetlb=1";
  if (setenv("GLIBC_TUNABLES", tunables.c_str(), 1) != 0) return;
  execv("/proc/self/exe", argv);
  std::perror("digmapd: re-exec with huge-page malloc failed; continuing without");
}

}  // namespace

int main(int argc, char** argv) {
  EnsureHugePageMalloc(argv);
  std::vector<std::string> args(argv + 1, argv + argc);
  if (!args.empty() && args[0] == "token") {
    spdlog::set_level(spdlog::level::warn);
    return digmap::server::RunTokenCommand({args.begin() + 1, args.end()});
  }
  auto config = digmap::server::ParseCommandLine(args);
  if (!config.ok()) {
    const bool help = absl::IsCancelled(config.status());
    std::fprintf(help ? stdout : stderr, "%s%s",
                 help ? "" : "digmapd: ", std::string(config.status().message()).c_str());
    if (!help) std::fprintf(stderr, "\n%s", digmap::server::UsageText().c_str());
    return help ? 0 : 2;
  }
  spdlog::set_level(spdlog::level::from_str(config->log_level));
  spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ [%t] %v");

  // Block the shutdown signals in every thread; one thread waits for them.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  // A write past RLIMIT_FSIZE (a ulimit -f, a quota-like limit) must fail with EFBIG, which
  // the store reports as a full disk, instead of SIGXFSZ killing the server.
  std::signal(SIGXFSZ, SIG_IGN);

  digmap::server::Daemon daemon(*config);
  if (auto st = daemon.Configure(); !st.ok()) {
    spdlog::critical("configure failed: {}", st.ToString());
    return 1;
  }
  if (auto st = daemon.Start(); !st.ok()) {
    spdlog::critical("start failed: {}", st.ToString());
    return 1;
  }
  std::thread signal_thread([&] {
    int sig = 0;
    sigwait(&signals, &sig);
    spdlog::info("received signal {}", sig);
    daemon.Shutdown(std::chrono::milliseconds(config->shutdown_grace_ms));
  });
  daemon.Wait();
  signal_thread.join();
  spdlog::info("digmapd stopped");
  return 0;
}
