#pragma once
// One HTTP event stream's subscription to a session's poses. The hub offers poses from the
// publishing thread; the gateway's stream thread takes them. Like the gRPC subscription it keeps
// only the newest pose not yet sent, so a slow browser costs one slot, never ingest time.
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <optional>

#include "server/pose_hub.hpp"

namespace sightline::server {

class HttpPoseEvents final : public PoseSubscriber {
 public:
  void Offer(const v1::Pose& pose) override;
  void SessionClosed() override;
  // The stream thread notices a stalled client itself (its write times out), so nothing here.
  void CancelIfStalled(std::chrono::steady_clock::time_point, std::chrono::milliseconds) override {}

  struct Next {
    std::optional<v1::Pose> pose;  // the newest pose since the last call, if any
    bool closed = false;           // the session was closed
    uint64_t coalesced = 0;        // poses replaced by newer ones before they were sent, total
  };
  // Waits up to `timeout` for a pose or the session's end.
  Next Wait(std::chrono::milliseconds timeout);

 private:
  std::mutex mutex_;  // guards waiting_, closed_, coalesced_
  std::condition_variable wake_;
  std::optional<v1::Pose> waiting_;
  bool closed_ = false;
  uint64_t coalesced_ = 0;
};

}  // namespace sightline::server
