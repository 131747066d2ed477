#pragma once
// A fixed-bucket latency histogram in the shape Prometheus expects (cumulative buckets, sum,
// count), cheap enough to record on the SQLite writer thread after every commit.
#include <array>
#include <cstdint>
#include <mutex>

namespace sightline::server {

struct LatencySnapshot {
  // Upper bounds of the buckets, seconds; the last bucket (+Inf) is `count`.
  static constexpr std::array<double, 12> kBounds = {0.001, 0.002, 0.005, 0.01, 0.02, 0.05,
                                                     0.1,   0.2,   0.5,   1.0,  2.0,  5.0};
  std::array<uint64_t, kBounds.size()> cumulative{};  // observations <= kBounds[i]
  uint64_t count = 0;
  double sum_s = 0;
};

class LatencyHistogram {
 public:
  void Record(double seconds) {
    std::lock_guard lock(mutex_);
    for (size_t i = 0; i < LatencySnapshot::kBounds.size(); ++i)
      if (seconds <= LatencySnapshot::kBounds[i]) ++data_.cumulative[i];
    ++data_.count;
    data_.sum_s += seconds;
  }
  LatencySnapshot Snapshot() const {
    std::lock_guard lock(mutex_);
    return data_;
  }

 private:
  mutable std::mutex mutex_;  // guards data_
  LatencySnapshot data_;
};

}  // namespace sightline::server
