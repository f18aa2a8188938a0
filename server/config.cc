// Parsing of digmapd's config file and flags.
#include "server/config.h"

#include <charconv>
#include <fstream>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "absl/strings/string_view.h"
#include "absl/strings/strip.h"

namespace digmap::server {
namespace {

absl::StatusOr<std::int64_t> ParseInt(absl::string_view key, absl::string_view value) {
  std::int64_t v = 0;
  const auto* end = value.data() + value.size();
  auto [ptr, ec] = std::from_chars(value.data(), end, v);
  if (ec != std::errc() || ptr != end) {
    return absl::InvalidArgumentError(absl::StrCat(key, ": not an integer: '", value, "'"));
  }
  return v;
}

absl::StatusOr<bool> ParseBool(absl::string_view key, absl::string_view value) {
  const std::string v = absl::AsciiStrToLower(value);
  if (v == "true" || v == "on" || v == "yes" || v == "1") return true;
  if (v == "false" || v == "off" || v == "no" || v == "0") return false;
  return absl::InvalidArgumentError(absl::StrCat(key, ": not true/false: '", value, "'"));
}

}  // namespace

absl::Status ServerConfig::Validate() const {
  if (listen_address.empty()) return absl::InvalidArgumentError("listen_address is empty");
  if (listen_address.find(':') == std::string::npos) {
    return absl::InvalidArgumentError(
        absl::StrCat("listen_address must be host:port, got '", listen_address, "'"));
  }
  if (data_dir.empty()) return absl::InvalidArgumentError("data_dir is empty");
  static constexpr const char* kLevels[] = {"trace", "debug",    "info", "warn",
                                            "error", "critical", "off"};
  bool level_ok = false;
  for (auto l : kLevels) level_ok |= (l == log_level);
  if (!level_ok)
    return absl::InvalidArgumentError(absl::StrCat("unknown log_level '", log_level, "'"));
  if (workers < 1 || workers > 64) return absl::InvalidArgumentError("workers must be in [1, 64]");
  if (rpc_min_pollers < 1 || rpc_max_pollers < rpc_min_pollers || rpc_max_pollers > 256) {
    return absl::InvalidArgumentError("rpc_min_pollers must be >= 1 and <= rpc_max_pollers <= 256");
  }
  if (shutdown_grace_ms < 0 || shutdown_grace_ms > 600000) {
    return absl::InvalidArgumentError("shutdown_grace_ms must be in [0, 600000]");
  }
  if (max_upload_bytes < 1024)
    return absl::InvalidArgumentError("max_upload_bytes must be >= 1024");
  if (max_site_cells < 1) return absl::InvalidArgumentError("max_site_cells must be >= 1");
  if (max_rss_mb < 0 || max_rss_mb > (std::int64_t{1} << 24)) {
    return absl::InvalidArgumentError("max_rss_mb must be in [0, 16777216] (0 = off)");
  }
  if (upload_idle_timeout_s < 1 || upload_idle_timeout_s > 86400) {
    return absl::InvalidArgumentError("upload_idle_timeout_s must be in [1, 86400]");
  }
  if (max_queued_uploads < 1 || max_queued_uploads > 100000) {
    return absl::InvalidArgumentError("max_queued_uploads must be in [1, 100000]");
  }
  if (backup_keep < 1 || backup_keep > 1000) {
    return absl::InvalidArgumentError("backup_keep must be in [1, 1000]");
  }
  if (max_message_bytes < (1 << 20) || max_message_bytes > (std::int64_t{1} << 31) - 1) {
    return absl::InvalidArgumentError("max_message_bytes must be in [1 MiB, 2 GiB)");
  }
  if (auth != "on" && auth != "off" && auth != "auto") {
    return absl::InvalidArgumentError(
        absl::StrCat("auth must be on, off or auto, got '", auth, "'"));
  }
  if (tls_cert.empty() != tls_key.empty()) {
    return absl::InvalidArgumentError("tls_cert and tls_key go together: set both or neither");
  }
  if (!tls_client_ca.empty() && tls_cert.empty()) {
    return absl::InvalidArgumentError("tls_client_ca (mTLS) needs tls_cert and tls_key");
  }
  return absl::OkStatus();
}

absl::Status ApplySetting(ServerConfig& config, absl::string_view raw_key,
                          absl::string_view value) {
  const std::string key = absl::StrReplaceAll(raw_key, {{"-", "_"}});
  if (key == "listen_address" || key == "listen") {
    config.listen_address = std::string(value);
  } else if (key == "data_dir") {
    config.data_dir = std::string(value);
  } else if (key == "log_level") {
    config.log_level = absl::AsciiStrToLower(value);
  } else if (key == "default_model_file") {
    config.default_model_file = std::string(value);
  } else if (key == "default_surface_model_file") {
    config.default_surface_model_file = std::string(value);
  } else if (key == "port_file") {
    config.port_file = std::string(value);
  } else if (key == "auth") {
    config.auth = absl::AsciiStrToLower(value);
  } else if (key == "tls_cert") {
    config.tls_cert = std::string(value);
  } else if (key == "tls_key") {
    config.tls_key = std::string(value);
  } else if (key == "tls_client_ca") {
    config.tls_client_ca = std::string(value);
  } else if (key == "trusted_network") {
    auto v = ParseBool(key, value);
    if (!v.ok()) return v.status();
    config.trusted_network = *v;
  } else if (key == "workers") {
    auto v = ParseInt(key, value);
    if (!v.ok()) return v.status();
    config.workers = static_cast<int>(*v);
  } else if (key == "rpc_min_pollers" || key == "rpc_max_pollers") {
    auto v = ParseInt(key, value);
    if (!v.ok()) return v.status();
    (key == "rpc_min_pollers" ? config.rpc_min_pollers : config.rpc_max_pollers) =
        static_cast<int>(*v);
  } else if (key == "backup_keep" || key == "max_queued_uploads" ||
             key == "upload_idle_timeout_s") {
    auto v = ParseInt(key, value);
    if (!v.ok()) return v.status();
    (key == "backup_keep"          ? config.backup_keep
     : key == "max_queued_uploads" ? config.max_queued_uploads
                                   : config.upload_idle_timeout_s) = static_cast<int>(*v);
  } else if (key == "metrics_address") {
    config.metrics_address = std::string(value);
  } else if (key == "shutdown_grace_ms") {
    auto v = ParseInt(key, value);
    if (!v.ok()) return v.status();
    config.shutdown_grace_ms = static_cast<int>(*v);
  } else if (key == "max_upload_bytes" || key == "max_site_cells" || key == "max_rss_mb") {
    auto v = ParseInt(key, value);
    if (!v.ok()) return v.status();
    (key == "max_upload_bytes" ? config.max_upload_bytes
     : key == "max_site_cells" ? config.max_site_cells
                               : config.max_rss_mb) = *v;
  } else if (key == "max_message_bytes") {
    auto v = ParseInt(key, value);
    if (!v.ok()) return v.status();
    config.max_message_bytes = *v;
  } else {
    return absl::InvalidArgumentError(absl::StrCat("unknown setting '", raw_key, "'"));
  }
  return absl::OkStatus();
}

absl::StatusOr<ServerConfig> LoadConfigFile(const std::string& path, ServerConfig base) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open config file '", path, "'"));
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    absl::string_view s = line;
    if (auto hash = s.find('#'); hash != absl::string_view::npos) s = s.substr(0, hash);
    s = absl::StripAsciiWhitespace(s);
    if (s.empty()) continue;
    const auto eq = s.find('=');
    if (eq == absl::string_view::npos) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ":", line_no, ": expected 'key = value'"));
    }
    const auto key = absl::StripAsciiWhitespace(s.substr(0, eq));
    auto value = absl::StripAsciiWhitespace(s.substr(eq + 1));
    if (value.size() >= 2 && value.front() == '"' && value.back() == '"') {
      value = value.substr(1, value.size() - 2);
    }
    if (auto st = ApplySetting(base, key, value); !st.ok()) {
      return absl::InvalidArgumentError(absl::StrCat(path, ":", line_no, ": ", st.message()));
    }
  }
  return base;
}

std::string UsageText() {
  return "usage: digmapd [--config FILE] [--listen HOST:PORT] [--data-dir DIR]\n"
         "               [--log-level LEVEL] [--workers N] [--max-message-bytes N]\n"
         "               [--shutdown-grace-ms N] [--max-upload-bytes N]\n"
         "               [--max-site-cells N] [--max-rss-mb N] [--default-model-file FILE]\n"
         "               [--default-surface-model-file FILE]\n"
         "               [--port-file FILE] [--rpc-min-pollers N] [--rpc-max-pollers N]\n"
         "               [--auth on|off|auto] [--tls-cert FILE --tls-key FILE]\n"
         "               [--tls-client-ca FILE] [--trusted-network true|false]\n"
         "       digmapd token create --role admin|operator|vehicle [--site ID]...\n"
         "                            [--name TEXT] [--data-dir DIR | --config FILE]\n"
         "       digmapd token list [--data-dir DIR | --config FILE]\n"
         "       digmapd token revoke ID [--data-dir DIR | --config FILE]\n"
         "Flags override the config file. SIGINT/SIGTERM shut down gracefully.\n"
         "The token commands work on the data dir's store directly, while no digmapd\n"
         "runs on it; a running daemon sees token changes after a restart.\n";
}

absl::StatusOr<ServerConfig> ParseCommandLine(const std::vector<std::string>& args) {
  // First pass: find --config so the file is the base and flags override it.
  ServerConfig config;
  std::vector<std::pair<std::string, std::string>> settings;
  for (std::size_t i = 0; i < args.size(); ++i) {
    absl::string_view a = args[i];
    if (a == "--help" || a == "-h") return absl::CancelledError(UsageText());
    if (!absl::ConsumePrefix(&a, "--")) {
      return absl::InvalidArgumentError(absl::StrCat("unexpected argument '", a, "'"));
    }
    std::string key, value;
    if (auto eq = a.find('='); eq != absl::string_view::npos) {
      key = std::string(a.substr(0, eq));
      value = std::string(a.substr(eq + 1));
    } else {
      if (i + 1 >= args.size()) {
        return absl::InvalidArgumentError(absl::StrCat("flag --", a, " needs a value"));
      }
      key = std::string(a);
      value = args[++i];
    }
    if (key == "config") {
      auto loaded = LoadConfigFile(value, config);
      if (!loaded.ok()) return loaded.status();
      config = *loaded;
    } else {
      settings.emplace_back(key, value);
    }
  }
  for (const auto& [k, v] : settings) {
    if (auto st = ApplySetting(config, k, v); !st.ok()) return st;
  }
  if (auto st = config.Validate(); !st.ok()) return st;
  return config;
}

}  // namespace digmap::server
