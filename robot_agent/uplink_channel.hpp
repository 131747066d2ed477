#pragma once
// The one place the agent's gRPC channel is made (TLS will replace the credentials here).
// Channel arguments per docs/agent.md and the reliability anchors: keepalive 10 s / 5 s, pings
// without calls allowed, no limit on pings without data, reconnect backoff 100 ms -> 2 s.
#include <grpcpp/channel.h>

#include <memory>
#include <string>

namespace sightline::agent {

inline constexpr int kKeepaliveTimeMs = 10000;
inline constexpr int kKeepaliveTimeoutMs = 5000;
inline constexpr int kInitialReconnectBackoffMs = 100;
inline constexpr int kMaxReconnectBackoffMs = 2000;

// An insecure channel to `target` (HOST:PORT).
std::shared_ptr<grpc::Channel> MakeUplinkChannel(const std::string& target);

}  // namespace sightline::agent
