#pragma once
// Sightline's SQLite store: one writer thread that owns the write connection and commits in
// groups (acks wait for the commit), and reads on connections of their own with a deadline.
// The schema is server/schema.cpp; docs/storage.md describes it.
#include <Eigen/Geometry>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "server/latency_histogram.hpp"
#include "server/sqlite_db.hpp"
#include "server/surface_chunks.hpp"
#include "server/tenant_quota.hpp"
#include "sightline/v1/types.pb.h"

namespace sightline::server {

struct SessionRow {
  int64_t id = 0;
  std::string uuid;
  std::string name;
  bool open = true;
  int64_t created_unix_ns = 0;
  int64_t updated_unix_ns = 0;
  v1::FrameRetention retention = v1::FRAME_RETENTION_ALL;
  v1::SensorDescription sensor;
  v1::TrackerParameters tracker;  // resolved: every default explicit
  std::string tracker_state;      // serialized core::TrackerMotionState; empty before frame 1
  int64_t reference_frame_index = -1;
  int64_t last_frame_index = -1;
  std::string tenant = "default";  // the owning tenant (docs/security.md)
  std::string owner;               // the creating principal's subject; "" = any of the tenant
};

// What the tables say of a session, read when the server starts.
struct SessionCounts {
  uint64_t frames_registered = 0;
  uint64_t frames_failed = 0;
  uint64_t frames_rejected = 0;
  uint64_t frames_gapped = 0;
  uint64_t keyframes = 0;
  uint64_t frames_lost = 0;        // PoseHealth.lost
  uint64_t frames_reanchored = 0;  // PoseHealth.reanchored
  uint64_t mesh_pieces = 0;
  uint64_t mesh_triangles = 0;
  int64_t first_capture_time_ns = 0;
  int64_t last_capture_time_ns = 0;
  int64_t next_frame_index = 0;
  std::map<uint64_t, uint64_t> committed_through;  // per boot epoch
};

// A frame as received: the wire payloads are stored as they came (compressed).
struct FrameRecord {
  uint64_t epoch = 0;
  uint64_t seq = 0;
  int64_t capture_time_ns = 0;
  uint32_t width = 0;
  uint32_t height = 0;
  uint32_t crc32c = 0;
  int encoding = 0;
  std::string range_data;
  std::string intensity_data;
};

struct MeshPiece {
  std::vector<float> positions;  // xyz per vertex, world, m
  std::vector<float> normals;    // per vertex
  std::vector<uint32_t> triangles;
  Eigen::AlignedBox3f bounds;
};

// One registered frame and everything committed with it, in one transaction.
struct RegisteredFrame {
  int64_t session_id = 0;
  FrameRecord frame;
  int64_t frame_index = 0;
  v1::Pose pose;                                                 // with its information matrix
  Eigen::Matrix4d T_world_sensor = Eigen::Matrix4d::Identity();  // the pose, exactly as tracked
  std::optional<MeshPiece> mesh;
  std::string tracker_state;  // after this frame
  int64_t reference_frame_index = 0;
  std::vector<int64_t> strip_payload_frame_indexes;  // frames retention no longer keeps
};

struct RejectedFrame {
  int64_t session_id = 0;
  FrameRecord frame;  // payloads not stored
  std::string reason;
};

struct GapRecord {
  int64_t session_id = 0;
  uint64_t epoch = 0;
  uint64_t from_seq = 0;
  uint64_t to_seq = 0;
  bool declared_by_agent = true;
};

// A session's map snapshot (core::Tracker::MapSnapshot, encoded): it replaces the one before.
struct MapSnapshotRecord {
  int64_t session_id = 0;
  int64_t frames = 0;  // the frames it covers: 0 .. frames - 1
  std::string data;    // EncodeMapSnapshot
};

struct StoreConfig {
  int max_group = 32;  // items per transaction
  std::chrono::milliseconds checkpoint_interval{1000};
  std::chrono::milliseconds query_budget{2000};  // a read stops with "interrupted" after this
  DbOptions db;  // VFS and synchronous mode: test-only knobs (tests/fault)
};

class Store {
 public:
  static std::unique_ptr<Store> Open(const std::string& path, const StoreConfig& config,
                                     std::string* error);
  // Commits what was submitted, checkpoints (TRUNCATE) and closes.
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  // Called on the writer thread after the item's transaction ended: "" = durably committed.
  using Done = std::function<void(const std::string& error)>;
  // Asynchronous writes, committed in submission order.
  void Submit(RegisteredFrame item, Done done);
  void Submit(RejectedFrame item, Done done);
  void Submit(GapRecord item, Done done);
  void Submit(MapSnapshotRecord item, Done done);
  void Submit(SurfaceRecord item, Done done);
  // Runs `done` once everything submitted before it has been committed (or failed).
  void AfterCommitted(Done done);

  // Synchronous writes through the writer thread. "" on success.
  std::string CreateSession(SessionRow* row);  // sets row->id
  std::string CloseSession(int64_t session_id, int64_t now_unix_ns);
  // Removes the session and every row of it, in one transaction; *bytes_freed as TenantUsage
  // counts them.
  std::string DeleteSession(int64_t session_id, int64_t* bytes_freed);

  // Reads, each on its own connection. "" on success.
  std::string LoadSessions(std::vector<SessionRow>* out) const;
  // What the tenant stores, and its own quota row (none: the server's defaults apply).
  std::string LoadTenantUsage(const std::string& tenant, TenantUsage* usage,
                              std::optional<TenantQuota>* quota) const;
  // The resume columns of one session (tracker_state, reference and last frame index) into *row.
  std::string LoadResumeState(int64_t session_id, SessionRow* row) const;
  std::string LoadCounts(int64_t session_id, SessionCounts* out) const;
  // The session's stored invariants: every epoch and seq in the range ingest accepts (1..2^53-1;
  // a server before that check stored seqs above INT64_MAX as negative numbers), every gap with
  // from_seq <= to_seq, and no two gaps of one epoch overlapping. *problem names the first one
  // broken, or is empty. Returns a storage error, or "".
  std::string CheckInvariants(int64_t session_id, std::string* problem) const;
  // Repairs what CheckInvariants finds in the gaps (RepairGaps: reversed, overflowed, overlapping
  // and covering stored frames) in one transaction, when the session's frame and pose keys are in
  // range; nothing otherwise. *repairs gets one line per epoch whose gaps changed. "" or an error.
  std::string RepairGaps(int64_t session_id, std::vector<std::string>* repairs);
  std::string LoadFrame(int64_t session_id, int64_t frame_index, FrameRecord* out) const;
  // A registered frame with what the tracker gave it: what a restart fuses into the map again.
  struct TrackedRecord {
    FrameRecord frame;
    Eigen::Matrix4d T_world_sensor = Eigen::Matrix4d::Identity();
    bool tracked = false;
    bool keyframe = false;
  };
  // Fails when the frame's payload or its exact pose is not stored (retention, an older schema).
  std::string LoadTrackedFrame(int64_t session_id, int64_t frame_index, TrackedRecord* out) const;
  // The frame indices of the session's keyframes, ascending.
  std::string LoadKeyframeIndexes(int64_t session_id, std::vector<int64_t>* out) const;
  // The session's newest map snapshot; *out empty (frames 0) when it has none.
  std::string LoadMapSnapshot(int64_t session_id, MapSnapshotRecord* out) const;
  // The stored frame with this key, if any (for dedupe of re-sent frames).
  std::string FindFrame(int64_t session_id, uint64_t epoch, uint64_t seq,
                        std::optional<FrameRecord>* out) const;
  std::string LoadPose(int64_t session_id, uint64_t epoch, uint64_t seq,
                       std::optional<v1::Pose>* out) const;
  std::string LoadTrajectory(int64_t session_id, int64_t start_ns, int64_t end_ns,
                             bool with_information, std::vector<v1::Pose>* out) const;
  // The poses at or before t and at or after t (either may be absent).
  std::string LoadPosesAround(int64_t session_id, int64_t t_ns, std::optional<v1::Pose>* before,
                              std::optional<v1::Pose>* after) const;
  std::string LoadMeshes(int64_t session_id, const std::optional<Eigen::AlignedBox3f>& box,
                         std::vector<MeshPiece>* out) const;
  // The session's fused surface pieces whose bounds touch the box (all without one).
  std::string LoadSurface(int64_t session_id, const std::optional<Eigen::AlignedBox3f>& box,
                          std::vector<core::SurfacePiece>* out) const;
  // A recent sample of registration times for the statistics (newest last).
  std::string LoadIcpTimes(int64_t session_id, int limit, std::vector<double>* out) const;

  const std::string& path() const { return path_; }
  // Write transactions committed and their mean latency (for the logs and metrics).
  uint64_t commits() const;
  // How long each group commit took, BEGIN to the return of COMMIT (fsync included).
  LatencySnapshot CommitLatency() const { return commit_latency_.Snapshot(); }
  // Transactions that failed (each item was then retried on its own).
  uint64_t failed_commits() const;

 private:
  struct Job {
    std::function<std::string(Db&)> apply;
    Done done;
  };
  Store(std::string path, StoreConfig config, std::unique_ptr<Db> writer);
  void Enqueue(Job job);
  void WriterLoop();
  std::string RunSync(std::function<std::string(Db&)> apply);
  std::unique_ptr<Db> Reader(std::string* error) const;

  const std::string path_;
  const StoreConfig config_;
  std::unique_ptr<Db> writer_;  // used only on writer_thread_

  mutable std::mutex mutex_;  // guards queue_, stopping_, commits_
  std::condition_variable wake_;
  std::deque<Job> queue_;
  bool stopping_ = false;
  uint64_t commits_ = 0;
  uint64_t failed_commits_ = 0;
  LatencyHistogram commit_latency_;
  std::thread writer_thread_;
};

}  // namespace sightline::server
