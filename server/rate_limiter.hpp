#pragma once
// Request rate per token (docs/security.md, limits): one token bucket per key (a token id) that
// refills at `rate_per_s` up to `burst`. Unary calls that find their bucket empty are refused with
// RESOURCE_EXHAUSTED; ingest streams instead wait the returned delay before reading the next
// frame, so the agent's spool absorbs the excess (backpressure, nothing lost).
#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>

namespace sightline::server {

class RateLimiter {
 public:
  // rate_per_s <= 0 disables the limit (every Take returns 0).
  RateLimiter(double rate_per_s, double burst) : rate_per_s_(rate_per_s), burst_(burst) {}

  // Takes one unit for `key` now: 0 when there was one; otherwise how long until there is.
  // With `reserve`, the unit is taken anyway (the bucket goes negative): the caller waits the
  // returned time and then proceeds, so reservations queue up in order.
  std::chrono::nanoseconds Take(int64_t key, bool reserve,
                                std::chrono::steady_clock::time_point now);

  double rate_per_s() const { return rate_per_s_; }

 private:
  struct Bucket {
    double tokens = 0;
    std::chrono::steady_clock::time_point last;
  };
  const double rate_per_s_;
  const double burst_;
  std::mutex mutex_;  // guards buckets_
  std::map<int64_t, Bucket> buckets_;
};

}  // namespace sightline::server
