#include "server/rate_limiter.hpp"

#include <algorithm>

namespace sightline::server {

std::chrono::nanoseconds RateLimiter::Take(int64_t key, bool reserve,
                                           std::chrono::steady_clock::time_point now) {
  if (rate_per_s_ <= 0) return std::chrono::nanoseconds(0);
  std::lock_guard lock(mutex_);
  auto [it, inserted] = buckets_.try_emplace(key, Bucket{burst_, now});
  Bucket& b = it->second;
  if (!inserted) {
    const double elapsed_s = std::chrono::duration<double>(now - b.last).count();
    b.tokens = std::min(burst_, b.tokens + std::max(0.0, elapsed_s) * rate_per_s_);
    b.last = now;
  }
  if (b.tokens >= 1) {
    b.tokens -= 1;
    return std::chrono::nanoseconds(0);
  }
  const auto wait =
      std::chrono::nanoseconds(static_cast<int64_t>((1 - b.tokens) / rate_per_s_ * 1e9));
  if (reserve) b.tokens -= 1;
  return wait;
}

}  // namespace sightline::server
