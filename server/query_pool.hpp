#pragma once
// The threads that run what a gRPC reaction must not (SQLite reads, waits for commits): a fixed
// pool with a bounded queue, so a flood of queries is refused instead of queued without end.
#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace sightline::server {

class QueryPool {
 public:
  QueryPool(int threads, int max_queued);
  ~QueryPool();  // runs what is queued, then joins
  QueryPool(const QueryPool&) = delete;
  QueryPool& operator=(const QueryPool&) = delete;
  // false when the queue is full (the caller answers RESOURCE_EXHAUSTED).
  bool Post(std::function<void()> task);

 private:
  const size_t max_queued_;
  std::mutex mutex_;  // guards tasks_, stopping_
  std::condition_variable wake_;
  std::deque<std::function<void()>> tasks_;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace sightline::server
