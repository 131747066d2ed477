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
  int max_queued_frames = 8;               // per session, waiting for its worker
  int query_threads = 2;                   // threads for map queries and session writes
  int max_queued_queries = 256;            // beyond: RESOURCE_EXHAUSTED
  int max_receive_mb = 4;                  // largest message accepted (a 640x480 float frame
                                           // pair is 2.4 MB uncompressed)
  int query_budget_ms = 2000;              // a map query is interrupted after this
  int shutdown_grace_ms = 5000;            // SIGTERM: calls still open after this are cancelled
  int subscriber_stall_ms = 30000;         // a pose subscriber that reads nothing this long is
                                           // cancelled
};

// Applies `key = value` lines; "" on success, else "FILE:LINE: problem".
std::string ApplyConfigFile(const std::string& path, ServerConfig* config);
// Applies one setting by key (the file's keys and the flags' names are the same). "" on success.
std::string ApplySetting(const std::string& key, const std::string& value, ServerConfig* config);
// Empty when usable.
std::string ValidateConfig(const ServerConfig& config);

}  // namespace sightline::server
