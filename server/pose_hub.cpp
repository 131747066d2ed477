#include "server/pose_hub.hpp"

#include <algorithm>

namespace sightline::server {

PoseHub::PoseHub(std::chrono::milliseconds stall_limit) : stall_limit_(stall_limit) {
  watchdog_ = std::thread([this] {
    std::unique_lock lock(mutex_);
    while (!wake_.wait_for(lock, std::chrono::seconds(1), [&] { return stopping_; })) {
      lock.unlock();
      const auto now = std::chrono::steady_clock::now();
      for (const auto& s : Targets(-1)) s->CancelIfStalled(now, stall_limit_);
      lock.lock();
    }
  });
}

PoseHub::~PoseHub() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  watchdog_.join();
}

std::vector<std::shared_ptr<PoseSubscriber>> PoseHub::Targets(int64_t session_id) const {
  std::vector<std::shared_ptr<PoseSubscriber>> targets;
  std::lock_guard lock(mutex_);
  for (const auto& [id, list] : subscribers_) {
    if (session_id >= 0 && id != session_id) continue;
    for (const auto& w : list)
      if (auto s = w.lock()) targets.push_back(std::move(s));
  }
  return targets;
}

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
  for (const auto& s : Targets(session_id)) s->Offer(pose);  // outside the lock: Offer locks
}

void PoseHub::CloseSession(int64_t session_id) {
  for (const auto& s : Targets(session_id)) s->SessionClosed();
}

size_t PoseHub::subscribers() const {
  std::lock_guard lock(mutex_);
  size_t n = 0;
  for (const auto& [id, list] : subscribers_) n += list.size();
  return n;
}

}  // namespace sightline::server
