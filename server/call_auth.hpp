#pragma once
// Authentication of one gRPC call (docs/security.md). The token is read from that call's own
// `authorization` metadata, in the handler; nothing is taken from properties accumulated on the
// connection's AuthContext (they pile up across calls on one connection: grpc#28809), and no
// AuthMetadataProcessor is used (on insecure credentials it aborts the process in gRPC 1.51).
#include <grpcpp/server_context.h>
#include <grpcpp/support/status.h>

#include <optional>
#include <string>

#include "server/auth.hpp"
#include "server/rate_limiter.hpp"
#include "server/session.hpp"

namespace sightline::server {

// The peer's client certificate as the tenant check sees it.
struct PeerCertificate {
  bool presented = false;  // false: plaintext, or TLS without a client certificate
  std::string tenant;      // from its SAN URI spiffe://TENANT/NAME; "" when it names none
};
PeerCertificate PeerCert(const grpc::ServerContextBase& context);

// The call's principal: Authenticate on its `authorization` value, then bound to the peer's
// certificate: a token of another tenant than the certificate's is PERMISSION_DENIED. When
// `limiter` is given, the call is charged to its token's bucket: RESOURCE_EXHAUSTED when empty.
AuthResult AuthenticateCall(const Authenticator& auth, const grpc::ServerContextBase& context,
                            RateLimiter* limiter);

// The facts Authorize checks, of a session that exists; null for none.
inline std::optional<SessionOwnership> OwnershipOf(const Session* session) {
  if (!session) return std::nullopt;
  return SessionOwnership{session->row().tenant, session->row().owner};
}

inline grpc::Status ToStatus(const AuthStatus& status) {
  return status.ok() ? grpc::Status::OK
                     : grpc::Status(static_cast<grpc::StatusCode>(status.code), status.message);
}

}  // namespace sightline::server
