#include "clients/client/channel.hpp"

#include <grpcpp/create_channel.h>
#include <grpcpp/security/credentials.h>
#include <grpcpp/support/channel_arguments.h>

#include <charconv>
#include <chrono>

namespace sightline::client {
namespace {

// Replies bigger than gRPC's 4 MiB receive default are expected: a full mesh chunk (65536
// triangles with positions and normals) is ~5 MiB, an hour's trajectory at 30 Hz ~20 MiB.
constexpr int kMaxReceiveBytes = 256 * 1024 * 1024;
// As the agent (reliability §1.4): a ping every 10 s, the connection dropped 5 s after an
// unanswered one, also while no data moves (a quiet Subscribe stream).
constexpr int kKeepaliveTimeMs = 10'000;
constexpr int kKeepaliveTimeoutMs = 5'000;

}  // namespace

std::string ServerAddress::Target() const {
  const bool v6 = host.find(':') != std::string::npos;
  return (v6 ? "[" + host + "]" : host) + ":" + std::to_string(port);
}

ServerAddressParse ParseServerAddress(std::string_view text) {
  ServerAddressParse result;
  const std::string expected = "expected HOST:PORT, got '" + std::string(text) + "'";
  const size_t colon = text.rfind(':');
  if (colon == std::string_view::npos) {
    result.error = expected;
    return result;
  }
  std::string_view host = text.substr(0, colon);
  const std::string_view port = text.substr(colon + 1);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
  } else if (host.find(':') != std::string_view::npos) {
    result.error = expected + " (write IPv6 addresses in brackets: [::1]:50051)";
    return result;
  }
  if (host.empty() || host.find_first_of(" \t[]/") != std::string_view::npos) {
    result.error = expected;
    return result;
  }
  int port_number = 0;
  const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), port_number);
  if (port.empty() || ec != std::errc() || end != port.data() + port.size() || port_number < 1 ||
      port_number > 65535) {
    result.error =
        "port must be 1..65535, got '" + std::string(port) + "' in '" + std::string(text) + "'";
    return result;
  }
  result.address = {std::string(host), port_number};
  return result;
}

std::shared_ptr<grpc::Channel> MakeChannel(const ServerAddress& server,
                                           const wire::ChannelSecurity& security) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(kMaxReceiveBytes);
  args.SetInt(GRPC_ARG_KEEPALIVE_TIME_MS, kKeepaliveTimeMs);
  args.SetInt(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, kKeepaliveTimeoutMs);
  args.SetInt(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  args.SetInt(GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA, 0);
  return wire::MakeSecureChannel(server.Target(), security, args);
}

grpc::Status WaitForConnection(grpc::Channel& channel, int deadline_ms) {
  const auto deadline = std::chrono::system_clock::now() + std::chrono::milliseconds(deadline_ms);
  grpc_connectivity_state state = channel.GetState(/*try_to_connect=*/true);
  while (state != GRPC_CHANNEL_READY) {
    if (state == GRPC_CHANNEL_TRANSIENT_FAILURE || state == GRPC_CHANNEL_SHUTDOWN)
      return grpc::Status(grpc::StatusCode::UNAVAILABLE, "failed to connect");
    if (!channel.WaitForStateChange(state, deadline))
      return grpc::Status(grpc::StatusCode::DEADLINE_EXCEEDED, "not connected in time");
    state = channel.GetState(/*try_to_connect=*/true);
  }
  return grpc::Status::OK;
}

}  // namespace sightline::client
