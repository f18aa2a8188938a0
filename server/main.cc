// digmapd: the digmap map server.
#include <csignal>
#include <cstdio>
#include <thread>

#include <spdlog/spdlog.h>

#include "server/config.h"
#include "server/daemon.h"

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  auto config = digmap::server::ParseCommandLine(args);
  if (!config.ok()) {
    const bool help = absl::IsCancelled(config.status());
    std::fprintf(help ? stdout : stderr, "%s%s", help ? "" : "digmapd: ",
                 std::string(config.status().message()).c_str());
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
