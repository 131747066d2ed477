#pragma once
// Per-tenant storage quotas: how many sessions (open and closed) a tenant may keep and how many
// bytes they may hold. Sessions.Create checks them, so a tenant that filled its share cannot
// take more until it deletes closed sessions (Sessions.Delete) or the operator raises it.
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "server/sqlite_db.hpp"

namespace sightline::server {

// 0 in a field: no limit of that kind.
struct TenantQuota {
  int64_t max_sessions = 0;
  int64_t max_stored_bytes = 0;
  bool operator==(const TenantQuota&) const = default;
};

// What a tenant holds: its sessions, and the bytes of what they store (frame payloads, meshes,
// fused surfaces, map snapshots, poses' matrices, session descriptions), not counting SQLite's own
// overhead.
struct TenantUsage {
  int64_t sessions = 0;
  int64_t stored_bytes = 0;
};

// The tenant's own row, if the operator set one.
std::string LoadTenantQuota(Db& db, const std::string& tenant, std::optional<TenantQuota>* out);
std::string SaveTenantQuota(Db& db, const std::string& tenant, const TenantQuota& quota,
                            int64_t now_unix_ns);
std::string RemoveTenantQuota(Db& db, const std::string& tenant);
std::string ListTenantQuotas(Db& db, std::vector<std::pair<std::string, TenantQuota>>* out);
std::string MeasureTenantUsage(Db& db, const std::string& tenant, TenantUsage* out);
// The bytes one session stores (as MeasureTenantUsage counts them).
std::string MeasureSessionBytes(Db& db, int64_t session_id, int64_t* out);

// "" when one more session fits; otherwise why not, for RESOURCE_EXHAUSTED.
std::string QuotaProblem(const std::string& tenant, const TenantUsage& usage,
                         const TenantQuota& quota);

}  // namespace sightline::server
