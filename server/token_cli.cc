// The token commands. They open the store directly, so they take the data dir's lock like a
// daemon does (docs/security.md: why offline, and what a running daemon sees).
#include "server/token_cli.h"

#include <unistd.h>

#include <cstdio>
#include <ctime>
#include <filesystem>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "server/access.h"
#include "server/config.h"
#include "server/daemon.h"
#include "server/store/sqlite_store.h"

namespace digmap::server {
namespace {

int Usage(const std::string& why) {
  std::fprintf(stderr, "digmapd token: %s\n%s", why.c_str(), UsageText().c_str());
  return 2;
}

int Fail(const absl::Status& st) {
  std::fprintf(stderr, "digmapd token: %s\n", std::string(st.message()).c_str());
  return 1;
}

std::string Date(std::int64_t unix_s) {
  if (unix_s <= 0) return "-";
  const std::time_t t = unix_s;
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace

int RunTokenCommand(const std::vector<std::string>& args) {
  if (args.empty()) return Usage("which command? create, list or revoke");
  const std::string& command = args[0];
  if (command != "create" && command != "list" && command != "revoke") {
    return Usage(absl::StrCat("unknown command '", command, "'"));
  }
  // The command's own flags; --config / --data-dir (and any daemon flag) go to the config.
  std::vector<std::string> daemon_args;
  std::string role_name, name;
  std::vector<std::int64_t> sites;
  std::optional<std::int64_t> revoke_id;
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](std::string& out) {
      if (i + 1 >= args.size()) return false;
      out = args[++i];
      return true;
    };
    std::string v;
    if (command == "create" && a == "--role") {
      if (!value(role_name)) return Usage("--role needs a value");
    } else if (command == "create" && a == "--name") {
      if (!value(name)) return Usage("--name needs a value");
    } else if (command == "create" && a == "--site") {
      std::int64_t id = 0;
      if (!value(v) || !absl::SimpleAtoi(v, &id)) return Usage("--site needs a site id");
      sites.push_back(id);
    } else if (command == "revoke" && !revoke_id && a.rfind("--", 0) != 0) {
      std::int64_t id = 0;
      if (!absl::SimpleAtoi(a, &id)) return Usage(absl::StrCat("'", a, "' is not a token id"));
      revoke_id = id;
    } else if (a.rfind("--", 0) == 0) {
      daemon_args.push_back(a);
      if (a.find('=') == std::string::npos && i + 1 < args.size()) daemon_args.push_back(args[++i]);
    } else {
      return Usage(absl::StrCat("unexpected argument '", a, "'"));
    }
  }
  if (command == "revoke" && !revoke_id) return Usage("revoke needs a token id");
  std::optional<Role> role;
  if (command == "create") {
    role = RoleFromName(role_name);
    if (!role) return Usage("--role must be admin, operator or vehicle");
  }
  auto config = ParseCommandLine(daemon_args);
  if (!config.ok()) return Usage(std::string(config.status().message()));
  std::error_code ec;
  std::filesystem::create_directories(config->data_dir, ec);
  if (ec) return Fail(absl::FailedPreconditionError(absl::StrCat("data dir: ", ec.message())));
  // A daemon holds the store's one writer; the token commands write it too.
  auto lock = LockDataDir(config->data_dir);
  if (!lock.ok()) return Fail(lock.status());
  auto store = OpenSqliteStore((std::filesystem::path(config->data_dir) / "digmap.db").string());
  int rc = 0;
  if (!store.ok()) {
    rc = Fail(store.status());
  } else if (command == "create") {
    TokenRecord created;
    auto token = CreateToken(**store, *role, sites, name, &created);
    if (!token.ok()) {
      rc = Fail(token.status());
    } else {
      std::fprintf(stderr,
                   "token %lld created: %s, %s%s. It is shown only now; the store keeps its "
                   "SHA-256. A running digmapd sees it after a restart.\n",
                   static_cast<long long>(created.id), created.role.c_str(),
                   created.site_ids.empty()
                       ? "all sites"
                       : absl::StrCat("sites ", absl::StrJoin(created.site_ids, ", ")).c_str(),
                   created.name.empty() ? "" : absl::StrCat(", '", created.name, "'").c_str());
      std::printf("%s\n", token->c_str());
    }
  } else if (command == "list") {
    auto tokens = (*store)->ListTokens();
    if (!tokens.ok()) {
      rc = Fail(tokens.status());
    } else {
      std::printf("%-4s %-8s %-12s %-20s %-20s %s\n", "ID", "ROLE", "SITES", "CREATED", "REVOKED",
                  "NAME");
      for (const TokenRecord& t : *tokens) {
        std::printf("%-4lld %-8s %-12s %-20s %-20s %s\n", static_cast<long long>(t.id),
                    t.role.c_str(),
                    t.site_ids.empty() ? "all" : absl::StrJoin(t.site_ids, ",").c_str(),
                    Date(t.created_unix).c_str(), Date(t.revoked_unix).c_str(), t.name.c_str());
      }
    }
  } else {
    if (auto st = (*store)->RevokeToken(*revoke_id); !st.ok()) {
      rc = Fail(st);
    } else {
      std::fprintf(stderr, "token %lld revoked (a running digmapd drops it at its restart)\n",
                   static_cast<long long>(*revoke_id));
    }
  }
  ::close(*lock);
  return rc;
}

}  // namespace digmap::server
