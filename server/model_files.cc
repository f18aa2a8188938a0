// Default model file lookup.
#include "server/model_files.h"

#include <filesystem>
#include <system_error>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace digmap::server {

absl::StatusOr<std::string> ResolveModelFile(const std::string& configured,
                                             std::string_view file_name,
                                             std::string_view config_key) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!configured.empty()) {
    if (fs::is_regular_file(configured, ec)) return configured;
    return absl::NotFoundError(
        absl::StrCat(std::string(config_key), " '", configured, "' does not exist or is not a file"));
  }
  std::vector<std::string> tried;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path dir = exe.parent_path();
    for (const fs::path& candidate :
         {dir.parent_path() / std::string(file_name),
          dir.parent_path() / "share" / "digmap" / std::string(file_name)}) {
      if (fs::is_regular_file(candidate, ec)) return candidate.lexically_normal().string();
      tried.push_back(candidate.lexically_normal().string());
    }
  }
  return absl::NotFoundError(absl::StrCat(
      "no ", std::string(file_name), " found (looked at ", tried.empty() ? "nothing" : absl::StrJoin(tried, ", "),
      "); build the project (digmap-train-default writes it) or set ",
      std::string(config_key)));
}

}  // namespace digmap::server
