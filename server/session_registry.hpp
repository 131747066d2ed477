#pragma once
// The server's sessions by name: created, found, listed and closed here; each is a Session with
// its own worker. Loaded from the store at start, so sessions resume after a restart.
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "server/pose_hub.hpp"
#include "server/session.hpp"
#include "server/store.hpp"
#include "sightline/v1/sessions.pb.h"

namespace sightline::server {

struct RegistryResult {
  int code = 0;  // grpc::StatusCode
  std::string message;
  std::shared_ptr<Session> session;
  int64_t bytes_freed = 0;  // Delete
  bool ok() const { return code == 0; }
};

class SessionRegistry {
 public:
  SessionRegistry(Store* store, PoseHub* hub, const SessionLimits& limits);
  // Loads every stored session. "" on success. A session whose stored state breaks the store's
  // invariants (Store::CheckInvariants) is repaired where the store can (Store::RepairGaps; listed
  // by repaired()). One still broken, or whose state cannot be read, is quarantined instead: not
  // served, its name refused for new sessions with FAILED_PRECONDITION, and listed by
  // quarantined(); the others load as usual. Only a storage failure of the whole store is an
  // error.
  std::string Load();
  struct SessionNote {
    std::string name;
    std::string tenant;
    std::string reason;
  };
  std::vector<SessionNote> repaired() const;
  std::vector<SessionNote> quarantined() const;

  // A session of `tenant`, owned by `owner` (the creating principal's subject). Names are one
  // namespace across tenants: a name another tenant uses gives ALREADY_EXISTS, and only open
  // sessions of one tenant count against `max_open_per_tenant` (RESOURCE_EXHAUSTED beyond). A
  // new session also needs room in the tenant's storage quota (its own row, else
  // `default_quota`), where its closed sessions count too.
  RegistryResult Create(const v1::CreateSessionRequest& request, const std::string& tenant,
                        const std::string& owner);
  void set_max_open_per_tenant(int n) { max_open_per_tenant_ = n; }
  void set_default_quota(const TenantQuota& quota) { default_quota_ = quota; }
  std::shared_ptr<Session> Find(const std::string& name) const;
  std::vector<std::shared_ptr<Session>> List() const;
  RegistryResult Close(const std::string& name);
  // Removes a closed session of `tenant` and everything it stored (FAILED_PRECONDITION while
  // open; NOT_FOUND for a name another tenant uses, as for a missing one).
  RegistryResult Delete(const std::string& name, const std::string& tenant);
  // Stops every worker (queued, unacknowledged frames are dropped: agents resend them). The
  // sessions stay alive until the registry is destroyed, after the store has drained.
  void StopAll();

 private:
  Store* store_;
  PoseHub* hub_;
  const SessionLimits limits_;
  int max_open_per_tenant_ = 10;
  TenantQuota default_quota_;
  mutable std::mutex mutex_;  // guards sessions_ and serialises Create/Close/Delete
  std::map<std::string, std::shared_ptr<Session>> sessions_;
  std::vector<SessionNote> repaired_;     // guarded by mutex_; set by Load() only
  std::vector<SessionNote> quarantined_;  // guarded by mutex_; set by Load() only
};

}  // namespace sightline::server
