#pragma once
// One thread that runs short callbacks at their due time: an ingest stream held back by its
// token's rate resumes reading from here (a reaction must never sleep).
#include <chrono>
#include <condition_variable>
#include <functional>
#include <map>
#include <mutex>
#include <thread>

namespace sightline::server {

class DelayQueue {
 public:
  DelayQueue();
  // Drops callbacks not yet due and joins the thread.
  ~DelayQueue();
  DelayQueue(const DelayQueue&) = delete;
  DelayQueue& operator=(const DelayQueue&) = delete;

  // Runs `fn` on the queue's thread once `delay` has passed. `fn` must not block.
  void After(std::chrono::nanoseconds delay, std::function<void()> fn);

 private:
  void Loop();
  std::mutex mutex_;  // guards due_, stopping_
  std::condition_variable wake_;
  std::multimap<std::chrono::steady_clock::time_point, std::function<void()>> due_;
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace sightline::server
