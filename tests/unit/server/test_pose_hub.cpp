// PoseHub: fan-out to the subscribers of one session, unsubscribing while publishing, and the
// stall watchdog, with real threads (this test also runs under ThreadSanitizer: ./dev test).
#include <gtest/gtest.h>

#include <atomic>
#include <mutex>
#include <thread>
#include <vector>

#include "server/pose_hub.hpp"

namespace sightline::server {
namespace {

// Records what the hub hands it; the seqs of one session must arrive in publishing order.
class Recorder final : public PoseSubscriber {
 public:
  void Offer(const v1::Pose& pose) override {
    std::lock_guard lock(mutex_);
    if (pose.seq() <= last_seq_) out_of_order_ = true;
    last_seq_ = pose.seq();
    ++offers_;
  }
  void SessionClosed() override { closed_ = true; }
  void CancelIfStalled(std::chrono::steady_clock::time_point, std::chrono::milliseconds) override {
    ++stall_checks_;
  }

  int offers() const {
    std::lock_guard lock(mutex_);
    return offers_;
  }
  bool out_of_order() const {
    std::lock_guard lock(mutex_);
    return out_of_order_;
  }
  std::atomic<bool> closed_{false};
  std::atomic<int> stall_checks_{0};

 private:
  mutable std::mutex mutex_;  // guards the three below
  uint64_t last_seq_ = 0;
  int offers_ = 0;
  bool out_of_order_ = false;
};

v1::Pose PoseWithSeq(uint64_t seq) {
  v1::Pose pose;
  pose.set_seq(seq);
  return pose;
}

TEST(PoseHub, OffersPosesToTheSubscribersOfTheirSessionOnly) {
  PoseHub hub;
  auto a = std::make_shared<Recorder>(), b = std::make_shared<Recorder>();
  hub.Subscribe(1, a);
  hub.Subscribe(2, b);
  hub.Publish(1, PoseWithSeq(1));
  hub.Publish(1, PoseWithSeq(2));
  EXPECT_EQ(a->offers(), 2);
  EXPECT_EQ(b->offers(), 0);
  hub.CloseSession(2);
  EXPECT_FALSE(a->closed_);
  EXPECT_TRUE(b->closed_);
  hub.Unsubscribe(1, a.get());
  hub.Publish(1, PoseWithSeq(3));
  EXPECT_EQ(a->offers(), 2);
  EXPECT_EQ(hub.subscribers(), 1u);
}

// One publisher per session (as one worker per session), while two threads subscribe and
// unsubscribe, and subscribers that were dropped without unsubscribing expire. Every subscriber
// sees its session's poses in order; at the end only the kept ones remain.
TEST(PoseHub, SubscribeAndUnsubscribeWhilePublishing) {
  PoseHub hub;
  constexpr int kPoses = 4000;
  std::vector<std::shared_ptr<Recorder>> kept;
  for (int64_t session = 1; session <= 2; ++session) {
    kept.push_back(std::make_shared<Recorder>());
    hub.Subscribe(session, kept.back());
  }
  std::atomic<bool> publishing{true};
  std::atomic<int> churned{0};
  std::vector<std::thread> threads;
  for (int64_t session = 1; session <= 2; ++session)
    threads.emplace_back([&hub, &churned, session] {
      // Publish only once the churn runs: on a busy machine the publishers could otherwise be
      // done before a churn thread was ever scheduled (seen in CI: churned == 0).
      while (churned.load() == 0) std::this_thread::yield();
      for (uint64_t seq = 1; seq <= kPoses; ++seq) hub.Publish(session, PoseWithSeq(seq));
    });
  for (int64_t session = 1; session <= 2; ++session)
    threads.emplace_back([&, session] {
      while (publishing) {
        auto transient = std::make_shared<Recorder>();
        hub.Subscribe(session, transient);
        std::this_thread::yield();
        EXPECT_FALSE(transient->out_of_order());
        if (churned++ % 2) hub.Unsubscribe(session, transient.get());  // else it just expires
      }
    });
  threads[0].join();
  threads[1].join();
  publishing = false;
  threads[2].join();
  threads[3].join();
  for (const auto& r : kept) {
    EXPECT_EQ(r->offers(), kPoses);
    EXPECT_FALSE(r->out_of_order());
  }
  EXPECT_GT(churned.load(), 0);
  hub.Unsubscribe(1, nullptr);  // sweeps expired entries of session 1
  hub.Unsubscribe(2, nullptr);
  EXPECT_EQ(hub.subscribers(), 2u);
}

// The watchdog thread checks every subscriber about once a second while others publish.
TEST(PoseHub, WatchdogChecksSubscribersWhilePublishing) {
  auto r = std::make_shared<Recorder>();
  {
    PoseHub hub(std::chrono::milliseconds(1));
    hub.Subscribe(7, r);
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(1200);
    uint64_t seq = 0;
    while (std::chrono::steady_clock::now() < until) hub.Publish(7, PoseWithSeq(++seq));
  }  // joins the watchdog
  EXPECT_GE(r->stall_checks_.load(), 1);
  EXPECT_FALSE(r->out_of_order());
}

}  // namespace
}  // namespace sightline::server
