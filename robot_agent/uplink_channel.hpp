#pragma once
// The one place the agent's gRPC channel is made: TLS (mutual with a client certificate) and
// the bearer token per docs/security.md, plaintext only when explicitly configured.
// Channel arguments per docs/agent.md and the reliability anchors: keepalive 10 s / 5 s, pings
// without calls allowed, no limit on pings without data, reconnect backoff 100 ms -> 2 s.
#include <grpcpp/channel.h>

#include <memory>
#include <string>

#include "proto/wire/channel_security.hpp"

namespace sightline::agent {

inline constexpr int kKeepaliveTimeMs = 10000;
inline constexpr int kKeepaliveTimeoutMs = 5000;
inline constexpr int kInitialReconnectBackoffMs = 100;
inline constexpr int kMaxReconnectBackoffMs = 2000;

// A channel to `target` (HOST:PORT) secured per `security`.
std::shared_ptr<grpc::Channel> MakeUplinkChannel(const std::string& target,
                                                 const wire::ChannelSecurity& security);

}  // namespace sightline::agent
