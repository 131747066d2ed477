#pragma once
// The connection to a Sightline server: its address, the channel, and waiting for it to connect.
#include <grpcpp/channel.h>
#include <grpcpp/support/status.h>

#include <memory>
#include <string>
#include <string_view>

#include "proto/wire/channel_security.hpp"

namespace sightline::client {

inline constexpr std::string_view kDefaultServer = "127.0.0.1:50051";

// HOST:PORT of a server. IPv6 literals are written in brackets, "[::1]:50051".
struct ServerAddress {
  std::string host;  // DNS name, IPv4 literal, or IPv6 literal without the brackets
  int port = 0;      // 1..65535

  // The gRPC target and the text of messages: "host:port", or "[v6]:port".
  std::string Target() const;
};

struct ServerAddressParse {
  ServerAddress address;
  std::string error;  // empty on success, e.g. "expected HOST:PORT, got 'localhost'"
  bool ok() const { return error.empty(); }
};

// Parses HOST:PORT (the port 1..65535, the host non-empty without spaces).
ServerAddressParse ParseServerAddress(std::string_view text);

// The channel every call to `server` goes through: TLS and the bearer token per `security`
// (plaintext only when it says so). Keepalive pings detect a vanished server on long streams.
std::shared_ptr<grpc::Channel> MakeChannel(const ServerAddress& server,
                                           const wire::ChannelSecurity& security);

// Connects `channel` and waits for it to be ready: OK; UNAVAILABLE when a connection attempt
// failed (nothing listening, refused, unresolvable); DEADLINE_EXCEEDED when neither happened
// within `deadline_ms`. For streams that carry no deadline of their own (Poses.Subscribe).
grpc::Status WaitForConnection(grpc::Channel& channel, int deadline_ms);

}  // namespace sightline::client
