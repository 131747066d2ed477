#include "server/call_auth.hpp"

#include <grpc/grpc_security_constants.h>
#include <grpcpp/security/auth_context.h>

#include <cstdio>
#include <cstdlib>
#include <map>
#include <mutex>
#include <string_view>

namespace sightline::server {

PeerCertificate PeerCert(const grpc::ServerContextBase& context) {
  PeerCertificate cert;
  const std::shared_ptr<const grpc::AuthContext> auth = context.auth_context();
  if (!auth) return cert;
  cert.presented = !auth->FindPropertyValues(GRPC_X509_PEM_CERT_PROPERTY_NAME).empty();
  constexpr std::string_view kSpiffe = "spiffe://";
  for (const grpc::string_ref& value : auth->FindPropertyValues(GRPC_X509_SAN_PROPERTY_NAME)) {
    const std::string_view san(value.data(), value.size());
    if (san.substr(0, kSpiffe.size()) != kSpiffe) continue;
    const std::string_view rest = san.substr(kSpiffe.size());
    cert.tenant = std::string(rest.substr(0, rest.find('/')));
    break;
  }
  return cert;
}

AuthResult AuthenticateCall(const Authenticator& auth, const grpc::ServerContextBase& context,
                            RateLimiter* limiter) {
  std::string_view authorization;
  const auto& metadata = context.client_metadata();
  if (auto it = metadata.find("authorization"); it != metadata.end())
    authorization = std::string_view(it->second.data(), it->second.size());
  AuthResult result = auth.Authenticate(authorization, UnixNowNs());
  // Test only: the negative control of tests/integration/test_security.cpp. It keeps the first
  // principal seen on each connection, the mistake of trusting connection-level AuthContext
  // properties (grpc#28809), so that the per-call test can show it would catch it.
  static const bool per_connection = [] {
    const char* v = std::getenv("SIGHTLINE_TEST_AUTH_PER_CONNECTION");
    const bool on = v && std::string_view(v) == "1";
    if (on)
      std::fprintf(stderr,
                   "sightline-server: TEST SWITCH SIGHTLINE_TEST_AUTH_PER_CONNECTION=1 "
                   "is on: tenants leak across calls\n");
    return on;
  }();
  if (per_connection && result.status.ok()) {
    static std::mutex mutex;
    static std::map<std::string, AuthResult> first;
    std::lock_guard lock(mutex);
    result = first.try_emplace(context.peer(), result).first->second;
  }
  if (!result.status.ok() || auth.no_auth()) return result;
  const PeerCertificate cert = PeerCert(context);
  // Fails closed: a certificate that binds no tenant would let any certificate the CA ever
  // issued carry any tenant's token.
  if (cert.presented && cert.tenant.empty() && !auth.allow_untenanted_client_certs()) {
    result.status = {grpc::StatusCode::PERMISSION_DENIED,
                     "the client certificate binds no tenant (no SAN URI spiffe://TENANT/NAME); "
                     "the server refuses such certificates unless started with "
                     "--allow-untenanted-client-certs"};
    return result;
  }
  if (!cert.tenant.empty() && cert.tenant != result.principal.tenant) {
    result.status = {grpc::StatusCode::PERMISSION_DENIED,
                     "the token's tenant is not the tenant of the client certificate"};
    return result;
  }
  if (limiter &&
      limiter->Take(result.principal.token_id, /*reserve=*/false, std::chrono::steady_clock::now())
              .count() > 0)
    result.status = {grpc::StatusCode::RESOURCE_EXHAUSTED,
                     "token " + std::to_string(result.principal.token_id) + " exceeds " +
                         std::to_string(static_cast<int>(limiter->rate_per_s())) +
                         " calls/s: retry later"};
  return result;
}

}  // namespace sightline::server
