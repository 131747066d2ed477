#include "server/pose_hub.hpp"

#include <algorithm>

namespace sightline::server {

void PoseHub::Subscribe(int64_t session_id, const std::shared_ptr<PoseSubscriber>& subscriber) {
  std::lock_guard lock(mutex_);
  subscribers_[session_id].push_back(subscriber);
}

void PoseHub::Unsubscribe(int64_t session_id, const PoseSubscriber* subscriber) {
  std::lock_guard lock(mutex_);
  auto it = subscribers_.find(session_id);
  if (it == subscribers_.end()) return;
  std::erase_if(it->second, [&](const std::weak_ptr<PoseSubscriber>& w) {
    const auto s = w.lock();
    return !s || s.get() == subscriber;
  });
}

void PoseHub::Publish(int64_t session_id, const v1::Pose& pose) {
  std::vector<std::shared_ptr<PoseSubscriber>> targets;
  {
    std::lock_guard lock(mutex_);
    auto it = subscribers_.find(session_id);
    if (it == subscribers_.end()) return;
    for (const auto& w : it->second)
      if (auto s = w.lock()) targets.push_back(std::move(s));
  }
  for (const auto& s : targets) s->Offer(pose);  // outside the lock: Offer takes its own
}

void PoseHub::CloseSession(int64_t session_id) {
  std::vector<std::shared_ptr<PoseSubscriber>> targets;
  {
    std::lock_guard lock(mutex_);
    auto it = subscribers_.find(session_id);
    if (it == subscribers_.end()) return;
    for (const auto& w : it->second)
      if (auto s = w.lock()) targets.push_back(std::move(s));
  }
  for (const auto& s : targets) s->SessionClosed();
}

size_t PoseHub::subscribers() const {
  std::lock_guard lock(mutex_);
  size_t n = 0;
  for (const auto& [id, list] : subscribers_) n += list.size();
  return n;
}

}  // namespace sightline::server
