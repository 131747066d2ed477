#include "server/session_registry.hpp"

#include <chrono>
#include <random>

#include "proto/wire/convert.hpp"
#include "server/request_checks.hpp"

namespace sightline::server {
namespace {

constexpr int kNotFound = 5;
constexpr int kAlreadyExists = 6;
constexpr int kResourceExhausted = 8;
constexpr int kFailedPrecondition = 9;
constexpr int kInternal = 13;

int64_t NowUnixNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string NewUuid() {
  std::random_device device;
  std::mt19937_64 rng((static_cast<uint64_t>(device()) << 32) ^ device() ^
                      static_cast<uint64_t>(NowUnixNs()));
  const uint64_t hi = (rng() & ~0xF000ull) | 0x4000ull;                         // version 4
  const uint64_t lo = (rng() & 0x3FFFFFFFFFFFFFFFull) | 0x8000000000000000ull;  // variant 1
  char text[37];
  std::snprintf(text, sizeof text, "%08x-%04x-%04x-%04x-%012llx", static_cast<unsigned>(hi >> 32),
                static_cast<unsigned>((hi >> 16) & 0xFFFF), static_cast<unsigned>(hi & 0xFFFF),
                static_cast<unsigned>(lo >> 48),
                static_cast<unsigned long long>(lo & 0xFFFFFFFFFFFFull));
  return text;
}

}  // namespace

SessionRegistry::SessionRegistry(Store* store, PoseHub* hub, const SessionLimits& limits)
    : store_(store), hub_(hub), limits_(limits) {}

std::string SessionRegistry::Load() {
  std::vector<SessionRow> rows;
  std::string error = store_->LoadSessions(&rows);
  if (!error.empty()) return error;
  std::lock_guard lock(mutex_);
  for (SessionRow& row : rows) {
    std::string problem;
    error = store_->CheckInvariants(row.id, &problem);
    if (error.empty() && !problem.empty()) {
      std::vector<std::string> repairs;
      error = store_->RepairGaps(row.id, &repairs);
      for (const std::string& r : repairs)
        repaired_.push_back({row.name, row.tenant, problem + ": " + r});
      if (error.empty() && !repairs.empty()) error = store_->CheckInvariants(row.id, &problem);
    }
    SessionCounts counts;
    if (error.empty() && problem.empty()) error = store_->LoadCounts(row.id, &counts);
    // One session's damaged rows (or rows its reads fail on) must not keep the rest offline.
    if (!error.empty() || !problem.empty()) {
      quarantined_.push_back({row.name, row.tenant, !problem.empty() ? problem : error});
      continue;
    }
    const std::string name = row.name;
    sessions_[name] = std::make_shared<Session>(std::move(row), counts, store_, hub_, limits_);
  }
  return "";
}

std::vector<SessionRegistry::SessionNote> SessionRegistry::repaired() const {
  std::lock_guard lock(mutex_);
  return repaired_;
}

std::vector<SessionRegistry::SessionNote> SessionRegistry::quarantined() const {
  std::lock_guard lock(mutex_);
  return quarantined_;
}

RegistryResult SessionRegistry::Create(const v1::CreateSessionRequest& request,
                                       const std::string& tenant, const std::string& owner) {
  core::PipelineConfig config;
  if (const RequestCheck check = CheckCreateSession(request, &config); !check.ok())
    return {check.code, check.message, nullptr};

  std::lock_guard lock(mutex_);
  for (const SessionNote& q : quarantined_)
    if (q.name == request.name())
      return {kFailedPrecondition,
              "session '" + q.name + "' is quarantined: its stored state is damaged (" +
                  (q.tenant == tenant ? q.reason : std::string("see the server's log")) +
                  "); repair or remove it in the database",
              nullptr};
  auto it = sessions_.find(request.name());
  if (it != sessions_.end()) {
    const std::shared_ptr<Session>& existing = it->second;
    if (!request.open_existing() || existing->row().tenant != tenant)
      return {kAlreadyExists, "a session named '" + request.name() + "' exists", nullptr};
    if (!existing->open())
      return {kAlreadyExists, "session '" + request.name() + "' exists and is closed", nullptr};
    if (existing->row().sensor.SerializeAsString() != request.sensor().SerializeAsString())
      return {kAlreadyExists,
              "session '" + request.name() + "' exists with a different sensor description",
              nullptr};
    return {0, "", existing};
  }
  int open_in_tenant = 0;
  for (const auto& [name, s] : sessions_) open_in_tenant += s->open() && s->row().tenant == tenant;
  if (open_in_tenant >= max_open_per_tenant_)
    return {kResourceExhausted,
            "tenant '" + tenant + "' already has " + std::to_string(open_in_tenant) +
                " open sessions, the most allowed: close one first",
            nullptr};
  TenantUsage usage;
  std::optional<TenantQuota> own_quota;
  if (const std::string error = store_->LoadTenantUsage(tenant, &usage, &own_quota); !error.empty())
    return {kInternal, "storage: " + error, nullptr};
  if (const std::string problem = QuotaProblem(tenant, usage, own_quota.value_or(default_quota_));
      !problem.empty())
    return {kResourceExhausted, problem, nullptr};
  SessionRow row;
  row.uuid = NewUuid();
  row.tenant = tenant;
  row.owner = owner;
  row.name = request.name();
  row.open = true;
  row.created_unix_ns = row.updated_unix_ns = NowUnixNs();
  row.retention = request.retention() == v1::FRAME_RETENTION_UNSPECIFIED ? v1::FRAME_RETENTION_ALL
                                                                         : request.retention();
  row.sensor = request.sensor();
  row.tracker = wire::Resolved(request.tracker());
  const std::string error = store_->CreateSession(&row);
  if (!error.empty()) return {kInternal, "storage: " + error, nullptr};
  auto session = std::make_shared<Session>(std::move(row), SessionCounts{}, store_, hub_, limits_);
  sessions_[request.name()] = session;
  return {0, "", session};
}

std::shared_ptr<Session> SessionRegistry::Find(const std::string& name) const {
  std::lock_guard lock(mutex_);
  auto it = sessions_.find(name);
  return it == sessions_.end() ? nullptr : it->second;
}

std::vector<std::shared_ptr<Session>> SessionRegistry::List() const {
  std::lock_guard lock(mutex_);
  std::vector<std::shared_ptr<Session>> out;
  for (const auto& [name, s] : sessions_) out.push_back(s);
  return out;
}

RegistryResult SessionRegistry::Close(const std::string& name) {
  std::lock_guard lock(mutex_);
  auto it = sessions_.find(name);
  if (it == sessions_.end()) return {kNotFound, "no session named '" + name + "'", nullptr};
  if (it->second->open()) {
    const int64_t now = NowUnixNs();
    const std::string error = store_->CloseSession(it->second->id(), now);
    if (!error.empty()) return {kInternal, "storage: " + error, nullptr};
    it->second->Close(now);
  }
  return {0, "", it->second};
}

RegistryResult SessionRegistry::Delete(const std::string& name, const std::string& tenant) {
  std::lock_guard lock(mutex_);
  auto it = sessions_.find(name);
  if (it == sessions_.end() || it->second->row().tenant != tenant)
    return {kNotFound, "no session named '" + name + "'", nullptr};
  if (it->second->open())
    return {kFailedPrecondition, "session '" + name + "' is open: close it first", nullptr};
  it->second->Stop();
  // After the worker's last commit, whose callbacks have run once this returns.
  int64_t bytes = 0;
  const std::string error = store_->DeleteSession(it->second->id(), &bytes);
  if (!error.empty()) return {kInternal, "storage: " + error, nullptr};
  RegistryResult result{0, "", it->second};
  result.bytes_freed = bytes;
  sessions_.erase(it);
  return result;
}

void SessionRegistry::StopAll() {
  std::lock_guard lock(mutex_);
  for (auto& [name, session] : sessions_) session->Stop();
}

}  // namespace sightline::server
