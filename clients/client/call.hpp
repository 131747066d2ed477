#pragma once
// One call to a server: its deadline, and its failure as one line for a person.
#include <grpcpp/client_context.h>
#include <grpcpp/support/status.h>

#include <memory>
#include <string>
#include <string_view>

#include "clients/client/channel.hpp"

namespace sightline::client {

// Unary map queries answer within 2 s on the server; the client waits 5 s (reliability §0).
inline constexpr int kDefaultDeadlineMs = 5000;

struct CallOptions {
  ServerAddress server;                  // where the calls go (for messages too)
  int deadline_ms = kDefaultDeadlineMs;  // per call, from its start; > 0
  wire::ChannelSecurity security;        // TLS and the token (docs/security.md)
};

// A context whose deadline is `deadline_ms` from now. Unary calls and bounded streams
// (GetMesh) take one; Subscribe, an endless stream, does not (see WaitForConnection).
std::unique_ptr<grpc::ClientContext> MakeCallContext(int deadline_ms);

// The canonical name of a status code, e.g. "INVALID_ARGUMENT"; "UNKNOWN_CODE" when unknown.
std::string_view StatusCodeName(grpc::StatusCode code);

// One line saying why a call failed (status not OK):
//   UNAVAILABLE        "cannot reach the server at HOST:PORT (is sightline-server running?)"
//   NOT_FOUND          the server's message, e.g. "no session named 'x'"
//   DEADLINE_EXCEEDED  "the server did not answer within N ms"
//   any other          "CODE: message", e.g. "INVALID_ARGUMENT: bad box"
// Line breaks in the server's message are replaced by spaces so it stays one line.
std::string DescribeError(const grpc::Status& status, const CallOptions& options);

}  // namespace sightline::client
