#pragma once
// What every service handler shares: the store, the sessions, the pose hub, the query threads.
#include "server/auth.hpp"
#include "server/delay_queue.hpp"
#include "server/pose_hub.hpp"
#include "server/query_pool.hpp"
#include "server/rate_limiter.hpp"
#include "server/session_registry.hpp"
#include "server/store.hpp"

namespace sightline::server {

struct ServiceContext {
  Store* store = nullptr;
  SessionRegistry* registry = nullptr;
  PoseHub* hub = nullptr;
  QueryPool* pool = nullptr;
  Authenticator* auth = nullptr;         // every call is authenticated with it (required)
  RateLimiter* call_limiter = nullptr;   // unary calls and stream starts per token
  RateLimiter* frame_limiter = nullptr;  // ingest frames per token (reads are delayed)
  DelayQueue* delays = nullptr;          // where delayed reads resume
};

}  // namespace sightline::server
