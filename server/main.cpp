// sightline-server: the Sightline mapping service (docs/server.md).
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <signal.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>

#include "io/frame_memory.hpp"
#include "server/database_lock.hpp"
#include "server/http_gateway.hpp"
#include "server/ingest_service.hpp"
#include "server/maps_service.hpp"
#include "server/poses_service.hpp"
#include "server/quota_command.hpp"
#include "server/server_config.hpp"
#include "server/sessions_service.hpp"
#include "server/tokens_command.hpp"
#include "server/transport_security.hpp"

namespace {

constexpr const char* kUsage =
    R"(usage: sightline-server --db FILE --tls-cert FILE --tls-key FILE [--tls-client-ca FILE]
                        [--listen HOST:PORT] [--config FILE] [options]
       sightline-server --db FILE --insecure-plaintext [--no-auth] (loopback development only)
       sightline-server tokens create|list|revoke ...   (sightline-server tokens --help)
       sightline-server quota set|clear|show ...        (sightline-server quota --help)

Runs the Sightline mapping service: agents stream range frames in (Ingest), the server registers
them with line-of-sight ICP, one worker per session, and stores frames, poses and meshes in the
SQLite database FILE; clients query maps (Maps, Sessions) and watch live poses (Poses).

  --db FILE                  SQLite database, created when missing (required)
  --listen HOST:PORT         address to serve gRPC on (default 127.0.0.1:50051; port 0 = any
                             free port). Prints "listening on HOST:PORT" once ready.
  --http HOST:PORT           also serve HTTP there: the web viewer, JSON, PLY, live poses as
                             server-sent events and /metrics (docs/http.md); HTTPS with the
                             --tls-cert/--tls-key of gRPC. Prints "http on HOST:PORT".
  --web-root DIR             the web viewer's files (default: BUILD/web beside the binary, or
                             /usr/share/sightline/web)
  --config FILE              settings file: "key = value" lines with the option names below
                             (flags given on the command line win)
  --max-queued-frames N      frames waiting per session before RESOURCE_EXHAUSTED (default 8)
  --map-snapshot-every N     frames between a session's map snapshots, from which a restart
                             continues (default 1000; 0 = none: a restart fuses every frame)
  --query-threads N          threads for map queries and session writes (default 2)
  --max-queued-queries N     queries waiting before RESOURCE_EXHAUSTED (default 256)
  --max-receive-mb N         largest message accepted, MiB, after decompression (default 2)
  --query-budget-ms N        map queries are interrupted after this (default 2000)
  --shutdown-grace-ms N      on SIGTERM, open calls are cancelled after this (default 5000)
  --subscriber-stall-ms N    a pose subscriber that reads nothing this long is ended, and
                             its stream reset N ms later if it still reads nothing
                             (default 30000)
  --http-head-timeout-ms N   an HTTP request's head must arrive within N ms of its first
                             byte, else the connection is closed (default 10000)
  --http-idle-timeout-ms N   an HTTP connection that sends no request for N ms is closed
                             (default 5000)
  --http-max-per-address N   HTTP connections one client address may hold; more are closed
                             at once (default 256). Waiting connections hold no thread

Security (docs/security.md): TLS is required, and every call needs a bearer token
("authorization: Bearer TOKEN", made with `sightline-server tokens create`).
  --tls-cert FILE            PEM certificate chain of the server (required unless plaintext)
  --tls-key FILE             PEM private key of --tls-cert
  --tls-client-ca FILE       PEM CA: clients must present a certificate it signed (mutual TLS)
                             whose SAN URI spiffe://TENANT/NAME binds its tokens to TENANT; a
                             certificate without one is refused (PERMISSION_DENIED)
  --allow-untenanted-client-certs   with --tls-client-ca: also accept certificates that bind
                             no tenant (their tokens may then be any tenant's)
  --insecure-plaintext       no TLS; refused unless --listen is a loopback address
  --no-auth                  no tokens: every call is admin of tenant "default"; only with
                             --insecure-plaintext
  --token-refresh-ms N       new and revoked tokens take effect within this (default 1000)
  --max-open-sessions-per-tenant N   Sessions.Create beyond: RESOURCE_EXHAUSTED (default 10)
  --tenant-max-sessions N    a tenant's stored sessions, open and closed, beyond which
                             Sessions.Create gives RESOURCE_EXHAUSTED (default 1000; 0 = none)
  --tenant-max-stored-gb G   the same for the bytes its sessions store (default 0 = no limit);
                             per tenant: sightline-server quota set (sightline-server quota --help)
  --rate-limit-calls N       calls per token per second, burst 2N; beyond: RESOURCE_EXHAUSTED
                             (default 50; 0 = no limit)
  --rate-limit-frames N      ingest frames per token per second, burst 2N; beyond, the server
                             reads the stream more slowly (default 100; 0 = no limit)
  -h, --help                 this text

SIGTERM or SIGINT: stop accepting calls, finish or cancel open ones, commit, checkpoint, exit 0.
)";

// The viewer's files: beside the build tree's binary (BUILD/web) or installed
// (/usr/share/sightline/web); "" when neither exists.
std::string DefaultWebRoot() {
  std::vector<std::filesystem::path> dirs;
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) dirs.push_back(exe.parent_path().parent_path() / "web");
  dirs.emplace_back("/usr/share/sightline/web");
  for (const std::filesystem::path& dir : dirs)
    if (std::filesystem::is_regular_file(dir / "index.html", ec)) return dir.string();
  return "";
}

int Usage(const std::string& error) {
  std::fprintf(stderr, "sightline-server: %s\n(try sightline-server --help)\n", error.c_str());
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  sightline::io::KeepFrameBuffersMapped();
  using namespace sightline::server;
  if (argc >= 2 && std::string(argv[1]) == "tokens")
    return RunTokensCommand(std::vector<std::string>(argv + 2, argv + argc));
  if (argc >= 2 && std::string(argv[1]) == "quota")
    return RunQuotaCommand(std::vector<std::string>(argv + 2, argv + argc));
  ServerConfig config;
  std::string config_file;
  std::vector<std::pair<std::string, std::string>> flags;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "-h" || arg == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (arg.rfind("--", 0) != 0) return Usage("unexpected argument '" + arg + "'");
    std::string key = arg.substr(2), value;
    const size_t eq = key.find('=');
    if (eq != std::string::npos) {
      value = key.substr(eq + 1);
      key = key.substr(0, eq);
    } else if (key == "insecure-plaintext" || key == "no-auth" ||
               key == "allow-untenanted-client-certs") {
      value = "true";  // switches
    } else {
      if (i + 1 >= argc) return Usage("--" + key + " needs a value");
      value = argv[++i];
    }
    if (key == "config")
      config_file = value;
    else
      flags.emplace_back(key, value);
  }
  if (!config_file.empty()) {
    const std::string error = ApplyConfigFile(config_file, &config);
    if (!error.empty()) return Usage(error);
  }
  for (const auto& [key, value] : flags) {
    const std::string error = ApplySetting(key, value, &config);
    if (!error.empty())
      return Usage(error.rfind("unknown setting", 0) == 0 ? "unknown flag --" + key : error);
  }
  if (const std::string error = ValidateConfig(config); !error.empty()) return Usage(error);

  // Signals are taken synchronously by the main thread; every other thread inherits the mask.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  StoreConfig store_config;
  store_config.query_budget = std::chrono::milliseconds(config.query_budget_ms);
  // Test-only switches for the fault tests' negative controls (docs/reliability-tests.md).
  const auto test_switch = [](const char* name) {
    const char* v = std::getenv(name);
    if (v && *v) std::fprintf(stderr, "sightline-server: TEST SWITCH %s=%s is on\n", name, v);
    return v ? std::string(v) : std::string();
  };
  if (test_switch("SIGHTLINE_TEST_SYNCHRONOUS") == "NORMAL")
    store_config.db.synchronous_full = false;
  const bool default_keepalive = test_switch("SIGHTLINE_TEST_DEFAULT_KEEPALIVE") == "1";
  test_switch("SIGHTLINE_TEST_NO_DEDUPE");
  std::string error;
  const std::unique_ptr<DatabaseLock> db_lock = DatabaseLock::Acquire(config.db, &error);
  if (!db_lock) {
    std::fprintf(stderr, "sightline-server: %s\n", error.c_str());
    return 1;
  }
  std::unique_ptr<Store> store = Store::Open(config.db, store_config, &error);
  if (!store) {
    std::fprintf(stderr, "sightline-server: %s\n", error.c_str());
    return 1;
  }
  PoseHub hub(std::chrono::milliseconds(config.subscriber_stall_ms));
  auto registry = std::make_unique<SessionRegistry>(
      store.get(), &hub, SessionLimits{config.max_queued_frames, config.map_snapshot_every});
  if (error = registry->Load(); !error.empty()) {
    std::fprintf(stderr, "sightline-server: loading sessions from %s: %s\n", config.db.c_str(),
                 error.c_str());
    return 1;
  }
  for (const SessionRegistry::SessionNote& r : registry->repaired())
    std::fprintf(stderr, "sightline-server: session '%s' (tenant '%s') repaired at start: %s\n",
                 r.name.c_str(), r.tenant.c_str(), r.reason.c_str());
  for (const SessionRegistry::SessionNote& q : registry->quarantined())
    std::fprintf(stderr,
                 "sightline-server: session '%s' (tenant '%s') quarantined, not served: %s; "
                 "serving the others\n",
                 q.name.c_str(), q.tenant.c_str(), q.reason.c_str());
  auto pool = std::make_unique<QueryPool>(config.query_threads, config.max_queued_queries);
  registry->set_max_open_per_tenant(config.max_open_sessions_per_tenant);
  registry->set_default_quota(
      {config.tenant_max_sessions, int64_t{config.tenant_max_stored_gb} * 1'000'000'000});
  std::shared_ptr<grpc::ServerCredentials> credentials = MakeServerCredentials(config, &error);
  if (!credentials) return Usage(error);
  AuthenticatorConfig auth_config;
  auth_config.db_path = config.db;
  auth_config.no_auth = config.no_auth;
  auth_config.allow_untenanted_client_certs = config.allow_untenanted_client_certs;
  auth_config.refresh = std::chrono::milliseconds(config.token_refresh_ms);
  std::unique_ptr<Authenticator> auth = Authenticator::Open(auth_config, &error);
  if (!auth) {
    std::fprintf(stderr, "sightline-server: %s\n", error.c_str());
    return 1;
  }
  // Rates are per token; with --no-auth there are none, and so no rate limits.
  const int calls_per_s = config.no_auth ? 0 : config.rate_limit_calls;
  const int frames_per_s = config.no_auth ? 0 : config.rate_limit_frames;
  RateLimiter call_limiter(calls_per_s, 2.0 * calls_per_s);
  RateLimiter frame_limiter(frames_per_s, 2.0 * frames_per_s);
  DelayQueue delays;
  const ServiceContext context{store.get(), registry.get(), &hub,           pool.get(),
                               auth.get(),  &call_limiter,  &frame_limiter, &delays};
  SessionsService sessions(context);
  IngestService ingest(context);
  MapsService maps(context);
  PosesService poses(context);

  grpc::EnableDefaultHealthCheckService(true);
  grpc::ServerBuilder builder;
  int port = 0;
  // TLS (or loopback plaintext, checked by ValidateConfig); keepalive per reliability §0.
  builder.AddListeningPort(config.listen, credentials, &port);
  // gRPC sets SO_REUSEPORT by default: a second server on the same port would then share it
  // silently, each taking some of the connections.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  builder.SetMaxReceiveMessageSize(config.max_receive_mb * 1024 * 1024);
  if (!default_keepalive) {
    builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, 10000);
    builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 5000);
  }
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 5000);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MAX_PING_STRIKES, 2);
  builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_IDLE_MS, 300000);
  builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_MS, 3600000);
  builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_GRACE_MS, 30000);
  builder.AddChannelArgument(GRPC_ARG_MAX_METADATA_SIZE, 16 * 1024);
  builder.AddChannelArgument(GRPC_ARG_MAX_CONCURRENT_STREAMS, 8);
  builder.AddChannelArgument(GRPC_ARG_SERVER_HANDSHAKE_TIMEOUT_MS, 10000);
  builder.RegisterService(&sessions);
  builder.RegisterService(&ingest);
  builder.RegisterService(&maps);
  builder.RegisterService(&poses);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server || port == 0) {
    std::fprintf(stderr, "sightline-server: cannot listen on %s\n", config.listen.c_str());
    return 1;
  }
  const std::string host = config.listen.substr(0, config.listen.rfind(':'));
  std::printf("listening on %s:%d\n", host.c_str(), port);
  std::fflush(stdout);
  std::fprintf(stderr, "sightline-server: database %s, %zu sessions\n", config.db.c_str(),
               registry->List().size());
  std::fprintf(stderr, "sightline-server: %s, %s\n",
               config.insecure_plaintext      ? "PLAINTEXT (development, loopback only)"
               : config.tls_client_ca.empty() ? "TLS"
                                              : "mutual TLS (client certificates required)",
               config.no_auth ? "NO AUTHENTICATION (development: every call is admin of 'default')"
                              : "bearer tokens required");
  std::unique_ptr<HttpGateway> http;
  if (!config.http.empty()) {
    HttpGatewayConfig http_config;
    http_config.web_root = config.web_root.empty() ? DefaultWebRoot() : config.web_root;
    http_config.tls_cert = config.tls_cert;
    http_config.tls_key = config.tls_key;
    http_config.connections.head_timeout_ms = config.http_head_timeout_ms;
    http_config.connections.idle_timeout_ms = config.http_idle_timeout_ms;
    http_config.connections.max_per_address = config.http_max_per_address;
    http = std::make_unique<HttpGateway>(context, http_config);
    const size_t colon = config.http.rfind(':');
    const std::string http_host = config.http.substr(0, colon);
    const int http_port =
        http->Start(http_host, std::atoi(config.http.c_str() + colon + 1), &error);
    if (http_port == 0) {
      std::fprintf(stderr, "sightline-server: %s\n", error.c_str());
      server->Shutdown(std::chrono::system_clock::now());
      return 1;
    }
    std::printf("http on %s:%d\n", http_host.c_str(), http_port);
    std::fflush(stdout);
    if (http_config.web_root.empty())
      std::fprintf(stderr, "sightline-server: no web viewer files found; the HTTP API only\n");
  }

  int signal_number = 0;
  sigwait(&signals, &signal_number);
  std::fprintf(stderr, "sightline-server: %s, shutting down\n", strsignal(signal_number));
  if (http) http->Stop();  // ends event streams; no new HTTP requests
  server->Shutdown(std::chrono::system_clock::now() +
                   std::chrono::milliseconds(config.shutdown_grace_ms));
  server->Wait();
  pool.reset();         // finish queries in progress
  registry->StopAll();  // workers stop; unacknowledged frames will be resent by their agents
  store.reset();        // commit what was submitted, checkpoint (TRUNCATE), close
  registry.reset();
  std::fprintf(stderr, "sightline-server: stopped cleanly\n");
  return 0;
}
