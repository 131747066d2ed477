#include "clients/cli/service_flags.hpp"

#include <cstdlib>
#include <limits>

#include "clients/client/time_text.hpp"
#include "proto/wire/convert.hpp"

namespace sightline::cli {

std::string GetCallOptions(const ParsedFlags& flags, client::CallOptions* options) {
  std::string text(client::kDefaultServer);
  std::string source = "--server";
  if (flags.Has("server")) {
    text = flags.values.find("server")->second;
  } else if (const char* env = std::getenv("SIGHTLINE_SERVER"); env && *env) {
    text = env;
    source = "$SIGHTLINE_SERVER";
  }
  const client::ServerAddressParse parsed = client::ParseServerAddress(text);
  if (!parsed.ok()) return source + ": " + parsed.error;
  options->server = parsed.address;
  const auto flag_or_env = [&flags](std::string_view flag, const char* env) {
    if (auto it = flags.values.find(flag); it != flags.values.end()) return it->second;
    const char* value = std::getenv(env);
    return std::string(value ? value : "");
  };
  wire::SecuritySources sources;
  const char* plaintext_env = std::getenv("SIGHTLINE_INSECURE_PLAINTEXT");
  sources.plaintext =
      flags.Has("insecure-plaintext") || (plaintext_env && std::string_view(plaintext_env) == "1");
  sources.ca_file = flag_or_env("ca", "SIGHTLINE_CA");
  sources.cert_file = flag_or_env("cert", "SIGHTLINE_CERT");
  sources.key_file = flag_or_env("key", "SIGHTLINE_KEY");
  sources.token_file = flag_or_env("token-file", "SIGHTLINE_TOKEN_FILE");
  const char* token = std::getenv("SIGHTLINE_TOKEN");
  sources.token_env = token ? token : "";
  if (sources.plaintext) sources.ca_file = sources.cert_file = sources.key_file = "";
  if (std::string error = wire::LoadChannelSecurity(sources, &options->security); !error.empty())
    return error;
  return GetInt(flags, "deadline-ms", client::kDefaultDeadlineMs, 1,
                std::numeric_limits<int>::max(), &options->deadline_ms);
}

std::string CheckSessionName(const std::string& name) {
  const std::string invalid = wire::ValidateSessionName(name);
  return invalid.empty() ? "" : "'" + name + "': " + invalid;
}

std::string GetSessionName(const ParsedFlags& flags, std::string* name) {
  if (flags.positional.size() != 1)
    return "expected one session NAME, got " + std::to_string(flags.positional.size()) +
           " arguments (see --help)";
  *name = flags.positional[0];
  return CheckSessionName(*name);
}

std::string GetSecondsNs(const ParsedFlags& flags, std::string_view name, int64_t fallback,
                         int64_t* t_ns) {
  *t_ns = fallback;
  const auto it = flags.values.find(name);
  if (it == flags.values.end()) return {};
  const std::optional<int64_t> parsed = client::ParseSecondsToNs(it->second);
  if (!parsed)
    return "--" + std::string(name) + ": expected seconds since the epoch (e.g. 1765660000.25), " +
           "got '" + it->second + "'";
  *t_ns = *parsed;
  return {};
}

}  // namespace sightline::cli
