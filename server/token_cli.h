// `digmapd token create|list|revoke`: the API tokens of a data dir's store, offline.
#pragma once

#include <string>
#include <vector>

namespace digmap::server {

// Runs a token command (args after "token"). Returns the exit status: 0 done, 1 the store
// refused (or a daemon runs on the data dir), 2 a usage error. Only `create` prints a token:
// on stdout, alone, the one time it exists outside the client.
int RunTokenCommand(const std::vector<std::string>& args);

}  // namespace digmap::server
