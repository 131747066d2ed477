#include "server/quota_command.hpp"

#include <charconv>
#include <cstdio>
#include <memory>
#include <optional>

#include "server/auth.hpp"
#include "server/schema.hpp"
#include "server/tenant_quota.hpp"

namespace sightline::server {
namespace {

constexpr const char* kQuotaUsage =
    R"(usage: sightline-server quota set --db FILE --tenant T [--max-sessions N] [--max-stored-gb G]
       sightline-server quota clear --db FILE --tenant T
       sightline-server quota show --db FILE [--tenant T]

Storage quotas per tenant, in the server's database FILE. A tenant may keep at most
--max-sessions sessions (open and closed) and --max-stored-gb GB in them (frame payloads, meshes,
map snapshots, poses; 0 = no limit). At or beyond either, its Sessions.Create gets
RESOURCE_EXHAUSTED until it deletes closed sessions (sightline sessions delete NAME). Tenants
without a quota of their own have the server's --tenant-max-sessions and --tenant-max-stored-gb.
A running server applies a change at the tenant's next Sessions.Create.

  set    give the tenant its own quota (a field left out keeps its value, else no limit)
  clear  remove it: the server's defaults apply again
  show   each tenant with a quota of its own, or one tenant: its quota and what it stores now
)";

int Usage(const std::string& error) {
  std::fprintf(stderr, "sightline-server quota: %s\n(try sightline-server quota --help)\n",
               error.c_str());
  return 2;
}

int Fail(const std::string& error) {
  std::fprintf(stderr, "sightline-server quota: %s\n", error.c_str());
  return 1;
}

bool ParseCount(const std::string& text, int64_t hi, int64_t* out) {
  int64_t v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size() || v < 0 || v > hi) return false;
  *out = v;
  return true;
}

std::string Limit(int64_t value, const char* unit) {
  if (value == 0) return "no limit";
  if (std::string(unit) == "GB") {
    char text[32];
    std::snprintf(text, sizeof text, "%.3g GB", static_cast<double>(value) / 1e9);
    return text;
  }
  return std::to_string(value) + (*unit ? std::string(" ") + unit : std::string());
}

}  // namespace

int RunQuotaCommand(std::span<const std::string> args) {
  if (args.empty()) return Usage("expected set, clear or show");
  const std::string& verb = args[0];
  if (verb == "-h" || verb == "--help") {
    std::fputs(kQuotaUsage, stdout);
    return 0;
  }
  std::string db_path, tenant;
  std::optional<int64_t> max_sessions, max_gb;
  for (size_t i = 1; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "-h" || arg == "--help") {
      std::fputs(kQuotaUsage, stdout);
      return 0;
    }
    if (arg.rfind("--", 0) != 0) return Usage("unexpected argument '" + arg + "'");
    if (i + 1 >= args.size()) return Usage(arg + " needs a value");
    const std::string& value = args[++i];
    int64_t n = 0;
    if (arg == "--db") {
      db_path = value;
    } else if (arg == "--tenant") {
      tenant = value;
    } else if (arg == "--max-sessions") {
      if (!ParseCount(value, 10000000, &n))
        return Usage("--max-sessions: expected 0..10000000, got '" + value + "'");
      max_sessions = n;
    } else if (arg == "--max-stored-gb") {
      if (!ParseCount(value, 1000000, &n))
        return Usage("--max-stored-gb: expected 0..1000000, got '" + value + "'");
      max_gb = n;
    } else {
      return Usage("unknown flag " + arg);
    }
  }
  if (verb != "set" && verb != "clear" && verb != "show")
    return Usage("unknown command '" + verb + "': expected set, clear or show");
  if (db_path.empty()) return Usage("--db FILE is required");
  if (tenant.empty() && verb != "show") return Usage("--tenant T is required");
  if (!tenant.empty())
    if (std::string e = ValidateTenantName(tenant); !e.empty()) return Usage("--tenant: " + e);
  if (verb == "set" && !max_sessions && !max_gb)
    return Usage("set needs --max-sessions, --max-stored-gb or both");
  if (verb != "set" && (max_sessions || max_gb))
    return Usage("--max-sessions and --max-stored-gb go with set");

  std::string error;
  std::unique_ptr<Db> db = Db::Open(db_path, /*create=*/true, /*read_only=*/false, &error);
  if (db) error = MigrateSchema(*db);
  if (!error.empty()) return Fail(db_path + ": " + error);
  if (verb == "set") {
    std::optional<TenantQuota> current;
    if (error = LoadTenantQuota(*db, tenant, &current); !error.empty()) return Fail(error);
    TenantQuota quota = current.value_or(TenantQuota{});
    if (max_sessions) quota.max_sessions = *max_sessions;
    if (max_gb) quota.max_stored_bytes = *max_gb * 1'000'000'000;
    if (error = SaveTenantQuota(*db, tenant, quota, UnixNowNs()); !error.empty())
      return Fail(error);
    std::printf("tenant '%s': at most %s, %s\n", tenant.c_str(),
                Limit(quota.max_sessions, "sessions").c_str(),
                Limit(quota.max_stored_bytes, "GB").c_str());
    return 0;
  }
  if (verb == "clear") {
    if (error = RemoveTenantQuota(*db, tenant); !error.empty()) return Fail(error);
    std::printf("tenant '%s': the server's default quota\n", tenant.c_str());
    return 0;
  }
  std::vector<std::pair<std::string, TenantQuota>> rows;
  if (tenant.empty()) {
    if (error = ListTenantQuotas(*db, &rows); !error.empty()) return Fail(error);
  } else {
    std::optional<TenantQuota> own;
    if (error = LoadTenantQuota(*db, tenant, &own); !error.empty()) return Fail(error);
    if (!own)
      std::printf("tenant '%s' has no quota of its own (the server's defaults)\n", tenant.c_str());
    else
      rows.push_back({tenant, *own});
  }
  std::printf("%-20s %-16s %-14s %-10s %s\n", "tenant", "max sessions", "max stored", "sessions",
              "stored");
  for (const auto& [name, quota] : rows) {
    TenantUsage usage;
    if (error = MeasureTenantUsage(*db, name, &usage); !error.empty()) return Fail(error);
    std::printf("%-20s %-16s %-14s %-10lld %.1f MB\n", name.c_str(),
                Limit(quota.max_sessions, "").c_str(), Limit(quota.max_stored_bytes, "GB").c_str(),
                static_cast<long long>(usage.sessions),
                static_cast<double>(usage.stored_bytes) / 1e6);
  }
  return 0;
}

}  // namespace sightline::server
