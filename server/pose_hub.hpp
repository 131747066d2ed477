#pragma once
// Fan-out of committed poses to live subscribers. Publishing never blocks: each subscriber keeps
// only the newest pose it has not sent yet (latest-pose coalescing), so a slow or stuck
// subscriber costs one slot, never ingest time.
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "sightline/v1/types.pb.h"

namespace sightline::server {

class PoseSubscriber {
 public:
  virtual ~PoseSubscriber() = default;
  // Called from the publishing thread; must not block.
  virtual void Offer(const v1::Pose& pose) = 0;
  // The session ended (closed): the subscriber should finish its stream.
  virtual void SessionClosed() = 0;
  // Called about once a second: a subscriber whose write has not completed for `limit` ends
  // its stream (a reader that stopped reading holds no server resources for long).
  virtual void CancelIfStalled(std::chrono::steady_clock::time_point now,
                               std::chrono::milliseconds limit) = 0;
};

class PoseHub {
 public:
  explicit PoseHub(std::chrono::milliseconds stall_limit = std::chrono::seconds(30));
  ~PoseHub();  // stops the stall watchdog
  PoseHub(const PoseHub&) = delete;
  PoseHub& operator=(const PoseHub&) = delete;

  void Subscribe(int64_t session_id, const std::shared_ptr<PoseSubscriber>& subscriber);
  void Unsubscribe(int64_t session_id, const PoseSubscriber* subscriber);
  void Publish(int64_t session_id, const v1::Pose& pose);
  void CloseSession(int64_t session_id);
  size_t subscribers() const;

 private:
  std::vector<std::shared_ptr<PoseSubscriber>> Targets(int64_t session_id) const;  // -1: all

  const std::chrono::milliseconds stall_limit_;
  mutable std::mutex mutex_;  // guards subscribers_, stopping_
  std::map<int64_t, std::vector<std::weak_ptr<PoseSubscriber>>> subscribers_;
  bool stopping_ = false;
  std::condition_variable wake_;
  std::thread watchdog_;
};

}  // namespace sightline::server
