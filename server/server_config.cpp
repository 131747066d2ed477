#include "server/server_config.hpp"

#include <charconv>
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

}  // namespace

std::string ApplySetting(const std::string& key, const std::string& value, ServerConfig* c) {
  if (key == "listen") return c->listen = value, "";
  if (key == "db") return c->db = value, "";
  if (key == "max-queued-frames") return SetInt(key, value, 1, 1024, &c->max_queued_frames);
  if (key == "query-threads") return SetInt(key, value, 1, 64, &c->query_threads);
  if (key == "max-queued-queries") return SetInt(key, value, 1, 100000, &c->max_queued_queries);
  if (key == "max-receive-mb") return SetInt(key, value, 1, 64, &c->max_receive_mb);
  if (key == "query-budget-ms") return SetInt(key, value, 10, 600000, &c->query_budget_ms);
  if (key == "shutdown-grace-ms") return SetInt(key, value, 0, 600000, &c->shutdown_grace_ms);
  if (key == "subscriber-stall-ms")
    return SetInt(key, value, 100, 3600000, &c->subscriber_stall_ms);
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
  return "";
}

}  // namespace sightline::server
