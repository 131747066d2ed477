#pragma once
// The agent's uplink: creates (or reopens) the session, then streams the spool to the server's
// Ingest.Stream and deletes what the server acknowledges (proto/sightline/v1/ingest.proto):
//   Hello{session, boot_epoch, first_unacked_seq} -> Resume{committed_through}
//   frames and gaps in seq order, at most max_in_flight unacknowledged on the wire
//   Ack{committed_through} (cumulative) | Rejected{seq} (consumed: dropped from the spool)
// A broken stream or an unreachable server means: back off (100 ms doubling-ish to 2 s, with
// jitter) and resume from the server's committed_through; the spool keeps every frame meanwhile.
// Threads: Start() spawns the uplink thread, which writes; each stream has a reader thread that
// the uplink thread joins before the stream ends. Stop() cancels and joins.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "proto/wire/channel_security.hpp"
#include "robot_agent/ack_ledger.hpp"
#include "robot_agent/spool.hpp"
#include "sightline/v1/ingest.grpc.pb.h"
#include "sightline/v1/sessions.grpc.pb.h"

namespace sightline::agent {

enum class LinkState { kConnecting, kUp, kDown };
const char* LinkStateName(LinkState state);  // "connecting" | "up" | "down"

struct UplinkConfig {
  std::string server;              // HOST:PORT
  std::string session;             // session name
  wire::ChannelSecurity security;  // TLS, client certificate, token (docs/security.md)
  v1::SensorDescription sensor;
  v1::TrackerParameters tracker;
  v1::FrameRetention retention = v1::FRAME_RETENTION_UNSPECIFIED;
  int max_in_flight = 8;  // the server queues <= 8 frames per session
  int initial_backoff_ms = 100;
  int max_backoff_ms = 2000;
  int create_timeout_ms = 5000;     // deadline of Sessions.Create
  AckLedger* ack_ledger = nullptr;  // --ack-ledger; may be null
  // Test only (SIGHTLINE_TEST_DUPLICATE_EVERY, docs/reliability-tests.md): every frame whose seq
  // is a multiple of this is written twice in a row, to prove the server's dedupe. 0 = off.
  int test_duplicate_every = 0;
  std::function<void(const std::string&)> log;  // one line per event; may be empty
};

struct UplinkStats {
  LinkState link = LinkState::kConnecting;
  uint64_t sent = 0;               // frames written to a stream (re-sends included)
  uint64_t gaps_sent = 0;          // Gap messages written
  uint64_t committed_through = 0;  // the server's latest cumulative ack
  uint64_t rejected = 0;           // frames the server refused (dropped from the spool)
  uint64_t streams = 0;            // streams opened
  std::string session_id;          // from Sessions.Create
};

class Uplink {
 public:
  // `spool` must outlive the uplink.
  Uplink(UplinkConfig config, Spool* spool);
  ~Uplink();
  Uplink(const Uplink&) = delete;
  Uplink& operator=(const Uplink&) = delete;

  void Start();
  // No more frames will be appended: the uplink finishes once the spool is all acked.
  void SourceDone();
  // Cancels the current call and joins the thread. Idempotent.
  void Stop();

  // The uplink thread has ended: everything acked after SourceDone(), or a fatal error.
  bool Finished() const { return finished_.load(); }
  // Why the uplink gave up (the server refused the session or stream for good); empty if not.
  std::string FatalError() const;
  UplinkStats Stats() const;

 private:
  enum class StreamEnd { kCompleted, kRetry, kFatal, kStopped, kSessionMissing };

  void Run();
  // Sessions.Create with open_existing; empty error when the session is usable.
  StreamEnd CreateSession(std::string* error);
  StreamEnd RunStream(std::string* error);
  StreamEnd Classify(const grpc::Status& status, const char* what, std::string* error) const;
  void ReadResponses(grpc::ClientReaderWriter<v1::IngestRequest, v1::IngestResponse>* stream);
  // Waits out the backoff (or until Stop); false when stopped.
  bool Backoff(int* backoff_ms);
  void Log(const std::string& message) const;
  void SetLink(LinkState state);

  const UplinkConfig config_;
  Spool* const spool_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::Sessions::Stub> sessions_;
  std::unique_ptr<v1::Ingest::Stub> ingest_;

  std::atomic<bool> stop_{false};
  std::atomic<bool> source_done_{false};
  std::atomic<bool> finished_{false};

  mutable std::mutex mutex_;                    // guards the members below
  std::condition_variable wake_;                // acks, new durable frames, stop, stream end
  grpc::ClientContext* active_call_ = nullptr;  // cancelled by Stop()
  std::deque<uint64_t> in_flight_;              // last seq of each unacked item on the stream
  bool stream_broken_ = false;                  // the reader saw the stream end
  bool reader_done_ = false;
  uint64_t wake_count_ = 0;  // bumped with every notify, against lost wake-ups
  UplinkStats stats_;
  std::string fatal_error_;

  std::thread thread_;  // owned: joined by Stop()
};

}  // namespace sightline::agent
