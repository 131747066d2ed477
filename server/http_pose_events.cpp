#include "server/http_pose_events.hpp"

namespace sightline::server {

void HttpPoseEvents::Offer(const v1::Pose& pose) {
  {
    std::lock_guard lock(mutex_);
    if (waiting_) ++coalesced_;
    waiting_ = pose;
  }
  wake_.notify_one();
}

void HttpPoseEvents::SessionClosed() {
  {
    std::lock_guard lock(mutex_);
    closed_ = true;
  }
  wake_.notify_one();
}

HttpPoseEvents::Next HttpPoseEvents::Wait(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  wake_.wait_for(lock, timeout, [&] { return waiting_.has_value() || closed_; });
  Next next;
  next.pose = std::move(waiting_);
  waiting_.reset();
  next.closed = closed_;
  next.coalesced = coalesced_;
  return next;
}

}  // namespace sightline::server
