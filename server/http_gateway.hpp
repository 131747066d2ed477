#pragma once
// The server's HTTP side (docs/http.md), for browsers and scrapers that cannot speak gRPC: JSON
// for sessions, statistics, trajectories and the pose at a time; PLY for meshes; live poses as
// server-sent events; /metrics for Prometheus; and the web viewer's files. It reads through the
// same store, registry, pose hub, query threads and authentication (server/auth.hpp) as the gRPC
// services.
#include <atomic>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "server/http_connection_gate.hpp"
#include "server/rate_limiter.hpp"
#include "server/service_context.hpp"

namespace httplib {
class Server;
struct Request;
struct Response;
}  // namespace httplib

namespace sightline::server {

struct HttpGatewayConfig {
  std::string web_root;  // the viewer's files ("" = no viewer, the API only)
  std::string tls_cert;  // PEM files: HTTPS when both are set, else plain HTTP
  std::string tls_key;
  int threads = 8;                   // request threads, event streams excluded
  int max_event_streams = 16;        // live pose streams at once; beyond: 503
  int event_interval_ms = 1000;      // statistics events and keep-alive comments
  HttpConnectionLimits connections;  // workers = threads + max_event_streams
};

class HttpGateway {
 public:
  HttpGateway(ServiceContext context, HttpGatewayConfig config);
  ~HttpGateway();  // Stop()s
  HttpGateway(const HttpGateway&) = delete;
  HttpGateway& operator=(const HttpGateway&) = delete;

  // Binds HOST:PORT (port 0: any free port) and starts serving; returns the bound port, or 0 with
  // *error set.
  int Start(const std::string& host, int port, std::string* error);
  // Ends event streams, stops accepting, joins. Idempotent.
  void Stop();

  size_t event_streams() const { return event_streams_.load(); }
  uint64_t requests() const { return requests_.load(); }

 private:
  void Routes();
  std::optional<Principal> Authenticate(const httplib::Request& req, httplib::Response& res) const;
  std::shared_ptr<Session> Access(const httplib::Request& req, httplib::Response& res,
                                  Action action, const std::string& name,
                                  std::optional<Principal>* principal = nullptr) const;

  ServiceContext context_;
  HttpGatewayConfig config_;
  const bool tls_;                  // HTTPS (cookies are then marked Secure)
  SSL_CTX* tls_context_ = nullptr;  // HTTPS only
  std::string tls_error_;           // why the certificate and key cannot be used
  std::unique_ptr<httplib::Server> http_;
  std::unique_ptr<HttpConnectionGate> gate_;
  std::thread thread_;
  std::atomic<bool> stopping_{false};
  std::atomic<size_t> event_streams_{0};
  std::atomic<uint64_t> requests_{0};
  // Sign-in attempts per client address: a token is 256 random bits, so guessing is hopeless,
  // but each attempt costs a lookup and a log line.
  static constexpr double kLoginsPerSecond = 2;
  static constexpr double kLoginBurst = 20;
  mutable RateLimiter login_limiter_{kLoginsPerSecond, kLoginBurst};
};

}  // namespace sightline::server
