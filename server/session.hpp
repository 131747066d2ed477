#pragma once
// One live session: its description, its statistics, and the worker thread that owns its
// tracker. Ingest streams hand it validated frames through a bounded queue; the worker registers
// them in order, meshes them, submits the results to the store, and acknowledges each frame on
// its stream only when the store says it is committed.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "core/surface_extraction.hpp"
#include "core/tracking_pipeline.hpp"
#include "server/pose_hub.hpp"
#include "server/store.hpp"
#include "sightline/v1/ingest.pb.h"
#include "sightline/v1/types.pb.h"

namespace sightline::server {

// The stream end of an ingest connection, as the worker sees it. Thread-safe.
class IngestLink {
 public:
  virtual ~IngestLink() = default;
  virtual void Send(const v1::IngestResponse& response) = 0;
  // Ends the stream with an error (idempotent).
  virtual void Fail(int code, const std::string& message) = 0;
  virtual bool failed() const = 0;
};

// What an ingest stream hands the worker.
struct IngestItem {
  enum class Kind { kFrame, kReject, kGap };
  Kind kind = Kind::kFrame;
  uint64_t epoch = 0;
  FrameRecord record;      // kFrame, kReject: as received
  core::RangeImage image;  // kFrame: decoded and validated
  int reject_code = 0;     // kReject
  std::string reject_reason;
  uint64_t gap_from = 0;  // kGap
  uint64_t gap_to = 0;
  std::shared_ptr<IngestLink> link;
};

// A frame as an ingest stream hands it on: decoded and checked against the session's camera, or a
// rejection with the decoder's reason. `frame` has passed CheckFrame.
IngestItem FrameItem(const v1::Frame& frame, uint64_t epoch, const core::CameraModel& camera);

// What every session of a server is allowed (ServerConfig).
struct SessionLimits {
  int max_queued_frames = 8;      // waiting for the worker; beyond, Enqueue() refuses
  int map_snapshot_every = 1000;  // frames between map snapshots (frame-to-model); 0 = none
};

class Session {
 public:
  // `row` and `counts` as stored; the tracker is restored from the stored state when frames
  // exist. `error` is set (and the session unusable) when the stored state cannot be read.
  Session(SessionRow row, const SessionCounts& counts, Store* store, PoseHub* hub,
          const SessionLimits& limits);
  ~Session();  // Stop()s
  // Stops and joins the worker; queued frames are dropped (never acknowledged: agents resend).
  // Commit callbacks already in the store may still run: keep the Session alive until the store
  // has drained.
  void Stop();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  int64_t id() const { return row_.id; }
  const std::string& name() const { return row_.name; }
  bool open() const { return open_.load(); }
  // The session as the API reports it (statistics included).
  v1::Session Describe() const;
  v1::SessionStats Stats() const;
  const SessionRow& row() const { return row_; }
  const core::CameraModel& camera() const { return camera_; }  // immutable

  // Highest seq durably committed in this boot epoch (0: none).
  uint64_t CommittedThrough(uint64_t epoch) const;
  // Queues an item; false when the queue is full (the caller answers RESOURCE_EXHAUSTED).
  bool Enqueue(IngestItem item);
  void Close(int64_t now_unix_ns);

 private:
  void WorkerLoop();
  void Restore();
  void Process(IngestItem& item);
  void ProcessFrame(IngestItem& item);
  void ProcessDuplicate(IngestItem& item, const FrameRecord& stored);
  void OnCommitFailed(const std::shared_ptr<IngestLink>& link, const std::string& error);
  // Stores the tracker's map snapshot (after the frame just submitted), replacing the last.
  void SubmitMapSnapshot();
  // Meshes again the map's changed blocks (core::SurfaceExtractor) and stores the pieces that
  // changed: every kSurfaceInterval while frames come, and once the queue has stayed empty for
  // kSurfaceIdle.
  void RefreshSurface();

  SessionRow row_;  // immutable after construction except where noted
  Store* store_;
  PoseHub* hub_;
  const int max_queued_;
  const int map_snapshot_every_;
  std::atomic<bool> open_;
  std::atomic<int64_t> updated_unix_ns_;  // Close() changes it while Describe() reads it
  std::atomic<bool> needs_restore_{true};

  // Worker-thread state.
  core::CameraModel camera_;
  core::NoiseModel noise_;
  core::PipelineConfig pipeline_config_;
  std::unique_ptr<core::TrackingPipeline> pipeline_;
  std::unique_ptr<core::SurfaceExtractor> surface_;  // of pipeline_'s map; model on only
  int frames_since_surface_ = 0;
  std::chrono::steady_clock::time_point last_surface_;
  std::map<uint64_t, uint64_t> accepted_through_;  // per epoch: highest seq taken into the pipeline
  int64_t next_frame_index_ = 0;
  int64_t reference_frame_index_ = -1;
  bool last_was_keyframe_ = false;
  struct Recent {
    FrameRecord record;
    v1::Pose pose;
  };
  std::deque<Recent> recent_;  // the last frames submitted, for duplicates still uncommitted

  mutable std::mutex
      mutex_;  // guards queue_, stopping_, stats_, committed_, icp_ms_, last_position_
  std::condition_variable wake_;
  std::deque<IngestItem> queue_;
  bool stopping_ = false;
  v1::SessionStats stats_;
  std::map<uint64_t, uint64_t> committed_;
  std::deque<double> icp_ms_;  // recent registration times
  std::optional<Eigen::Vector3d> last_position_;
  std::thread worker_;
};

}  // namespace sightline::server
