#include "server/tenant_quota.hpp"

#include <cstdio>

namespace sightline::server {
namespace {

// The payload bytes of every table over the sessions that '@' stands for (a subquery or ?1).
constexpr const char* kBytesOf =
    "SELECT (SELECT COALESCE(SUM(LENGTH(range_data) + LENGTH(intensity_data)), 0) FROM frames "
    "WHERE session_id IN (@)) + "
    "(SELECT COALESCE(SUM(LENGTH(positions) + LENGTH(normals) + LENGTH(triangles)), 0) FROM "
    "meshes WHERE session_id IN (@)) + "
    "(SELECT COALESCE(SUM(LENGTH(data)), 0) FROM map_snapshots WHERE session_id IN (@)) + "
    "(SELECT COALESCE(SUM(LENGTH(edges) + LENGTH(positions) + LENGTH(normals) + "
    "LENGTH(triangles)), 0) FROM surface_chunks WHERE session_id IN (@)) + "
    "(SELECT COALESCE(SUM(LENGTH(information) + COALESCE(LENGTH(world_sensor), 0)), 0) FROM "
    "poses WHERE session_id IN (@)) + "
    "(SELECT COALESCE(SUM(LENGTH(sensor) + LENGTH(sensor_text) + LENGTH(tracker) + "
    "LENGTH(tracker_text) + COALESCE(LENGTH(tracker_state), 0)), 0) FROM sessions WHERE id IN "
    "(@))";

std::string BytesQuery(const std::string& sessions) {
  std::string sql = kBytesOf;
  for (size_t at = sql.find('@'); at != std::string::npos; at = sql.find('@', at + sessions.size()))
    sql.replace(at, 1, sessions);
  return sql;
}

std::string Megabytes(int64_t bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f MB", static_cast<double>(bytes) / 1e6);
  return text;
}

}  // namespace

std::string LoadTenantQuota(Db& db, const std::string& tenant, std::optional<TenantQuota>* out) {
  out->reset();
  Statement q =
      db.Prepare("SELECT max_sessions, max_stored_bytes FROM tenant_quotas WHERE tenant = ?");
  q.Bind(1, tenant);
  const int rc = q.Step();
  if (rc == SQLITE_ROW) *out = TenantQuota{q.Int(0), q.Int(1)};
  return rc == SQLITE_ROW || rc == SQLITE_DONE ? "" : db.LastError();
}

std::string SaveTenantQuota(Db& db, const std::string& tenant, const TenantQuota& quota,
                            int64_t now_unix_ns) {
  return db
      .Prepare(
          "INSERT INTO tenant_quotas (tenant, max_sessions, max_stored_bytes, updated_unix_ns) "
          "VALUES (?1, ?2, ?3, ?4) ON CONFLICT (tenant) DO UPDATE SET max_sessions = ?2, "
          "max_stored_bytes = ?3, updated_unix_ns = ?4")
      .Bind(1, tenant)
      .Bind(2, quota.max_sessions)
      .Bind(3, quota.max_stored_bytes)
      .Bind(4, now_unix_ns)
      .Run();
}

std::string RemoveTenantQuota(Db& db, const std::string& tenant) {
  return db.Prepare("DELETE FROM tenant_quotas WHERE tenant = ?").Bind(1, tenant).Run();
}

std::string ListTenantQuotas(Db& db, std::vector<std::pair<std::string, TenantQuota>>* out) {
  out->clear();
  Statement q = db.Prepare(
      "SELECT tenant, max_sessions, max_stored_bytes FROM tenant_quotas ORDER BY tenant");
  int rc;
  while ((rc = q.Step()) == SQLITE_ROW) out->push_back({q.Text(0), {q.Int(1), q.Int(2)}});
  return rc == SQLITE_DONE ? "" : db.LastError();
}

std::string MeasureTenantUsage(Db& db, const std::string& tenant, TenantUsage* out) {
  Statement count = db.Prepare("SELECT COUNT(*) FROM sessions WHERE tenant = ?");
  count.Bind(1, tenant);
  if (count.Step() != SQLITE_ROW) return db.LastError();
  out->sessions = count.Int(0);
  Statement bytes = db.Prepare(BytesQuery("SELECT id FROM sessions WHERE tenant = ?1"));
  bytes.Bind(1, tenant);
  if (bytes.Step() != SQLITE_ROW) return db.LastError();
  out->stored_bytes = bytes.Int(0);
  return "";
}

std::string MeasureSessionBytes(Db& db, int64_t session_id, int64_t* out) {
  Statement bytes = db.Prepare(BytesQuery("?1"));
  bytes.Bind(1, session_id);
  if (bytes.Step() != SQLITE_ROW) return db.LastError();
  *out = bytes.Int(0);
  return "";
}

std::string QuotaProblem(const std::string& tenant, const TenantUsage& usage,
                         const TenantQuota& quota) {
  const std::string advice =
      ": delete closed sessions (sightline sessions delete NAME) or ask the operator to raise the "
      "quota (sightline-server quota set)";
  if (quota.max_sessions > 0 && usage.sessions >= quota.max_sessions)
    return "tenant '" + tenant + "' stores " + std::to_string(usage.sessions) +
           " sessions, its quota" + advice;
  if (quota.max_stored_bytes > 0 && usage.stored_bytes >= quota.max_stored_bytes)
    return "tenant '" + tenant + "' stores " + Megabytes(usage.stored_bytes) + ", its quota is " +
           Megabytes(quota.max_stored_bytes) + advice;
  return "";
}

}  // namespace sightline::server
