#include "server/ingest_service.hpp"

#include <cstdio>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>

#include "proto/wire/frame_codec.hpp"
#include "server/call_auth.hpp"
#include "server/request_checks.hpp"

namespace sightline::server {
namespace {

using Reactor = grpc::ServerBidiReactor<v1::IngestRequest, v1::IngestResponse>;

// The write side of one stream, shared with the session worker and the store's callbacks.
// One write in flight at a time (gRPC's rule); Finish exactly once, after the last write.
class StreamLink final : public IngestLink {
 public:
  explicit StreamLink(Reactor* reactor) : reactor_(reactor) {}

  void Send(const v1::IngestResponse& response) override {
    std::unique_lock lock(mutex_);
    if (finished_ || !reactor_) return;
    if (!response.has_resume() && outstanding_ > 0) --outstanding_;
    pending_.push_back(response);
    WriteNextLocked(lock);
  }

  void Fail(int code, const std::string& message) override {
    std::unique_lock lock(mutex_);
    if (finished_ || failure_) return;
    failure_ = grpc::Status(static_cast<grpc::StatusCode>(code), message);
    pending_.clear();
    if (!writing_) FinishLocked(lock, *failure_);
  }

  bool failed() const override {
    std::lock_guard lock(mutex_);
    return failure_.has_value() || finished_;
  }

  void ItemQueued() {
    std::lock_guard lock(mutex_);
    ++outstanding_;
  }

  // The agent half-closed: finish once every queued item was answered.
  void ClientDone() {
    std::unique_lock lock(mutex_);
    client_done_ = true;
    MaybeFinishLocked(lock);
  }

  void WriteDone(bool ok) {
    std::unique_lock lock(mutex_);
    writing_ = false;
    if (!pending_.empty()) pending_.pop_front();
    if (!ok && !failure_) failure_ = grpc::Status(grpc::StatusCode::UNAVAILABLE, "write failed");
    if (failure_) return FinishLocked(lock, *failure_);
    if (!pending_.empty()) return WriteNextLocked(lock);
    MaybeFinishLocked(lock);
  }

  void Detach() {
    std::lock_guard lock(mutex_);
    reactor_ = nullptr;
  }

 private:
  void WriteNextLocked(std::unique_lock<std::mutex>& lock) {
    if (writing_ || pending_.empty() || finished_ || !reactor_) return;
    writing_ = true;
    current_ = pending_.front();
    Reactor* reactor = reactor_;
    lock.unlock();  // StartWrite may complete inline; OnWriteDone takes the lock again
    reactor->StartWrite(&current_);
    lock.lock();
  }

  void MaybeFinishLocked(std::unique_lock<std::mutex>& lock) {
    if (client_done_ && outstanding_ == 0 && pending_.empty() && !writing_)
      FinishLocked(lock, grpc::Status::OK);
  }

  void FinishLocked(std::unique_lock<std::mutex>& lock, const grpc::Status& status) {
    if (finished_ || !reactor_) return;
    finished_ = true;
    Reactor* reactor = reactor_;
    lock.unlock();
    reactor->Finish(status);
    lock.lock();
  }

  mutable std::mutex mutex_;  // guards everything below
  Reactor* reactor_;          // null after OnDone
  std::deque<v1::IngestResponse> pending_;
  v1::IngestResponse current_;  // the message being written; stable until OnWriteDone
  bool writing_ = false;
  bool finished_ = false;
  bool client_done_ = false;
  int outstanding_ = 0;  // items queued on the worker, not yet answered
  std::optional<grpc::Status> failure_;
};

// Lets the delay queue start a held-back read, unless the reactor is gone by then.
struct ReadGate {
  std::recursive_mutex mutex;  // guards reactor; recursive: a read may complete inline
  Reactor* reactor = nullptr;
  v1::IngestRequest* request = nullptr;
};

class IngestReactor final : public Reactor {
 public:
  // `auth` is the stream's authentication, decided once when it starts; the stream is
  // cancelled later with UNAUTHENTICATED if its token is revoked or expires.
  IngestReactor(ServiceContext context, AuthResult auth)
      : context_(context),
        link_(std::make_shared<StreamLink>(this)),
        principal_(std::move(auth.principal)),
        gate_(std::make_shared<ReadGate>()) {
    gate_->reactor = this;
    gate_->request = &request_;
    if (!auth.status.ok()) {
      link_->Fail(auth.status.code, auth.status.message);
      return;
    }
    watch_ = context_.auth->Watch(principal_, [link = link_] {
      link->Fail(grpc::StatusCode::UNAUTHENTICATED,
                 "the stream's token was revoked or has expired");
    });
    StartRead(&request_);
  }

  void OnReadDone(bool ok) override {
    if (!ok) return link_->ClientDone();
    if (!Handle()) return;
    // Frames per token (docs/security.md): over the rate, the next read waits, and the agent's
    // unacknowledged frames stay in its spool: backpressure, not an error.
    const std::chrono::nanoseconds wait =
        request_.has_frame() && context_.frame_limiter
            ? context_.frame_limiter->Take(principal_.token_id, /*reserve=*/true,
                                           std::chrono::steady_clock::now())
            : std::chrono::nanoseconds(0);
    if (wait.count() <= 0 || !context_.delays) return StartRead(&request_);
    context_.delays->After(wait, [gate = gate_] {
      std::lock_guard lock(gate->mutex);
      if (gate->reactor) gate->reactor->StartRead(gate->request);
    });
  }
  void OnWriteDone(bool ok) override { link_->WriteDone(ok); }
  void OnCancel() override {
    // A dead peer (keepalive), a cancelling client or shutdown: the fault tests look for this.
    std::fprintf(stderr, "sightline-server: ingest stream of session '%s' cancelled\n",
                 session_ ? session_->name().c_str() : "");
    link_->Fail(grpc::StatusCode::CANCELLED, "cancelled");
  }
  void OnDone() override {
    if (watch_) context_.auth->Unwatch(watch_);
    {
      std::lock_guard lock(gate_->mutex);
      gate_->reactor = nullptr;
    }
    link_->Detach();
    delete this;
  }

 private:
  // Handles request_; false when the stream has failed and must not read on.
  bool Handle() {
    switch (request_.kind_case()) {
      case v1::IngestRequest::kHello:
        return HandleHello(request_.hello());
      case v1::IngestRequest::kFrame:
        return HandleFrame(request_.frame());
      case v1::IngestRequest::kGap:
        return HandleGap(request_.gap());
      default:
        return Fail(grpc::StatusCode::INVALID_ARGUMENT,
                    "empty message: send a hello, frame or gap");
    }
  }

  bool Fail(grpc::StatusCode code, const std::string& message) {
    link_->Fail(code, message);
    return false;
  }
  bool Fail(const RequestCheck& check) {
    return Fail(static_cast<grpc::StatusCode>(check.code), check.message);
  }

  bool HandleHello(const v1::Hello& hello) {
    if (session_) return Fail(grpc::StatusCode::FAILED_PRECONDITION, "hello sent twice");
    if (const RequestCheck check = CheckHello(hello); !check.ok()) return Fail(check);
    session_ = context_.registry->Find(hello.session());
    const std::optional<SessionOwnership> ownership = OwnershipOf(session_.get());
    if (const AuthStatus a = Authorize(principal_, Action::kIngest, hello.session(),
                                       ownership ? &*ownership : nullptr);
        !a.ok()) {
      session_.reset();
      return Fail(static_cast<grpc::StatusCode>(a.code), a.message);
    }
    if (!session_)
      return Fail(grpc::StatusCode::NOT_FOUND, "no session named '" + hello.session() + "'");
    if (!session_->open())
      return Fail(grpc::StatusCode::FAILED_PRECONDITION,
                  "session '" + hello.session() + "' is closed");
    epoch_ = hello.boot_epoch();
    v1::IngestResponse response;
    response.mutable_resume()->set_boot_epoch(epoch_);
    response.mutable_resume()->set_committed_through(session_->CommittedThrough(epoch_));
    link_->Send(response);
    return true;
  }

  bool Queue(IngestItem item) {
    if (!session_->open())
      return Fail(grpc::StatusCode::FAILED_PRECONDITION,
                  "session '" + session_->name() + "' was closed");
    item.epoch = epoch_;
    item.link = link_;
    link_->ItemQueued();
    if (!session_->Enqueue(std::move(item)))
      return Fail(grpc::StatusCode::RESOURCE_EXHAUSTED,
                  "session '" + session_->name() +
                      "' has a full queue: keep fewer unacknowledged frames in flight");
    return true;
  }

  bool HandleFrame(const v1::Frame& frame) {
    if (!session_) return Fail(grpc::StatusCode::FAILED_PRECONDITION, "send a hello first");
    if (const RequestCheck check = CheckFrame(frame); !check.ok()) return Fail(check);
    return Queue(FrameItem(frame, epoch_, session_->camera()));
  }

  bool HandleGap(const v1::Gap& gap) {
    if (!session_) return Fail(grpc::StatusCode::FAILED_PRECONDITION, "send a hello first");
    if (const RequestCheck check = CheckGap(gap); !check.ok()) return Fail(check);
    IngestItem item;
    item.kind = IngestItem::Kind::kGap;
    item.gap_from = gap.from_seq();
    item.gap_to = gap.to_seq();
    return Queue(std::move(item));
  }

  ServiceContext context_;
  std::shared_ptr<StreamLink> link_;
  v1::IngestRequest request_;
  std::shared_ptr<Session> session_;
  uint64_t epoch_ = 0;
  const Principal principal_;
  std::shared_ptr<ReadGate> gate_;
  uint64_t watch_ = 0;  // the Authenticator's watch on principal_'s token
};

}  // namespace

grpc::ServerBidiReactor<v1::IngestRequest, v1::IngestResponse>* IngestService::Stream(
    grpc::CallbackServerContext* context) {
  return new IngestReactor(context_,
                           AuthenticateCall(*context_.auth, *context, context_.call_limiter));
}

}  // namespace sightline::server
