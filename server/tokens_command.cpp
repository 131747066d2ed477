#include "server/tokens_command.hpp"

#include <charconv>
#include <cstdio>
#include <ctime>
#include <map>
#include <memory>

#include "server/auth.hpp"
#include "server/schema.hpp"
#include "server/sqlite_db.hpp"

namespace sightline::server {
namespace {

constexpr const char* kTokensUsage =
    R"(usage: sightline-server tokens create --db FILE --tenant T --scope S[,S...] [--name N]
                                     [--expires-days D | --expires-seconds S]
       sightline-server tokens list --db FILE
       sightline-server tokens revoke --db FILE ID

Bearer tokens for the server in database FILE (created with its schema when missing). A token
belongs to one tenant and has scopes: ingest (create sessions and stream frames into its own),
read (list, query, subscribe), admin (all of it), never beyond its tenant; metrics (scrape
/metrics with the server-wide series, which only it and an admin of tenant "default" see, as
they describe every tenant's load). `create` prints the
secret once on stdout: store it in a file that only its user can read and give that file to
sightline-agent / sightline with --token-file (or $SIGHTLINE_TOKEN). The database keeps only its
SHA-256. A running server sees new and revoked tokens within token-refresh-ms (default 1 s), and
streams of a revoked token end with UNAUTHENTICATED.

  --name N             who holds it, e.g. the robot's name (default token-ID); an ingest
                       token owns the sessions it creates under this name
  --expires-days D     valid for D days, 1..3650 (default: until revoked)
  --expires-seconds S  valid for S seconds, 1..315360000 (short-lived tokens, tests)
)";

int Usage(const std::string& error) {
  std::fprintf(stderr, "sightline-server tokens: %s\n(try sightline-server tokens --help)\n",
               error.c_str());
  return 2;
}

bool ParseInt(const std::string& text, int64_t lo, int64_t hi, int64_t* out) {
  int64_t v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size() || v < lo || v > hi) return false;
  *out = v;
  return true;
}

std::string UtcText(int64_t unix_ns) {
  if (unix_ns == 0) return "-";
  const std::time_t t = static_cast<std::time_t>(unix_ns / 1000000000);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return text;
}

}  // namespace

int RunTokensCommand(std::span<const std::string> args) {
  if (args.empty()) return Usage("expected create, list or revoke");
  const std::string& verb = args[0];
  if (verb == "-h" || verb == "--help") {
    std::fputs(kTokensUsage, stdout);
    return 0;
  }
  std::map<std::string, std::string> values;
  std::vector<std::string> positional;
  for (size_t i = 1; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "-h" || arg == "--help") {
      std::fputs(kTokensUsage, stdout);
      return 0;
    }
    if (arg.rfind("--", 0) != 0) {
      positional.push_back(arg);
      continue;
    }
    std::string key = arg.substr(2), value;
    if (const size_t eq = key.find('='); eq != std::string::npos) {
      value = key.substr(eq + 1);
      key = key.substr(0, eq);
    } else {
      if (i + 1 >= args.size()) return Usage("--" + key + " needs a value");
      value = args[++i];
    }
    if (key != "db" && key != "tenant" && key != "scope" && key != "name" &&
        key != "expires-days" && key != "expires-seconds")
      return Usage("unknown flag --" + key);
    values[key] = value;
  }
  if (verb != "create" && verb != "list" && verb != "revoke")
    return Usage("unknown command '" + verb + "': expected create, list or revoke");
  if (values["db"].empty()) return Usage("--db FILE is required");

  TokenRow row;
  int64_t revoke_id = 0;
  if (verb == "create") {
    if (!positional.empty()) return Usage("unexpected argument '" + positional[0] + "'");
    row.tenant = values["tenant"];
    if (row.tenant.empty()) return Usage("--tenant T is required");
    if (std::string e = ValidateTenantName(row.tenant); !e.empty()) return Usage("--tenant: " + e);
    if (values["scope"].empty()) return Usage("--scope is required (ingest, read, admin, metrics)");
    std::string error;
    row.scopes = ParseScopes(values["scope"], &error);
    if (!error.empty()) return Usage("--scope: " + error);
    row.name = values["name"];
    if (!row.name.empty())
      if (std::string e = ValidateTenantName(row.name); !e.empty())
        return Usage("--name: " + e.replace(e.find("tenant"), 6, "token"));
    row.created_unix_ns = UnixNowNs();
    int64_t seconds = 0;
    if (values.count("expires-days") && values.count("expires-seconds"))
      return Usage("give --expires-days or --expires-seconds, not both");
    if (values.count("expires-days")) {
      if (!ParseInt(values["expires-days"], 1, 3650, &seconds))
        return Usage("--expires-days: expected 1..3650, got '" + values["expires-days"] + "'");
      seconds *= 86400;
    } else if (values.count("expires-seconds") &&
               !ParseInt(values["expires-seconds"], 1, 315360000, &seconds)) {
      return Usage("--expires-seconds: expected 1..315360000, got '" + values["expires-seconds"] +
                   "'");
    }
    row.expires_unix_ns = seconds ? row.created_unix_ns + seconds * 1000000000 : 0;
  } else if (verb == "revoke") {
    if (positional.size() != 1 || !ParseInt(positional[0], 1, INT64_MAX, &revoke_id))
      return Usage("revoke needs one token ID (see tokens list)");
  } else if (!positional.empty()) {
    return Usage("unexpected argument '" + positional[0] + "'");
  }

  std::string error;
  std::unique_ptr<Db> db = Db::Open(values["db"], /*create=*/true, /*read_only=*/false, &error);
  if (db) error = MigrateSchema(*db);
  if (!error.empty()) {
    std::fprintf(stderr, "sightline-server tokens: %s: %s\n", values["db"].c_str(), error.c_str());
    return 1;
  }
  if (verb == "create") {
    const std::string secret = NewTokenSecret();
    if (secret.empty()) {
      std::fprintf(stderr, "sightline-server tokens: the random generator failed\n");
      return 1;
    }
    row.sha256 = Sha256Hex(secret);
    if (error = InsertToken(*db, &row); !error.empty()) {
      std::fprintf(stderr, "sightline-server tokens: %s\n", error.c_str());
      return 1;
    }
    std::fprintf(stderr,
                 "sightline-server tokens: created token %lld for tenant '%s', scopes %s, "
                 "expires %s. It is shown once, on stdout:\n",
                 static_cast<long long>(row.id), row.tenant.c_str(), ScopesText(row.scopes).c_str(),
                 UtcText(row.expires_unix_ns).c_str());
    std::printf("%s\n", secret.c_str());
    return 0;
  }
  if (verb == "revoke") {
    if (error = RevokeToken(*db, revoke_id, UnixNowNs()); !error.empty()) {
      std::fprintf(stderr, "sightline-server tokens: %s\n", error.c_str());
      return 1;
    }
    std::printf("revoked token %lld\n", static_cast<long long>(revoke_id));
    return 0;
  }
  std::vector<TokenRow> rows;
  if (error = ListTokens(*db, &rows); !error.empty()) {
    std::fprintf(stderr, "sightline-server tokens: %s\n", error.c_str());
    return 1;
  }
  std::printf("%-5s %-16s %-18s %-16s %-20s %-20s %s\n", "id", "tenant", "scopes", "name",
              "created", "expires", "revoked");
  for (const TokenRow& r : rows)
    std::printf("%-5lld %-16s %-18s %-16s %-20s %-20s %s\n", static_cast<long long>(r.id),
                r.tenant.c_str(), ScopesText(r.scopes).c_str(),
                r.name.empty() ? "-" : r.name.c_str(), UtcText(r.created_unix_ns).c_str(),
                UtcText(r.expires_unix_ns).c_str(), UtcText(r.revoked_unix_ns).c_str());
  return 0;
}

}  // namespace sightline::server
