#pragma once
// Fan-out of committed poses to live subscribers. Publishing never blocks: each subscriber keeps
// only the newest pose it has not sent yet (latest-pose coalescing), so a slow or stuck
// subscriber costs one slot, never ingest time.
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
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
};

class PoseHub {
 public:
  void Subscribe(int64_t session_id, const std::shared_ptr<PoseSubscriber>& subscriber);
  void Unsubscribe(int64_t session_id, const PoseSubscriber* subscriber);
  void Publish(int64_t session_id, const v1::Pose& pose);
  void CloseSession(int64_t session_id);
  size_t subscribers() const;

 private:
  mutable std::mutex mutex_;  // guards subscribers_
  std::map<int64_t, std::vector<std::weak_ptr<PoseSubscriber>>> subscribers_;
};

}  // namespace sightline::server
