#include "robot_agent/uplink.hpp"

#include <grpcpp/client_context.h>

#include <algorithm>
#include <chrono>
#include <random>
#include <utility>

#include "robot_agent/uplink_channel.hpp"

namespace sightline::agent {
namespace {

using Stream = grpc::ClientReaderWriter<v1::IngestRequest, v1::IngestResponse>;

constexpr auto kPollInterval = std::chrono::milliseconds(200);  // re-check the spool at least
constexpr auto kCloseGrace = std::chrono::seconds(5);  // for the server to end a finished stream
// How long a failed stream waits for its reader to see the server's status.
constexpr auto kReaderEndWait = std::chrono::seconds(1);

std::string StatusText(const grpc::Status& status) {
  return std::to_string(static_cast<int>(status.error_code())) + " " + status.error_message();
}

}  // namespace

const char* LinkStateName(LinkState state) {
  switch (state) {
    case LinkState::kConnecting:
      return "connecting";
    case LinkState::kUp:
      return "up";
    case LinkState::kDown:
      return "down";
  }
  return "?";
}

Uplink::Uplink(UplinkConfig config, Spool* spool) : config_(std::move(config)), spool_(spool) {
  channel_ = MakeUplinkChannel(config_.server, config_.security);
  sessions_ = v1::Sessions::NewStub(channel_);
  ingest_ = v1::Ingest::NewStub(channel_);
  spool_->SetDurableCallback([this] {
    std::lock_guard lock(mutex_);
    ++wake_count_;
    wake_.notify_all();
  });
}

Uplink::~Uplink() {
  Stop();
  spool_->SetDurableCallback(nullptr);
}

void Uplink::Start() {
  thread_ = std::thread([this] { Run(); });
}

void Uplink::SourceDone() {
  source_done_ = true;
  std::lock_guard lock(mutex_);
  ++wake_count_;
  wake_.notify_all();
}

void Uplink::Stop() {
  stop_ = true;
  {
    std::lock_guard lock(mutex_);
    if (active_call_) active_call_->TryCancel();
    wake_.notify_all();
  }
  if (thread_.joinable()) thread_.join();
}

std::string Uplink::FatalError() const {
  std::lock_guard lock(mutex_);
  return fatal_error_;
}

UplinkStats Uplink::Stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

void Uplink::Log(const std::string& message) const {
  if (config_.log) config_.log(message);
}

void Uplink::SetLink(LinkState state) {
  std::lock_guard lock(mutex_);
  stats_.link = state;
}

bool Uplink::Backoff(int* backoff_ms) {
  static thread_local std::mt19937 rng{std::random_device{}()};
  // gRPC's connection backoff: x1.6 per attempt, +-20 % jitter, capped.
  std::uniform_real_distribution<double> jitter(0.8, 1.2);
  const auto wait = std::chrono::milliseconds(static_cast<int>(*backoff_ms * jitter(rng)));
  *backoff_ms = std::min(config_.max_backoff_ms, static_cast<int>(*backoff_ms * 1.6));
  std::unique_lock lock(mutex_);
  wake_.wait_for(lock, wait, [this] { return stop_.load(); });
  return !stop_;
}

void Uplink::Run() {
  int backoff_ms = config_.initial_backoff_ms;
  bool have_session = false;
  std::string error;
  while (!stop_) {
    if (source_done_ && spool_->AllAcked()) break;
    StreamEnd end;
    if (!have_session) {
      end = CreateSession(&error);
      if (end == StreamEnd::kCompleted) {
        have_session = true;
        continue;
      }
    } else {
      end = RunStream(&error);
      if (end == StreamEnd::kCompleted) break;
      // A stream that got as far as Resume proves the link: start the backoff afresh.
      if (end == StreamEnd::kRetry && Stats().link == LinkState::kUp)
        backoff_ms = config_.initial_backoff_ms;
    }
    if (end == StreamEnd::kStopped) break;
    if (end == StreamEnd::kFatal) {
      Log("uplink: giving up: " + error);
      std::lock_guard lock(mutex_);
      fatal_error_ = error;
      break;
    }
    if (end == StreamEnd::kSessionMissing) have_session = false;
    SetLink(LinkState::kDown);
    Log("uplink: " + error + "; retrying");
    if (!Backoff(&backoff_ms)) break;
  }
  SetLink(LinkState::kDown);
  finished_ = true;
}

Uplink::StreamEnd Uplink::Classify(const grpc::Status& status, const char* what,
                                   std::string* error) const {
  *error = std::string(what) + ": " + StatusText(status);
  if (stop_) return StreamEnd::kStopped;
  switch (status.error_code()) {
    case grpc::StatusCode::OK:
      return StreamEnd::kCompleted;
    case grpc::StatusCode::NOT_FOUND:
      return StreamEnd::kSessionMissing;
    case grpc::StatusCode::INVALID_ARGUMENT:
    case grpc::StatusCode::ALREADY_EXISTS:
    case grpc::StatusCode::FAILED_PRECONDITION:
    case grpc::StatusCode::PERMISSION_DENIED:
    case grpc::StatusCode::UNAUTHENTICATED:
    case grpc::StatusCode::UNIMPLEMENTED:
    case grpc::StatusCode::OUT_OF_RANGE:
      return StreamEnd::kFatal;  // retrying would get the same answer; the spool keeps the data
    default:
      return StreamEnd::kRetry;  // UNAVAILABLE, RESOURCE_EXHAUSTED, DEADLINE_EXCEEDED, INTERNAL...
  }
}

Uplink::StreamEnd Uplink::CreateSession(std::string* error) {
  SetLink(LinkState::kConnecting);
  v1::CreateSessionRequest request;
  request.set_name(config_.session);
  *request.mutable_sensor() = config_.sensor;
  *request.mutable_tracker() = config_.tracker;
  request.set_retention(config_.retention);
  request.set_open_existing(true);
  grpc::ClientContext context;
  context.set_wait_for_ready(true);
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::milliseconds(config_.create_timeout_ms));
  {
    std::lock_guard lock(mutex_);
    if (stop_) return StreamEnd::kStopped;
    active_call_ = &context;
  }
  v1::Session session;
  const grpc::Status status = sessions_->Create(&context, request, &session);
  {
    std::lock_guard lock(mutex_);
    active_call_ = nullptr;
    if (status.ok()) stats_.session_id = session.id();
  }
  const StreamEnd end = Classify(status, "Sessions.Create", error);
  if (end == StreamEnd::kSessionMissing) return StreamEnd::kRetry;
  if (end == StreamEnd::kCompleted && session.state() == v1::SESSION_STATE_CLOSED) {
    *error = "session '" + config_.session + "' is closed on the server";
    return StreamEnd::kFatal;
  }
  if (end == StreamEnd::kCompleted)
    Log("uplink: session '" + config_.session + "' (id " + session.id() + ")");
  return end;
}

void Uplink::ReadResponses(Stream* stream) {
  v1::IngestResponse response;
  while (stream->Read(&response)) {
    if (response.has_ack()) {
      const uint64_t through = response.ack().committed_through();
      if (config_.ack_ledger) config_.ack_ledger->Record(through);  // before the spool drops it
      spool_->Ack(through);
      std::lock_guard lock(mutex_);
      stats_.committed_through = std::max(stats_.committed_through, through);
      while (!in_flight_.empty() && in_flight_.front() <= through) in_flight_.pop_front();
      ++wake_count_;
      wake_.notify_all();
    } else if (response.has_rejected()) {
      const v1::Rejected& rejected = response.rejected();
      // The seq is consumed: drop it from the spool, count it, say so once.
      if (config_.ack_ledger) config_.ack_ledger->Record(rejected.committed_through());
      spool_->Ack(rejected.committed_through());
      if (rejected.seq() > rejected.committed_through()) spool_->Forget(rejected.seq());
      Log("uplink: frame " + std::to_string(rejected.seq()) + " rejected by the server (" +
          std::to_string(rejected.code()) + " " + rejected.message() + "); dropped");
      std::lock_guard lock(mutex_);
      ++stats_.rejected;
      stats_.committed_through = std::max(stats_.committed_through, rejected.committed_through());
      std::erase_if(in_flight_, [&](uint64_t seq) {
        return seq <= rejected.committed_through() || seq == rejected.seq();
      });
      ++wake_count_;
      wake_.notify_all();
    } else if (response.has_resume()) {
      Log("uplink: unexpected Resume in the middle of the stream; ignored");
    }
  }
  std::lock_guard lock(mutex_);
  stream_broken_ = true;
  reader_done_ = true;
  ++wake_count_;
  wake_.notify_all();
}

Uplink::StreamEnd Uplink::RunStream(std::string* error) {
  SetLink(LinkState::kConnecting);
  grpc::ClientContext context;
  context.set_wait_for_ready(true);
  {
    std::lock_guard lock(mutex_);
    if (stop_) return StreamEnd::kStopped;
    active_call_ = &context;
    in_flight_.clear();
    stream_broken_ = false;
    reader_done_ = false;
    ++stats_.streams;
  }
  std::unique_ptr<Stream> stream = ingest_->Stream(&context);
  std::thread reader;
  bool completed = false;
  const auto finish = [&]() {
    if (!completed && reader.joinable()) {
      // When the server ended the stream, its status says why (UNAVAILABLE on a storage failure,
      // RESOURCE_EXHAUSTED, ...): let the reader see the end before cancelling, since a cancel
      // would replace that status with CANCELLED. Without a reader the call is over already.
      std::unique_lock lock(mutex_);
      wake_.wait_for(lock, kReaderEndWait, [this] { return reader_done_ || stop_.load(); });
      const bool ended = reader_done_;
      lock.unlock();
      if (!ended) context.TryCancel();
    }
    if (reader.joinable()) reader.join();
    const grpc::Status status = stream->Finish();
    {
      std::lock_guard lock(mutex_);
      active_call_ = nullptr;
    }
    if (stop_) return StreamEnd::kStopped;
    if (completed) return StreamEnd::kCompleted;  // all acked: how the server ended is moot
    StreamEnd end = Classify(status, "Ingest.Stream", error);
    if (end == StreamEnd::kCompleted) {
      *error = "Ingest.Stream ended by the server";
      end = StreamEnd::kRetry;
    }
    return end;
  };

  const uint64_t first_unacked = spool_->FirstUnackedSeq();
  v1::IngestRequest hello;
  hello.mutable_hello()->set_session(config_.session);
  hello.mutable_hello()->set_boot_epoch(spool_->epoch());
  hello.mutable_hello()->set_first_unacked_seq(first_unacked);
  v1::IngestResponse response;
  if (!stream->Write(hello) || !stream->Read(&response)) return finish();
  if (!response.has_resume()) {
    *error = "Ingest.Stream: the server's first message is not Resume";
    context.TryCancel();
    finish();
    return StreamEnd::kRetry;
  }
  const uint64_t committed = response.resume().committed_through();
  uint64_t sent_through = committed;
  if (committed + 1 < first_unacked) {
    // The server lost frames this agent had already seen acked and deleted: say so explicitly.
    Log("uplink: the server has only " + std::to_string(committed) + ", frames before " +
        std::to_string(first_unacked) + " are gone here; sending a gap");
    v1::IngestRequest gap;
    gap.mutable_gap()->set_from_seq(committed + 1);
    gap.mutable_gap()->set_to_seq(first_unacked - 1);
    if (!stream->Write(gap)) return finish();
    sent_through = first_unacked - 1;
    std::lock_guard lock(mutex_);
    in_flight_.push_back(sent_through);
    ++stats_.gaps_sent;
  }
  if (committed >= spool_->Stats().next_seq)
    Log("uplink: the server has committed " + std::to_string(committed) +
        ", beyond what this spool numbered; the numbering may have been lost");
  if (config_.ack_ledger) config_.ack_ledger->Record(committed);
  spool_->Ack(committed);
  {
    std::lock_guard lock(mutex_);
    stats_.committed_through = std::max(stats_.committed_through, committed);
    stats_.link = LinkState::kUp;
  }
  Log("uplink: stream up, server committed through " + std::to_string(committed) + " (epoch " +
      std::to_string(spool_->epoch()) + ")");
  reader = std::thread([this, &stream] { ReadResponses(stream.get()); });

  while (!stop_) {
    uint64_t seen = 0;
    {
      std::unique_lock lock(mutex_);
      if (stream_broken_) break;
      if (source_done_ && spool_->AllAcked()) {
        completed = true;
        break;
      }
      seen = wake_count_;
      if (static_cast<int>(in_flight_.size()) >= config_.max_in_flight) {
        wake_.wait_for(lock, kPollInterval, [&] { return wake_count_ != seen || stop_; });
        continue;
      }
    }
    std::optional<SpoolItem> item = spool_->NextAfter(sent_through);
    if (!item) {
      std::unique_lock lock(mutex_);
      wake_.wait_for(lock, kPollInterval, [&] { return wake_count_ != seen || stop_; });
      continue;
    }
    v1::IngestRequest request;
    if (item->is_gap) {
      request.mutable_gap()->set_from_seq(item->first_seq);
      request.mutable_gap()->set_to_seq(item->last_seq);
    } else {
      *request.mutable_frame() = std::move(item->frame);
    }
    if (!stream->Write(request)) break;
    const bool duplicate = !item->is_gap && config_.test_duplicate_every > 0 &&
                           item->last_seq % config_.test_duplicate_every == 0;
    if (duplicate && !stream->Write(request)) break;
    sent_through = item->last_seq;
    std::lock_guard lock(mutex_);
    if (duplicate) in_flight_.push_back(item->last_seq);
    in_flight_.push_back(item->last_seq);
    if (item->is_gap)
      ++stats_.gaps_sent;
    else
      ++stats_.sent;
  }
  if (completed) {
    // Everything is acked: half-close and let the server end the stream.
    stream->WritesDone();
    std::unique_lock lock(mutex_);
    if (!wake_.wait_for(lock, kCloseGrace, [this] { return reader_done_ || stop_.load(); }))
      context.TryCancel();
  }
  return finish();
}

}  // namespace sightline::agent
