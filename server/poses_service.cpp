#include "server/poses_service.hpp"

#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include "server/call_auth.hpp"

namespace sightline::server {
namespace {

using Reactor = grpc::ServerWriteReactor<v1::Pose>;

// The hub's handle on one subscription. At most one write in flight and one pose waiting: a
// reader slower than the poses sees the newest one, and ingest never waits for it.
class Subscription final : public PoseSubscriber {
 public:
  Subscription(Reactor* reactor, grpc::CallbackServerContext* context)
      : reactor_(reactor), context_(context) {}

  void Offer(const v1::Pose& pose) override {
    std::unique_lock lock(mutex_);
    if (finished_ || !reactor_) return;
    if (writing_) {
      waiting_ = pose;  // replaces an older waiting pose
      ++coalesced_;
      return;
    }
    StartWriteLocked(lock, pose);
  }

  void CancelIfStalled(std::chrono::steady_clock::time_point now,
                       std::chrono::milliseconds limit) override {
    std::unique_lock lock(mutex_);
    if (!reactor_ || !writing_) return;
    if (!finished_) {
      if (now - write_started_ > limit)
        FinishLocked(lock, grpc::Status(grpc::StatusCode::DEADLINE_EXCEEDED,
                                        "the subscriber read nothing for " +
                                            std::to_string(limit.count()) + " ms"));
      return;
    }
    // Finished, but HTTP/2 sends the status only after the write's data, which the client does
    // not take: the call and up to a flow-control window of poses (~3 MB with BDP probing) would
    // stay until the client reads or disconnects. A client back within another `limit` still
    // gets the status; after that the stream is reset (the client sees CANCELLED).
    if (cancel_sent_ || now - finish_requested_ <= limit) return;
    cancel_sent_ = true;
    cancelling_ = std::this_thread::get_id();
    grpc::CallbackServerContext* context = context_;
    lock.unlock();
    context->TryCancel();
    lock.lock();
    cancelling_ = std::thread::id();
    cancel_returned_.notify_all();
  }

  void SessionClosed() override {
    std::unique_lock lock(mutex_);
    closing_ = true;
    if (!writing_ && !waiting_) FinishLocked(lock, grpc::Status::OK);
  }

  void WriteDone(bool ok) {
    std::unique_lock lock(mutex_);
    writing_ = false;
    if (finished_) return;  // never StartWrite after Finish (the waiting pose is dropped)
    if (!ok) return FinishLocked(lock, grpc::Status(grpc::StatusCode::UNAVAILABLE, "write failed"));
    if (waiting_) {
      const v1::Pose next = *waiting_;
      waiting_.reset();
      return StartWriteLocked(lock, next);
    }
    if (closing_) FinishLocked(lock, grpc::Status::OK);
  }

  void Cancel() {
    std::unique_lock lock(mutex_);
    FinishLocked(lock, grpc::Status(grpc::StatusCode::CANCELLED, "cancelled"));
  }

  void Fail(const grpc::Status& status) {
    std::unique_lock lock(mutex_);
    FinishLocked(lock, status);
  }

  // From OnDone, after which the reactor and the call's context are gone. A TryCancel on
  // another thread still uses the context: wait for it to return (unless OnDone runs inside it).
  void Detach() {
    std::unique_lock lock(mutex_);
    cancel_returned_.wait(lock, [&] {
      return cancelling_ == std::thread::id() || cancelling_ == std::this_thread::get_id();
    });
    reactor_ = nullptr;
  }

 private:
  void StartWriteLocked(std::unique_lock<std::mutex>& lock, const v1::Pose& pose) {
    writing_ = true;
    write_started_ = std::chrono::steady_clock::now();
    current_ = pose;
    Reactor* reactor = reactor_;
    lock.unlock();
    reactor->StartWrite(&current_);
    lock.lock();
  }

  void FinishLocked(std::unique_lock<std::mutex>& lock, const grpc::Status& status) {
    if (finished_ || !reactor_) return;
    finished_ = true;
    finish_requested_ = std::chrono::steady_clock::now();
    Reactor* reactor = reactor_;
    lock.unlock();
    reactor->Finish(status);
    lock.lock();
  }

  std::mutex mutex_;  // guards everything below
  Reactor* reactor_;
  grpc::CallbackServerContext* context_;  // the call's; valid while reactor_ is set
  v1::Pose current_;
  std::optional<v1::Pose> waiting_;
  std::chrono::steady_clock::time_point write_started_;
  bool writing_ = false;
  bool finished_ = false;
  bool closing_ = false;
  std::chrono::steady_clock::time_point finish_requested_;
  bool cancel_sent_ = false;
  std::thread::id cancelling_;  // the thread inside context_->TryCancel(), if any
  std::condition_variable cancel_returned_;
  uint64_t coalesced_ = 0;
};

class SubscribeReactor final : public Reactor {
 public:
  // `auth` is the call's authentication; the subscription is cancelled with UNAUTHENTICATED
  // once its token is revoked or expires.
  SubscribeReactor(grpc::CallbackServerContext* call, ServiceContext context,
                   const std::string& name, const AuthResult& auth)
      : context_(context), subscription_(std::make_shared<Subscription>(this, call)) {
    if (!auth.status.ok()) {
      subscription_->Fail(ToStatus(auth.status));
      return;
    }
    const std::shared_ptr<Session> session = context_.registry->Find(name);
    const std::optional<SessionOwnership> ownership = OwnershipOf(session.get());
    if (const AuthStatus a =
            Authorize(auth.principal, Action::kSubscribe, name, ownership ? &*ownership : nullptr);
        !a.ok()) {
      subscription_->Fail(ToStatus(a));
      return;
    }
    if (!session) {
      subscription_->Fail(
          grpc::Status(grpc::StatusCode::NOT_FOUND, "no session named '" + name + "'"));
      return;
    }
    if (!session->open()) {
      subscription_->Fail(grpc::Status(grpc::StatusCode::FAILED_PRECONDITION,
                                       "session '" + name + "' is closed: no live poses"));
      return;
    }
    session_id_ = session->id();
    watch_ = context_.auth->Watch(auth.principal, [subscription = subscription_] {
      subscription->Fail(grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                                      "the stream's token was revoked or has expired"));
    });
    context_.hub->Subscribe(session_id_, subscription_);
  }

  void OnWriteDone(bool ok) override { subscription_->WriteDone(ok); }
  void OnCancel() override { subscription_->Cancel(); }
  void OnDone() override {
    if (watch_) context_.auth->Unwatch(watch_);
    if (session_id_) context_.hub->Unsubscribe(session_id_, subscription_.get());
    subscription_->Detach();
    delete this;
  }

 private:
  ServiceContext context_;
  std::shared_ptr<Subscription> subscription_;
  int64_t session_id_ = 0;
  uint64_t watch_ = 0;  // the Authenticator's watch on the subscriber's token
};

}  // namespace

grpc::ServerWriteReactor<v1::Pose>* PosesService::Subscribe(grpc::CallbackServerContext* context,
                                                            const v1::SubscribeRequest* request) {
  return new SubscribeReactor(context, context_, request->session(),
                              AuthenticateCall(*context_.auth, *context, context_.call_limiter));
}

}  // namespace sightline::server
