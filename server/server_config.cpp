#include "server/server_config.hpp"

#include <charconv>
#include <cstdio>
#include <fstream>

namespace sightline::server {
namespace {

std::string Trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return "";
  return s.substr(a, s.find_last_not_of(" \t\r") - a + 1);
}

std::string SetInt(const std::string& key, const std::string& value, int lo, int hi, int* out) {
  int v = 0;
  const auto [end, ec] = std::from_chars(value.data(), value.data() + value.size(), v);
  if (ec != std::errc() || end != value.data() + value.size() || v < lo || v > hi)
    return key + ": expected an integer in " + std::to_string(lo) + ".." + std::to_string(hi) +
           ", got '" + value + "'";
  *out = v;
  return "";
}

std::string SetBool(const std::string& key, const std::string& value, bool* out) {
  if (value == "true" || value == "1" || value == "yes") return *out = true, "";
  if (value == "false" || value == "0" || value == "no") return *out = false, "";
  return key + ": expected true or false, got '" + value + "'";
}

}  // namespace

bool IsLoopbackHost(const std::string& host_text) {
  std::string host = host_text;
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  if (host == "localhost" || host == "::1") return true;
  int a = 0, b = 0, c = 0, d = 0;
  char tail = 0;
  return std::sscanf(host.c_str(), "%d.%d.%d.%d%c", &a, &b, &c, &d, &tail) == 4 && a == 127 &&
         b >= 0 && b <= 255 && c >= 0 && c <= 255 && d >= 0 && d <= 255;
}

std::string ApplySetting(const std::string& key, const std::string& value, ServerConfig* c) {
  if (key == "listen") return c->listen = value, "";
  if (key == "db") return c->db = value, "";
  if (key == "http") return c->http = value, "";
  if (key == "web-root") return c->web_root = value, "";
  if (key == "max-queued-frames") return SetInt(key, value, 1, 1024, &c->max_queued_frames);
  if (key == "map-snapshot-every")
    return SetInt(key, value, 0, 1'000'000'000, &c->map_snapshot_every);
  if (key == "query-threads") return SetInt(key, value, 1, 64, &c->query_threads);
  if (key == "max-queued-queries") return SetInt(key, value, 1, 100000, &c->max_queued_queries);
  if (key == "max-receive-mb") return SetInt(key, value, 1, 64, &c->max_receive_mb);
  if (key == "query-budget-ms") return SetInt(key, value, 10, 600000, &c->query_budget_ms);
  if (key == "shutdown-grace-ms") return SetInt(key, value, 0, 600000, &c->shutdown_grace_ms);
  if (key == "subscriber-stall-ms")
    return SetInt(key, value, 100, 3600000, &c->subscriber_stall_ms);
  if (key == "http-head-timeout-ms")
    return SetInt(key, value, 100, 600000, &c->http_head_timeout_ms);
  if (key == "http-idle-timeout-ms")
    return SetInt(key, value, 100, 600000, &c->http_idle_timeout_ms);
  if (key == "http-max-per-address") return SetInt(key, value, 1, 65536, &c->http_max_per_address);
  if (key == "tls-cert") return c->tls_cert = value, "";
  if (key == "tls-key") return c->tls_key = value, "";
  if (key == "tls-client-ca") return c->tls_client_ca = value, "";
  if (key == "allow-untenanted-client-certs")
    return SetBool(key, value, &c->allow_untenanted_client_certs);
  if (key == "insecure-plaintext") return SetBool(key, value, &c->insecure_plaintext);
  if (key == "no-auth") return SetBool(key, value, &c->no_auth);
  if (key == "token-refresh-ms") return SetInt(key, value, 100, 60000, &c->token_refresh_ms);
  if (key == "max-open-sessions-per-tenant")
    return SetInt(key, value, 1, 100000, &c->max_open_sessions_per_tenant);
  if (key == "tenant-max-sessions") return SetInt(key, value, 0, 10000000, &c->tenant_max_sessions);
  if (key == "tenant-max-stored-gb")
    return SetInt(key, value, 0, 1000000, &c->tenant_max_stored_gb);
  if (key == "rate-limit-calls") return SetInt(key, value, 0, 1000000, &c->rate_limit_calls);
  if (key == "rate-limit-frames") return SetInt(key, value, 0, 1000000, &c->rate_limit_frames);
  return "unknown setting '" + key + "'";
}

std::string ApplyConfigFile(const std::string& path, ServerConfig* config) {
  std::ifstream in(path);
  if (!in) return path + ": cannot open";
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    const std::string text = Trim(line.substr(0, line.find('#')));
    if (text.empty()) continue;
    const size_t eq = text.find('=');
    if (eq == std::string::npos)
      return path + ":" + std::to_string(number) + ": expected 'key = value'";
    const std::string error =
        ApplySetting(Trim(text.substr(0, eq)), Trim(text.substr(eq + 1)), config);
    if (!error.empty()) return path + ":" + std::to_string(number) + ": " + error;
  }
  return "";
}

std::string ValidateConfig(const ServerConfig& config) {
  if (config.db.empty()) return "--db FILE is required (the SQLite database)";
  const size_t colon = config.listen.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == config.listen.size())
    return "--listen: expected HOST:PORT, got '" + config.listen + "'";
  const std::string host = config.listen.substr(0, colon);
  if (config.insecure_plaintext) {
    if (!IsLoopbackHost(host))
      return "--insecure-plaintext is allowed only on a loopback address (127.0.0.1, ::1, "
             "localhost), not '" +
             host + "': give --tls-cert and --tls-key instead";
    if (!config.tls_cert.empty() || !config.tls_key.empty() || !config.tls_client_ca.empty())
      return "--insecure-plaintext cannot be combined with --tls-cert, --tls-key or "
             "--tls-client-ca";
  } else {
    if (config.no_auth) return "--no-auth is allowed only together with --insecure-plaintext";
    if (config.tls_cert.empty() || config.tls_key.empty())
      return "--tls-cert FILE and --tls-key FILE are required (TLS is on by default; for "
             "development on a loopback address only: --insecure-plaintext)";
  }
  if (config.allow_untenanted_client_certs && config.tls_client_ca.empty())
    return "--allow-untenanted-client-certs needs --tls-client-ca (it relaxes the client "
           "certificates' tenant check)";
  if (!config.http.empty()) {
    const size_t c = config.http.rfind(':');
    if (c == std::string::npos || c == 0 || c + 1 == config.http.size() ||
        config.http.find_first_not_of("0123456789", c + 1) != std::string::npos)
      return "--http: expected HOST:PORT, got '" + config.http + "'";
    if (config.insecure_plaintext && !IsLoopbackHost(config.http.substr(0, c)))
      return "--insecure-plaintext is allowed only on a loopback address: --http " + config.http +
             " would serve plain HTTP beyond this machine";
  }
  return "";
}

}  // namespace sightline::server
