#include "server/http_gateway.hpp"

#include <httplib.h>
#include <sys/socket.h>

#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <future>
#include <sstream>

#include "core/ply_writer.hpp"
#include "server/call_auth.hpp"
#include "server/http_json.hpp"
#include "server/http_pose_events.hpp"
#include "server/map_mesh.hpp"
#include "server/metrics_text.hpp"
#include "server/pose_at.hpp"
#include "server/request_checks.hpp"

namespace sightline::server {

// httplib's parser and routes, with connections handled by HttpConnectionGate: each accepted
// socket goes to the gate, which calls back ServeRequest once a request's head is in.
class GatedServer : public httplib::Server {
 public:
  void set_gate(HttpConnectionGate* gate) { gate_ = gate; }
  bool ServeRequest(httplib::Stream& stream, bool last, bool& closed) {
    return process_request(stream, last, closed, nullptr);
  }
  // httplib listens with a backlog of 5: a burst of connections beyond it waits for SYN
  // retransmits (1 s and more). listen() again on the bound socket sets a new one.
  void SetBacklog(int connections) { ::listen(svr_sock_.load(), connections); }

 private:
  bool process_and_close_socket(socket_t sock) override {
    gate_->Admit(sock);
    return true;
  }
  HttpConnectionGate* gate_ = nullptr;
};
namespace {

constexpr const char* kJson = "application/json";
constexpr const char* kSessionPath = "/api/v1/sessions/([A-Za-z0-9._-]{1,64})";

void SendJson(httplib::Response& res, const nlohmann::json& body) {
  res.set_content(body.dump(), kJson);
}

// An error as JSON: {"error": message, "code": the gRPC status name it corresponds to}.
void SendError(httplib::Response& res, int http_status, const char* code,
               const std::string& message) {
  res.status = http_status;
  SendJson(res, {{"error", message}, {"code", code}});
}

void SendNotFound(httplib::Response& res, const std::string& name) {
  SendError(res, 404, "NOT_FOUND", "no session named '" + name + "'");
}

void SendBusy(httplib::Response& res) {
  res.set_header("Retry-After", "1");
  SendError(res, 503, "RESOURCE_EXHAUSTED", "the server is busy, retry later");
}

void SendStorageError(httplib::Response& res, const std::string& error) {
  if (error.find("interrupted") != std::string::npos || error.find("budget") != std::string::npos)
    return SendError(res, 504, "DEADLINE_EXCEEDED", "the query took longer than the server allows");
  SendError(res, 500, "INTERNAL", "storage: " + error);
}

// Runs `query` on a query thread (SQLite reads share those threads and their bound with the gRPC
// services) and waits for it; false when the queue is full.
template <typename Query>
bool OnQueryThread(QueryPool* pool, Query&& query) {
  auto done = std::make_shared<std::promise<void>>();
  std::future<void> finished = done->get_future();
  if (!pool->Post([&query, done] {
        query();
        done->set_value();
      }))
    return false;
  finished.wait();
  return true;
}

// An integer query parameter; `fallback` when absent. false (and an error sent) when malformed.
bool IntParam(const httplib::Request& req, httplib::Response& res, const char* name,
              int64_t fallback, int64_t* out) {
  *out = fallback;
  if (!req.has_param(name)) return true;
  const std::string text = req.get_param_value(name);
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), *out);
  if (ec != std::errc() || end != text.data() + text.size()) {
    SendError(res, 400, "INVALID_ARGUMENT",
              std::string("parameter '") + name + "' must be an integer, got '" + text + "'");
    return false;
  }
  return true;
}

// A finite number parameter. false (and an error sent) when malformed.
bool DoubleParam(const httplib::Request& req, httplib::Response& res, const char* name,
                 double* out) {
  const std::string text = req.get_param_value(name);
  char* end = nullptr;
  *out = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(*out)) {
    SendError(res, 400, "INVALID_ARGUMENT",
              std::string("parameter '") + name + "' must be a number, got '" + text + "'");
    return false;
  }
  return true;
}

// box=min_x,min_y,min_z,max_x,max_y,max_z into the request (validated by CheckMeshRequest).
bool BoxParam(const httplib::Request& req, httplib::Response& res, v1::MeshRequest* request) {
  if (!req.has_param("box")) return true;
  std::vector<double> v;
  std::stringstream in(req.get_param_value("box"));
  for (std::string item; std::getline(in, item, ',');) {
    char* end = nullptr;
    const double x = std::strtod(item.c_str(), &end);
    if (item.empty() || end != item.c_str() + item.size()) break;
    v.push_back(x);
  }
  if (v.size() != 6 || !in.eof()) {
    SendError(res, 400, "INVALID_ARGUMENT",
              "parameter 'box' must be six numbers: min_x,min_y,min_z,max_x,max_y,max_z");
    return false;
  }
  v1::Box* box = request->mutable_box();
  box->set_min_x(v[0]);
  box->set_min_y(v[1]);
  box->set_min_z(v[2]);
  box->set_max_x(v[3]);
  box->set_max_y(v[4]);
  box->set_max_z(v[5]);
  return true;
}

std::string Event(const char* name, const nlohmann::json& data) {
  return std::string("event: ") + name + "\ndata: " + data.dump() + "\n\n";
}

uint64_t DatabaseBytes(const std::string& path) {
  uint64_t total = 0;
  for (const std::string& file : {path, path + "-wal"}) {
    std::error_code ec;
    const auto size = std::filesystem::file_size(file, ec);
    if (!ec) total += size;
  }
  return total;
}

constexpr const char* kCookie = "sightline_token";

// The request's token: its Authorization header, else the viewer's cookie (a browser's
// EventSource cannot set headers). "" when neither is there.
std::string AuthorizationOf(const httplib::Request& req) {
  if (req.has_header("Authorization")) return req.get_header_value("Authorization");
  const std::string cookies = req.get_header_value("Cookie");
  for (size_t start = 0; start < cookies.size();) {
    size_t end = cookies.find(';', start);
    if (end == std::string::npos) end = cookies.size();
    std::string item = cookies.substr(start, end - start);
    item.erase(0, item.find_first_not_of(' '));
    if (item.rfind(std::string(kCookie) + "=", 0) == 0)
      return "Bearer " + item.substr(std::strlen(kCookie) + 1);
    start = end + 1;
  }
  return "";
}

void SendAuthError(httplib::Response& res, const AuthStatus& status) {
  switch (status.code) {
    case 16:
      res.set_header("WWW-Authenticate", "Bearer realm=\"sightline\"");
      return SendError(res, 401, "UNAUTHENTICATED", status.message);
    case 7:
      return SendError(res, 403, "PERMISSION_DENIED", status.message);
    case 5:
      return SendError(res, 404, "NOT_FOUND", status.message);
    case 8:
      res.set_header("Retry-After", "1");
      return SendError(res, 429, "RESOURCE_EXHAUSTED", status.message);
    default:
      return SendError(res, 500, "INTERNAL", status.message);
  }
}

}  // namespace

// The principal of the request, charged to its token's request budget; nullopt (and the error
// sent) when it has none or has used its budget. Same rules as gRPC: server/auth.hpp.
std::optional<Principal> HttpGateway::Authenticate(const httplib::Request& req,
                                                   httplib::Response& res) const {
  AuthResult result = context_.auth->Authenticate(AuthorizationOf(req), UnixNowNs());
  if (result.status.ok() && context_.call_limiter &&
      context_.call_limiter
              ->Take(result.principal.token_id, false, std::chrono::steady_clock::now())
              .count() > 0)
    result.status = {8, "too many requests for this token, retry later"};
  if (!result.status.ok()) {
    SendAuthError(res, result.status);
    return std::nullopt;
  }
  return result.principal;
}

// The session `name` if the request's principal may do `action` on it; null (and the error
// sent) otherwise. Another tenant's session is "not found", exactly like a missing one.
std::shared_ptr<Session> HttpGateway::Access(const httplib::Request& req, httplib::Response& res,
                                             Action action, const std::string& name,
                                             std::optional<Principal>* principal) const {
  std::optional<Principal> who = Authenticate(req, res);
  if (!who) return nullptr;
  std::shared_ptr<Session> session = context_.registry->Find(name);
  const std::optional<SessionOwnership> ownership = OwnershipOf(session.get());
  if (const AuthStatus status = Authorize(*who, action, name, ownership ? &*ownership : nullptr);
      !status.ok()) {
    SendAuthError(res, status);
    return nullptr;
  }
  if (!session) {
    SendNotFound(res, name);
    return nullptr;
  }
  if (principal) *principal = std::move(who);
  return session;
}

HttpGateway::HttpGateway(ServiceContext context, HttpGatewayConfig config)
    : context_(context),
      config_(std::move(config)),
      tls_(!config_.tls_cert.empty() && !config_.tls_key.empty()) {
  if (tls_) {
    tls_context_ = SSL_CTX_new(TLS_server_method());
    // The suites gRPC takes: TLS 1.2 with forward secrecy and AEAD only (no CBC, no SHA-1
    // MACs); TLS 1.3's suites are all AEAD.
    if (!tls_context_ || SSL_CTX_set_min_proto_version(tls_context_, TLS1_2_VERSION) != 1 ||
        SSL_CTX_set_cipher_list(tls_context_,
                                "ECDHE-ECDSA-AES128-GCM-SHA256:ECDHE-RSA-AES128-GCM-SHA256:"
                                "ECDHE-ECDSA-AES256-GCM-SHA384:ECDHE-RSA-AES256-GCM-SHA384:"
                                "ECDHE-ECDSA-CHACHA20-POLY1305:ECDHE-RSA-CHACHA20-POLY1305") != 1)
      tls_error_ = "HTTPS: cannot set up TLS";
    else if (SSL_CTX_use_certificate_chain_file(tls_context_, config_.tls_cert.c_str()) != 1 ||
             SSL_CTX_use_PrivateKey_file(tls_context_, config_.tls_key.c_str(), SSL_FILETYPE_PEM) !=
                 1 ||
             SSL_CTX_check_private_key(tls_context_) != 1)
      tls_error_ = "HTTPS: cannot use the certificate '" + config_.tls_cert + "' and key '" +
                   config_.tls_key + "'";
    if (tls_context_) {
      SSL_CTX_set_mode(tls_context_,
                       SSL_MODE_ENABLE_PARTIAL_WRITE | SSL_MODE_ACCEPT_MOVING_WRITE_BUFFER);
      SSL_CTX_set_options(tls_context_, SSL_OP_NO_RENEGOTIATION);
    }
  }
  auto server = std::make_unique<GatedServer>();
  HttpConnectionLimits limits = config_.connections;
  limits.workers = config_.threads + config_.max_event_streams;
  gate_ = std::make_unique<HttpConnectionGate>(
      limits, tls_error_.empty() ? tls_context_ : nullptr,
      [server = server.get()](httplib::Stream& stream, bool last, bool& closed) {
        return server->ServeRequest(stream, last, closed);
      });
  server->set_gate(gate_.get());
  http_ = std::move(server);
}

HttpGateway::~HttpGateway() {
  Stop();
  if (tls_context_) SSL_CTX_free(tls_context_);
}

int HttpGateway::Start(const std::string& host, int port, std::string* error) {
  if (!tls_error_.empty()) {
    *error = tls_error_;
    return 0;
  }
  if (!config_.web_root.empty() && !http_->set_mount_point("/", config_.web_root)) {
    *error = "the web viewer's folder '" + config_.web_root + "' does not exist";
    return 0;
  }
  // The accept loop only hands each connection to the gate (GatedServer), at once.
  http_->new_task_queue = [] { return new httplib::ThreadPool(1); };
  http_->set_payload_max_length(64 * 1024);  // only the sign-in takes a body, a few bytes
  // httplib sets SO_REUSEPORT, so a second server on the port would share it silently; only
  // SO_REUSEADDR (a restart may bind while old connections sit in TIME_WAIT).
  http_->set_socket_options([](int sock) {
    const int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  });
  Routes();
  const int bound = port == 0 ? http_->bind_to_any_port(host) : port;
  if (bound <= 0 || (port != 0 && !http_->bind_to_port(host, port))) {
    *error = "cannot listen for HTTP on " + host + ":" + std::to_string(port);
    return 0;
  }
  static_cast<GatedServer*>(http_.get())->SetBacklog(1024);
  thread_ = std::thread([this] { http_->listen_after_bind(); });
  return bound;
}

void HttpGateway::Stop() {
  if (stopping_.exchange(true)) return;
  // A stop() before the listening thread is running would be lost, and the join would hang.
  if (thread_.joinable())
    for (int i = 0; i < 2000 && !http_->is_running(); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
  http_->stop();
  if (thread_.joinable()) thread_.join();
  gate_->Stop();
}

void HttpGateway::Routes() {
  ServiceContext ctx = context_;
  http_->set_pre_routing_handler([this](const httplib::Request&, httplib::Response&) {
    ++requests_;
    return httplib::Server::HandlerResponse::Unhandled;
  });

  http_->Get("/healthz", [](const httplib::Request&, httplib::Response& res) {
    res.set_content("ok\n", "text/plain");
  });

  http_->Get("/api/v1/sessions", [this, ctx](const httplib::Request& req, httplib::Response& res) {
    const std::optional<Principal> who = Authenticate(req, res);
    if (!who) return;
    if (const AuthStatus status = Authorize(*who, Action::kListSessions, "", nullptr); !status.ok())
      return SendAuthError(res, status);
    nlohmann::json list = nlohmann::json::array();
    for (const auto& session : ctx.registry->List())
      if (CanRead(*who, *OwnershipOf(session.get())))
        list.push_back(SessionJson(session->Describe()));
    SendJson(res, {{"sessions", std::move(list)}});
  });

  // The viewer's sign-in: checks the token and keeps it in an HttpOnly cookie, so that the
  // page's scripts never hold it and its event streams carry it.
  http_->Post("/api/v1/login", [this, ctx](const httplib::Request& req, httplib::Response& res) {
    const int64_t address = static_cast<int64_t>(std::hash<std::string>{}(req.remote_addr));
    if (login_limiter_.Take(address, false, std::chrono::steady_clock::now()).count() > 0) {
      res.set_header("Retry-After", "1");
      return SendError(res, 429, "RESOURCE_EXHAUSTED",
                       "too many sign-in attempts from this address; retry later");
    }
    std::string token = req.has_param("token") ? req.get_param_value("token") : "";
    if (token.empty()) {
      const nlohmann::json body = nlohmann::json::parse(req.body, nullptr, false);
      if (body.is_object() && body.contains("token") && body["token"].is_string())
        token = body["token"].get<std::string>();
    }
    if (token.empty() || token.find_first_of(";, \t\r\n\"") != std::string::npos)
      return SendError(res, 400, "INVALID_ARGUMENT", "give the token as {\"token\": \"...\"}");
    const AuthResult result = ctx.auth->Authenticate("Bearer " + token, UnixNowNs());
    if (!result.status.ok()) return SendAuthError(res, result.status);
    res.set_header("Set-Cookie", std::string(kCookie) + "=" + token +
                                     "; Path=/; HttpOnly; SameSite=Strict" +
                                     (tls_ ? "; Secure" : ""));
    SendJson(res, {{"tenant", result.principal.tenant},
                   {"scopes", ScopesText(result.principal.scopes)},
                   {"name", result.principal.subject}});
  });
  http_->Post("/api/v1/logout", [this](const httplib::Request&, httplib::Response& res) {
    res.set_header("Set-Cookie", std::string(kCookie) +
                                     "=; Path=/; Max-Age=0; HttpOnly; SameSite=Strict" +
                                     (tls_ ? "; Secure" : ""));
    SendJson(res, nlohmann::json::object());
  });
  http_->Get("/api/v1/whoami", [this](const httplib::Request& req, httplib::Response& res) {
    const std::optional<Principal> who = Authenticate(req, res);
    if (!who) return;
    SendJson(res, {{"tenant", who->tenant},
                   {"scopes", ScopesText(who->scopes)},
                   {"name", who->subject},
                   {"auth", !context_.auth->no_auth()}});
  });

  http_->Get(kSessionPath, [this](const httplib::Request& req, httplib::Response& res) {
    const std::string name = req.matches[1];
    const auto session = Access(req, res, Action::kGetSession, name);
    if (!session) return;
    SendJson(res, SessionJson(session->Describe()));
  });

  http_->Get(std::string(kSessionPath) + "/stats",
             [this](const httplib::Request& req, httplib::Response& res) {
               const std::string name = req.matches[1];
               const auto session = Access(req, res, Action::kReadMap, name);
               if (!session) return;
               SendJson(res, StatsJson(session->Stats()));
             });

  http_->Get(std::string(kSessionPath) + "/trajectory", [this, ctx](const httplib::Request& req,
                                                                    httplib::Response& res) {
    const std::string name = req.matches[1];
    int64_t start_ns = 0, end_ns = 0;
    if (!IntParam(req, res, "start_ns", 0, &start_ns) || !IntParam(req, res, "end_ns", 0, &end_ns))
      return;
    const bool information = req.get_param_value("information") == "1";
    const auto session = Access(req, res, Action::kReadMap, name);
    if (!session) return;
    std::vector<v1::Pose> poses;
    std::string error;
    if (!OnQueryThread(ctx.pool, [&] {
          error = ctx.store->LoadTrajectory(session->id(), start_ns, end_ns ? end_ns : INT64_MAX,
                                            information, &poses);
        }))
      return SendBusy(res);
    if (!error.empty()) return SendStorageError(res, error);
    SendJson(res, TrajectoryJson(name, poses));
  });

  http_->Get(std::string(kSessionPath) + "/pose", [this, ctx](const httplib::Request& req,
                                                              httplib::Response& res) {
    const std::string name = req.matches[1];
    int64_t t_ns = 0;
    if (req.has_param("t")) {
      double t = 0;
      if (!DoubleParam(req, res, "t", &t)) return;
      // Beyond int64 nanoseconds (~292 years either side of 1970) the rounding is undefined.
      if (!(std::abs(t) < 9.2e9))
        return SendError(res, 400, "INVALID_ARGUMENT",
                         "parameter 't' must be within +-9.2e9 seconds of 1970");
      t_ns = std::llround(t * 1e9);
    } else if (req.has_param("t_ns")) {
      if (!IntParam(req, res, "t_ns", 0, &t_ns)) return;
    } else {
      return SendError(res, 400, "INVALID_ARGUMENT",
                       "give the time as t=SECONDS or t_ns=NANOSECONDS");
    }
    const auto session = Access(req, res, Action::kReadMap, name);
    if (!session) return;
    PoseAt found;
    if (!OnQueryThread(ctx.pool, [&] { found = FindPoseAt(*ctx.store, session->id(), t_ns); }))
      return SendBusy(res);
    if (found.code == 13) return SendStorageError(res, found.message);
    if (!found.ok()) return SendError(res, 416, "OUT_OF_RANGE", found.message);
    nlohmann::json body = PoseJson(found.pose);
    body["before_seq"] = found.before_seq;
    body["after_seq"] = found.after_seq;
    SendJson(res, body);
  });

  http_->Get(std::string(kSessionPath) + "/mesh.ply", [this, ctx](const httplib::Request& req,
                                                                  httplib::Response& res) {
    const std::string name = req.matches[1];
    v1::MeshRequest request;
    request.set_session(name);
    int64_t decimate = 0;
    if (!IntParam(req, res, "decimate", 0, &decimate) || !BoxParam(req, res, &request)) return;
    if (decimate < 0 || decimate > 1000000)
      return SendError(res, 400, "INVALID_ARGUMENT", "parameter 'decimate' must be 0..1000000");
    request.set_decimate(static_cast<uint32_t>(decimate));
    const std::string format = req.has_param("format") ? req.get_param_value("format") : "binary";
    if (format != "binary" && format != "ascii")
      return SendError(res, 400, "INVALID_ARGUMENT", "parameter 'format' must be binary or ascii");
    const std::string kind = req.has_param("kind") ? req.get_param_value("kind") : "";
    if (kind == "fused")
      request.set_kind(v1::MESH_KIND_FUSED);
    else if (kind == "keyframes")
      request.set_kind(v1::MESH_KIND_KEYFRAMES);
    else if (!kind.empty())
      return SendError(res, 400, "INVALID_ARGUMENT", "parameter 'kind' must be fused or keyframes");
    MeshQuery query;
    if (const RequestCheck check = CheckMeshRequest(request, &query); !check.ok())
      return SendError(res, 400, "INVALID_ARGUMENT", check.message);
    const auto session = Access(req, res, Action::kReadMap, name);
    if (!session) return;
    std::vector<core::TriangleMesh> pieces;
    std::string error;
    if (!OnQueryThread(ctx.pool, [&] {
          error = LoadMapMesh(*ctx.store, session->id(),
                              ResolveMeshKind(query.kind, session->row().tracker), query.box,
                              query.decimate, &pieces);
        }))
      return SendBusy(res);
    if (!error.empty()) return SendStorageError(res, error);
    core::TriangleMesh map;
    for (const core::TriangleMesh& piece : pieces) map.Append(piece);
    std::ostringstream ply;
    core::WritePly(
        ply, map,
        format == "ascii" ? core::PlyFormat::kAscii : core::PlyFormat::kBinaryLittleEndian);
    res.set_header("Content-Disposition", "inline; filename=\"" + name + ".ply\"");
    res.set_header("X-Sightline-Triangles", std::to_string(map.triangles.size()));
    res.set_content(ply.str(), format == "ascii" ? "text/plain" : "application/octet-stream");
  });

  http_->Get(std::string(kSessionPath) + "/events",
             [this, ctx](const httplib::Request& req, httplib::Response& res) {
               const std::string name = req.matches[1];
               std::optional<Principal> principal;
               const auto session = Access(req, res, Action::kSubscribe, name, &principal);
               if (!session) return;
               if (event_streams_.fetch_add(1) >= static_cast<size_t>(config_.max_event_streams)) {
                 --event_streams_;
                 return SendBusy(res);
               }
               auto events = std::make_shared<HttpPoseEvents>();
               ctx.hub->Subscribe(session->id(), events);
               if (!session->open()) events->SessionClosed();
               res.set_header("Cache-Control", "no-cache");
               res.set_header("X-Accel-Buffering", "no");
               const auto interval = std::chrono::milliseconds(config_.event_interval_ms);
               res.set_chunked_content_provider(
                   "text/event-stream",
                   [this, session, events, interval, principal = *principal, first = true,
                    last_stats = std::chrono::steady_clock::time_point()](
                       size_t, httplib::DataSink& sink) mutable {
                     // A stream outlives its token's checks: end it once the token is revoked or
                     // expires.
                     if (!context_.auth->StillValid(principal, UnixNowNs())) {
                       const std::string out =
                           Event("revoked", {{"code", "UNAUTHENTICATED"},
                                             {"error", "the token was revoked or expired"}});
                       sink.write(out.data(), out.size());
                       sink.done();
                       return true;
                     }
                     std::string out;
                     if (first) {
                       out = "retry: 2000\n\n";
                       first = false;
                     }
                     HttpPoseEvents::Next next;
                     if (!stopping_)
                       next = events->Wait(out.empty() ? interval : std::chrono::milliseconds(0));
                     if (next.pose) out += Event("pose", PoseJson(*next.pose));
                     const auto now = std::chrono::steady_clock::now();
                     if (now - last_stats >= interval || next.closed || stopping_) {
                       out += Event("stats", StatsJson(session->Stats()));
                       last_stats = now;
                     }
                     if (next.closed) out += Event("closed", {{"session", session->name()}});
                     if (!out.empty() && !sink.write(out.data(), out.size())) return false;
                     if (next.closed || stopping_) sink.done();
                     return true;
                   },
                   [this, hub = ctx.hub, id = session->id(), events](bool) {
                     hub->Unsubscribe(id, events.get());
                     --event_streams_;
                   });
             });

  // Prometheus: a read, admin or metrics token (scrape_config `authorization`). The per-session
  // series are those the token may read; the server-wide ones only SeesServerWideMetrics shows.
  http_->Get("/metrics", [this, ctx](const httplib::Request& req, httplib::Response& res) {
    const std::optional<Principal> who = Authenticate(req, res);
    if (!who) return;
    if (const AuthStatus status = Authorize(*who, Action::kScrapeMetrics, "", nullptr);
        !status.ok())
      return SendAuthError(res, status);
    MetricsSnapshot m;
    m.server_wide = SeesServerWideMetrics(*who);
    for (const auto& session : ctx.registry->List()) {
      if (CanRead(*who, *OwnershipOf(session.get()))) m.sessions.push_back(session->Describe());
      (session->open() ? m.all_open : m.all_closed) += 1;
    }
    if (m.server_wide) {
      m.pose_subscribers = ctx.hub->subscribers();
      m.database_bytes = DatabaseBytes(ctx.store->path());
      m.commits = ctx.store->commits();
      m.failed_commits = ctx.store->failed_commits();
      m.commit_latency = ctx.store->CommitLatency();
      m.http_requests = requests_.load();
    }
    res.set_content(RenderMetrics(m), "text/plain; version=0.0.4; charset=utf-8");
  });
}

}  // namespace sightline::server
