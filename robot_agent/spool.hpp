#pragma once
// The agent's durable spool (docs/agent.md "Spool"): every frame is appended here before it is
// sent, and deleted only after the server's cumulative ack covers it, so neither a dead link nor
// a killed agent loses a frame. One directory per session:
//   state            epoch, next seq, acked-through, pending gaps (rewritten atomically)
//   seg-<seq>.log    append-only segments of spool_record.hpp records, <= segment_max_bytes
//   lock             flock()ed while an agent uses the spool
// Only frames that have been fsync'ed are handed to the uplink, so the server never holds a seq
// that a crash could make the agent reuse. When the size cap is reached the oldest segment is
// dropped and its unacked frames become an explicit gap, sent to the server as Gap{from,to}.
// Thread-safe: the capture thread appends, a flusher syncs, the uplink reads and acks.
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "robot_agent/spool_record.hpp"
#include "sightline/v1/ingest.pb.h"

namespace sightline::agent {

inline constexpr uint64_t kDefaultSpoolMaxBytes = 256ull << 20;
inline constexpr uint64_t kDefaultSegmentMaxBytes = 16ull << 20;

struct SpoolConfig {
  std::string dir;      // created when missing
  std::string session;  // the session the spool belongs to; a mismatch on reopen is an error
  std::string source;   // the frame source its numbering counts (seq k = source frame k - 1)
  uint64_t max_bytes = kDefaultSpoolMaxBytes;            // cap on the segment files' total
  uint64_t segment_max_bytes = kDefaultSegmentMaxBytes;  // clipped to max_bytes / 4
  std::function<void(const std::string&)> log;           // recovery and drop reports; may be empty
};

struct SpoolGap {
  uint64_t from_seq = 0;  // inclusive
  uint64_t to_seq = 0;    // inclusive
};

// What the uplink sends next: a frame, or a run of seqs that will never be sent.
struct SpoolItem {
  bool is_gap = false;
  uint64_t first_seq = 0;
  uint64_t last_seq = 0;  // == first_seq for a frame
  v1::Frame frame;        // with its seq set (frames only)
};

struct SpoolAppendResult {
  uint64_t seq = 0;                 // the seq the frame got (consumed even when it failed)
  std::optional<SpoolGap> dropped;  // unacked frames dropped to stay under the cap
  std::string error;                // the frame could not be stored; its seq became a gap
};

struct SpoolStats {
  uint64_t epoch = 0;
  uint64_t next_seq = 1;         // the seq the next appended frame gets
  uint64_t acked_through = 0;    // the server's committed_through, as far as known
  uint64_t durable_through = 0;  // every seq <= this is fsync'ed (or a persisted gap)
  uint64_t frames = 0;           // unacked frames held on disk
  uint64_t gap_seqs = 0;         // seqs in pending (not yet acked) gaps
  uint64_t bytes = 0;            // segment files' total size
  int segments = 0;
  uint64_t dropped_frames = 0;  // by the cap policy since Open
};

class Spool;
struct SpoolOpenResult {
  std::unique_ptr<Spool> spool;
  std::string error;  // names the directory or file
  bool ok() const { return error.empty(); }
};

class Spool {
 public:
  // Opens or creates the spool in config.dir. Recovery: each segment keeps its longest valid
  // prefix (a torn or corrupt tail is reported through config.log and truncated away); frames
  // lost inside the sequence become gaps; acked frames are skipped. A new spool gets a new epoch
  // (unix time in microseconds) and starts at seq 1; a reopened one continues both.
  static SpoolOpenResult Open(const SpoolConfig& config);
  ~Spool();
  Spool(const Spool&) = delete;
  Spool& operator=(const Spool&) = delete;

  // Gives `frame` the next seq and appends it (not yet fsync'ed: see Sync). Applies the cap
  // policy first: while the new record would not fit under max_bytes, the oldest segment is
  // deleted and its unacked frames become a gap (persisted before the file goes).
  SpoolAppendResult Append(v1::Frame frame);

  // fsyncs everything appended so far; then those frames are offered by NextAfter and the
  // durable callback runs. Empty on success, else the error. Safe to call from any thread.
  std::string Sync();

  // The first item after `seq` that is durable: a frame with seq > `seq`, or a gap trimmed to
  // start after `seq`. nullopt when there is none yet. A frame that no longer reads back intact
  // is reported, turned into a gap and returned as such (garbage is never sent).
  std::optional<SpoolItem> NextAfter(uint64_t seq);

  // The server's cumulative ack: frames and gaps <= committed_through are dropped, and segments
  // with nothing unacked left are deleted (the one taking appends when it is full or at Close).
  void Ack(uint64_t committed_through);
  // Drops one frame the server will never take (rejected without moving committed_through).
  void Forget(uint64_t seq);

  // The oldest seq not yet acked (next_seq when nothing is held): Hello.first_unacked_seq.
  uint64_t FirstUnackedSeq() const;
  // Frames appended in this epoch, including dropped and failed ones (= next_seq - 1): a
  // restarted finite source resumes at this frame index.
  uint64_t FramesAppended() const;
  // true when every appended seq is acked.
  bool AllAcked() const;
  uint64_t epoch() const { return epoch_; }
  SpoolStats Stats() const;

  // Runs after a Sync made new items durable, outside the spool's lock.
  void SetDurableCallback(std::function<void()> callback);

  // Syncs, writes the state file and releases the lock. Idempotent; the destructor calls it.
  std::string Close();

 private:
  struct File;
  struct Segment {
    std::string path;
    uint64_t bytes = 0;                  // file length
    std::deque<SpoolRecordRef> records;  // unacked frames, seq increasing
    std::shared_ptr<File> file;          // read-write descriptor
    bool dirty = false;                  // appended since the last Sync
  };

  explicit Spool(SpoolConfig config);
  std::string Recover();
  std::string WriteStateLocked();
  void AddGapLocked(uint64_t from_seq, uint64_t to_seq);
  void DeleteEmptySegmentsLocked(bool include_active);
  void Log(const std::string& message) const;

  const SpoolConfig config_;
  uint64_t segment_max_bytes_ = kDefaultSegmentMaxBytes;
  uint64_t epoch_ = 0;
  int lock_fd_ = -1;

  mutable std::mutex mutex_;      // guards every member below
  std::deque<Segment> segments_;  // oldest first; the back one takes appends
  bool back_is_active_ = false;   // segments_.back() is open for appending
  std::deque<SpoolGap> gaps_;     // pending gaps, increasing, disjoint
  uint64_t next_seq_ = 1;
  uint64_t acked_through_ = 0;
  uint64_t durable_through_ = 0;
  uint64_t total_bytes_ = 0;
  uint64_t dropped_frames_ = 0;
  bool dir_dirty_ = false;  // a segment was created since the last Sync
  bool closed_ = false;
  std::function<void()> durable_callback_;

  std::mutex sync_mutex_;  // serialises Sync calls (the fsyncs run outside mutex_)
};

}  // namespace sightline::agent
