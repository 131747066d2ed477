#pragma once
// What every service handler shares: the store, the sessions, the pose hub, the query threads.
#include "server/pose_hub.hpp"
#include "server/query_pool.hpp"
#include "server/session_registry.hpp"
#include "server/store.hpp"

namespace sightline::server {

struct ServiceContext {
  Store* store = nullptr;
  SessionRegistry* registry = nullptr;
  PoseHub* hub = nullptr;
  QueryPool* pool = nullptr;
};

}  // namespace sightline::server
