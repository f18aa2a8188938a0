// absl::Status <-> grpc::Status (the codes map one to one).
#pragma once

#include <grpcpp/support/status.h>

#include <string>
#include <string_view>

#include "absl/status/status.h"

namespace digmap::server {

// Longest status message sent [bytes]. A message travels in the trailing metadata, whose
// size clients cap (8 KiB by default in gRPC): an error that echoes a large input must not
// turn into the client's RESOURCE_EXHAUSTED "metadata size exceeds limit".
inline constexpr std::size_t kMaxStatusMessageBytes = 1024;

// `message` cut to kMaxStatusMessageBytes at a UTF-8 character boundary, with the count of
// the bytes left out.
[[nodiscard]] inline std::string TruncatedMessage(std::string_view message) {
  if (message.size() <= kMaxStatusMessageBytes) return std::string(message);
  std::size_t cut = kMaxStatusMessageBytes - 40;
  while (cut > 0 && (static_cast<unsigned char>(message[cut]) & 0xC0) == 0x80) --cut;
  return std::string(message.substr(0, cut)) + "... (" +
         std::to_string(message.size() - cut) + " more bytes)";
}

[[nodiscard]] inline grpc::Status ToGrpc(const absl::Status& st) {
  if (st.ok()) return grpc::Status::OK;
  const absl::string_view m = st.message();
  return grpc::Status(static_cast<grpc::StatusCode>(st.code()),
                      TruncatedMessage(std::string_view(m.data(), m.size())));
}

}  // namespace digmap::server
