#pragma once
// sightline-server's settings: defaults, a config file (`key = value` lines, '#' comments), and
// command-line flags, in that order of precedence (deploy/config/sightline-server.conf lists every
// key).
#include <string>
#include <vector>

namespace sightline::server {

struct ServerConfig {
  std::string listen = "127.0.0.1:50051";  // HOST:PORT; port 0 picks a free one
  std::string db;                          // SQLite database file (created when missing)
  std::string http;      // HOST:PORT of the HTTP gateway and web viewer; "" = none; port 0 = any
  std::string web_root;  // the viewer's files; "" = next to the binary (docs/http.md)
  int max_queued_frames = 8;         // per session, waiting for its worker
  int map_snapshot_every = 1000;     // frames between a session's map snapshots (a restart fuses
                                     // only the frames since the newest); 0 = none
  int query_threads = 2;             // threads for map queries and session writes
  int max_queued_queries = 256;      // beyond: RESOURCE_EXHAUSTED
  int max_receive_mb = 2;            // largest message accepted, after decompression
                                     // (reliability §0; frames arrive zstd-compressed)
  int query_budget_ms = 2000;        // a map query is interrupted after this
  int shutdown_grace_ms = 5000;      // SIGTERM: calls still open after this are cancelled
  int subscriber_stall_ms = 30000;   // a pose subscriber that reads nothing this long is
                                     // cancelled
  int http_head_timeout_ms = 10000;  // an HTTP request's head must arrive within this
  int http_idle_timeout_ms = 5000;   // an HTTP connection without a request is closed after this
  int http_max_per_address = 256;    // HTTP connections one client address may hold
  // Transport security and authentication (docs/security.md).
  std::string tls_cert;       // PEM server certificate chain (required unless plaintext)
  std::string tls_key;        // PEM private key of tls_cert
  std::string tls_client_ca;  // PEM CA: when set, clients must present a certificate
                              // it signed (mutual TLS) that binds a tenant
  bool allow_untenanted_client_certs = false;  // with tls_client_ca: also certificates without
                                               // a spiffe://TENANT/NAME SAN (tokens then
                                               // unbound to any tenant)
  bool insecure_plaintext = false;             // development only, and only on a loopback address
  bool no_auth = false;         // development only, with insecure_plaintext: every call is
                                // admin of tenant "default"
  int token_refresh_ms = 1000;  // the tokens table is re-read this often (revocations)
  int max_open_sessions_per_tenant = 10;  // beyond: Sessions.Create gives RESOURCE_EXHAUSTED
  // A tenant's storage quota where `sightline-server quota set` gave it none (0 = no limit):
  // sessions stored, open and closed, and the bytes they hold.
  int tenant_max_sessions = 1000;
  int tenant_max_stored_gb = 0;
  int rate_limit_calls = 50;    // calls and stream starts per token per second (burst 2x); 0 = off
  int rate_limit_frames = 100;  // ingest frames per token per second (burst 2x), by delaying
                                // reads; 0 = off
};

// True for 127.0.0.0/8, ::1 and "localhost" (brackets around IPv6 allowed).
bool IsLoopbackHost(const std::string& host);

// Applies `key = value` lines; "" on success, else "FILE:LINE: problem".
std::string ApplyConfigFile(const std::string& path, ServerConfig* config);
// Applies one setting by key (the file's keys and the flags' names are the same). "" on success.
std::string ApplySetting(const std::string& key, const std::string& value, ServerConfig* config);
// Empty when usable.
std::string ValidateConfig(const ServerConfig& config);

}  // namespace sightline::server
