#include "server/session.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <future>

#include "proto/wire/convert.hpp"
#include "proto/wire/frame_codec.hpp"
#include "server/map_snapshot_codec.hpp"
#include "server/motion_state_codec.hpp"

namespace sightline::server {
namespace {

constexpr int kAlreadyExists = 6;

// Test only (docs/reliability-tests.md): SIGHTLINE_TEST_NO_DEDUPE=1 treats a re-sent seq as a
// new frame, the negative control that shows the fault tests catch a server without dedupe.
const bool kTestNoDedupe = [] {
  const char* v = std::getenv("SIGHTLINE_TEST_NO_DEDUPE");
  return v && std::string(v) == "1";
}();
constexpr size_t kRecentFrames = 64;
// How often the stored fused surface is refreshed while frames keep coming, and how long the
// queue stays empty before the frames since are refreshed anyway. A refresh meshes the blocks
// those frames changed, about the part of the map in view whatever their number: ~10-15 ms at
// 640x480 (bench/surface_refresh.cpp), so by time rather than by frame count: under 1 ms per
// frame at 30 Hz, and a surface at most this far behind.
constexpr std::chrono::milliseconds kSurfaceInterval{500};
constexpr std::chrono::milliseconds kSurfaceIdle{300};
constexpr size_t kIcpTimesKept = 1000;

bool SameContent(const FrameRecord& a, const FrameRecord& b) {
  return a.crc32c == b.crc32c && a.capture_time_ns == b.capture_time_ns && a.width == b.width &&
         a.height == b.height;
}

MeshPiece ToPiece(const core::TriangleMesh& mesh) {
  MeshPiece piece;
  piece.positions.reserve(mesh.vertices.size() * 3);
  for (const Eigen::Vector3f& v : mesh.vertices) {
    piece.positions.insert(piece.positions.end(), {v.x(), v.y(), v.z()});
    piece.bounds.extend(v);
  }
  if (mesh.HasNormals())
    for (const Eigen::Vector3f& n : mesh.normals)
      piece.normals.insert(piece.normals.end(), {n.x(), n.y(), n.z()});
  for (const Eigen::Vector3i& t : mesh.triangles)
    piece.triangles.insert(
        piece.triangles.end(),
        {static_cast<uint32_t>(t.x()), static_cast<uint32_t>(t.y()), static_cast<uint32_t>(t.z())});
  return piece;
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

v1::IngestResponse AckOf(uint64_t committed_through, const v1::Pose* pose) {
  v1::IngestResponse r;
  r.mutable_ack()->set_committed_through(committed_through);
  if (pose) {
    *r.mutable_ack()->mutable_pose() = *pose;
    r.mutable_ack()->mutable_pose()->clear_information();
  }
  return r;
}

v1::IngestResponse RejectedOf(uint64_t seq, int code, const std::string& message,
                              uint64_t committed_through) {
  v1::IngestResponse r;
  v1::Rejected* x = r.mutable_rejected();
  x->set_seq(seq);
  x->set_code(code);
  x->set_message(message);
  x->set_committed_through(committed_through);
  return r;
}

}  // namespace

IngestItem FrameItem(const v1::Frame& frame, uint64_t epoch, const core::CameraModel& camera) {
  IngestItem item;
  item.record.epoch = epoch;
  item.record.seq = frame.seq();
  item.record.capture_time_ns = frame.capture_time_ns();
  item.record.width = frame.width();
  item.record.height = frame.height();
  item.record.crc32c = frame.crc32c();
  const wire::FrameError error = wire::DecodeFrame(frame, camera, &item.image);
  if (!error.ok()) {
    item.kind = IngestItem::Kind::kReject;
    item.reject_code = error.code;
    item.reject_reason = "frame " + std::to_string(frame.seq()) + ": " + error.message;
    return item;
  }
  item.kind = IngestItem::Kind::kFrame;
  item.record.encoding = frame.encoding();
  item.record.range_data = frame.range();
  item.record.intensity_data = frame.intensity();
  return item;
}

Session::Session(SessionRow row, const SessionCounts& counts, Store* store, PoseHub* hub,
                 const SessionLimits& limits)
    : row_(std::move(row)),
      store_(store),
      hub_(hub),
      max_queued_(limits.max_queued_frames),
      map_snapshot_every_(limits.map_snapshot_every),
      open_(row_.open),
      updated_unix_ns_(row_.updated_unix_ns) {
  // The row was validated when the session was created; a stored row that no longer converts
  // is reported by Restore() on the first frame.
  wire::FromProto(row_.sensor.camera(), &camera_);
  wire::FromProto(row_.sensor.noise(), &noise_);
  wire::FromProto(row_.tracker, camera_, &pipeline_config_);
  stats_.set_frames_registered(counts.frames_registered);
  stats_.set_frames_failed(counts.frames_failed);
  stats_.set_frames_received(counts.frames_registered + counts.frames_failed);
  stats_.set_frames_rejected(counts.frames_rejected);
  stats_.set_frames_gapped(counts.frames_gapped);
  stats_.set_keyframes(counts.keyframes);
  stats_.set_frames_lost(counts.frames_lost);
  stats_.set_frames_reanchored(counts.frames_reanchored);
  stats_.set_mesh_pieces(counts.mesh_pieces);
  stats_.set_mesh_triangles(counts.mesh_triangles);
  stats_.set_first_capture_time_ns(counts.first_capture_time_ns);
  stats_.set_last_capture_time_ns(counts.last_capture_time_ns);
  committed_ = counts.committed_through;
  next_frame_index_ = counts.next_frame_index;
  std::vector<double> icp_times;
  if (store_->LoadIcpTimes(row_.id, static_cast<int>(kIcpTimesKept), &icp_times).empty())
    icp_ms_.assign(icp_times.begin(), icp_times.end());
  std::vector<v1::Pose> poses;
  if (store_->LoadTrajectory(row_.id, 0, INT64_MAX, false, &poses).empty()) {
    double path = 0;
    for (size_t i = 1; i < poses.size(); ++i)
      path += (Eigen::Vector3d(poses[i].tx(), poses[i].ty(), poses[i].tz()) -
               Eigen::Vector3d(poses[i - 1].tx(), poses[i - 1].ty(), poses[i - 1].tz()))
                  .norm();
    stats_.set_path_length_m(path);
    if (!poses.empty())
      last_position_ = Eigen::Vector3d(poses.back().tx(), poses.back().ty(), poses.back().tz());
  }
  worker_ = std::thread([this] { WorkerLoop(); });
}

Session::~Session() { Stop(); }

void Session::Stop() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  if (worker_.joinable()) worker_.join();
}

uint64_t Session::CommittedThrough(uint64_t epoch) const {
  std::lock_guard lock(mutex_);
  auto it = committed_.find(epoch);
  return it == committed_.end() ? 0 : it->second;
}

bool Session::Enqueue(IngestItem item) {
  {
    std::lock_guard lock(mutex_);
    if (static_cast<int>(queue_.size()) >= max_queued_) {
      stats_.set_frames_refused_busy(stats_.frames_refused_busy() + 1);
      return false;
    }
    queue_.push_back(std::move(item));
  }
  wake_.notify_one();
  return true;
}

void Session::Close(int64_t now_unix_ns) {
  open_ = false;
  updated_unix_ns_ = now_unix_ns;
  hub_->CloseSession(row_.id);
}

v1::SessionStats Session::Stats() const {
  std::lock_guard lock(mutex_);
  v1::SessionStats s = stats_;
  s.set_queue_depth(static_cast<uint32_t>(queue_.size()));
  const std::vector<double> times(icp_ms_.begin(), icp_ms_.end());
  s.set_icp_ms_median(Percentile(times, 0.5));
  s.set_icp_ms_p95(Percentile(times, 0.95));
  return s;
}

v1::Session Session::Describe() const {
  v1::Session s;
  s.set_id(row_.uuid);
  s.set_name(row_.name);
  s.set_state(open_ ? v1::SESSION_STATE_OPEN : v1::SESSION_STATE_CLOSED);
  *s.mutable_sensor() = row_.sensor;
  *s.mutable_tracker() = row_.tracker;
  s.set_retention(row_.retention);
  s.set_created_unix_ns(row_.created_unix_ns);
  s.set_updated_unix_ns(updated_unix_ns_);
  s.set_tenant(row_.tenant);
  *s.mutable_stats() = Stats();
  return s;
}

void Session::WorkerLoop() {
  for (;;) {
    IngestItem item;
    {
      std::unique_lock lock(mutex_);
      const auto ready = [&] { return stopping_ || !queue_.empty(); };
      // Frames whose surface is not stored yet: refreshed once no frame came for a while (a
      // robot that stopped, a closed stream), never after every frame of a live stream.
      if (frames_since_surface_ > 0 && !wake_.wait_for(lock, kSurfaceIdle, ready)) {
        lock.unlock();
        try {
          RefreshSurface();
        } catch (const std::exception& e) {
          std::fprintf(stderr, "sightline-server: session '%s': fused surface not refreshed: %s\n",
                       row_.name.c_str(), e.what());
          frames_since_surface_ = 0;
        }
        continue;
      }
      wake_.wait(lock, ready);
      if (stopping_) return;
      item = std::move(queue_.front());
      queue_.pop_front();
    }
    if (item.link && item.link->failed()) continue;  // its stream ended; the agent resends
    try {
      if (needs_restore_.exchange(false)) {
        Restore();
        // The failed commit that asked for the restore may be an earlier frame of this item's
        // own stream, reported after the check above: taking the item now would make the frames
        // between a server-declared gap, acknowledged with it (found by the disk-full fault test).
        if (item.link && item.link->failed()) continue;
      }
      Process(item);
      if (frames_since_surface_ > 0 &&
          std::chrono::steady_clock::now() - last_surface_ >= kSurfaceInterval)
        RefreshSurface();
    } catch (const std::exception& e) {
      // One session's fault stays in it (out of memory in its map, say): its stream ends, and
      // the next frame finds the tracker rebuilt from what is committed.
      std::fprintf(stderr, "sightline-server: session '%s': registration failed: %s\n",
                   row_.name.c_str(), e.what());
      if (item.link)
        item.link->Fail(13, "session '" + row_.name + "': registration failed (" + e.what() +
                                "); resend from the committed position");
      needs_restore_ = true;
    }
  }
}

void Session::Restore() {
  // From what is committed: after a restart, or after a failed commit left the tracker ahead.
  // First let the store finish what this worker submitted (commit or fail): frames of a newer
  // stream may be queued behind the failed one, and the position read below must include them.
  std::promise<void> drained;
  store_->AfterCommitted([&drained](const std::string&) { drained.set_value(); });
  drained.get_future().wait();
  needs_restore_ = false;  // failures reported while draining are covered by this restore
  pipeline_ = std::make_unique<core::TrackingPipeline>(camera_, noise_, pipeline_config_);
  // A fresh extractor meshes the restored map whole at its first refresh; pieces of blocks the
  // map dropped before the restart stay stored.
  core::FusedSurfaceConfig surface_config;
  surface_config.keep_dropped_blocks = true;
  surface_ = pipeline_config_.tracker.model ? std::make_unique<core::SurfaceExtractor>(
                                                  pipeline_config_.tracker.tsdf, surface_config)
                                            : nullptr;
  if (surface_) {
    // Seeded with what is stored, so that a restore rewrites only the pieces that differ (a
    // whole surface per restore would be megabytes, e.g. on every retry against a full disk).
    std::vector<core::SurfacePiece> stored;
    if (store_->LoadSurface(row_.id, std::nullopt, &stored).empty())
      surface_->Seed(std::move(stored));
  }
  frames_since_surface_ = 0;
  core::Tracker* tracker = &pipeline_->tracker();
  SessionCounts counts;
  if (store_->LoadResumeState(row_.id, &row_).empty() &&
      store_->LoadCounts(row_.id, &counts).empty()) {
    next_frame_index_ = counts.next_frame_index;
    std::lock_guard lock(mutex_);
    committed_ = counts.committed_through;
  }
  {
    std::lock_guard lock(mutex_);
    accepted_through_ = committed_;
  }
  recent_.clear();
  reference_frame_index_ = row_.reference_frame_index;
  core::TrackerMotionState state;
  if (row_.tracker_state.empty()) return;  // nothing registered yet
  if (!LoadMotionState(row_.tracker_state, &state)) {
    // Damaged (or written by a server this one does not know): continue at the last committed
    // pose, as after unreadable frames below, so the trajectory stays continuous.
    Store::TrackedRecord record;
    const std::string error = store_->LoadTrackedFrame(row_.id, row_.last_frame_index, &record);
    std::fprintf(stderr,
                 "sightline-server: session '%s': its stored tracker state (%zu bytes) is not one "
                 "this server reads; registration restarts at %s\n",
                 row_.name.c_str(), row_.tracker_state.size(),
                 error.empty() ? "the last pose" : ("the origin (" + error + ")").c_str());
    if (!error.empty()) return;
    state = core::TrackerMotionState{};
    state.frames = static_cast<int>(next_frame_index_);
    state.T_world_last.matrix() = record.T_world_sensor;
    tracker->Restore(state, core::RangeImage(camera_.width, camera_.height),
                     core::RangeImage(camera_.width, camera_.height));
    return;
  }
  state.reference_index = static_cast<int>(row_.reference_frame_index);  // its own column
  FrameRecord last, reference;
  core::RangeImage last_image, reference_image;
  const auto decode_record = [&](const FrameRecord* record, core::RangeImage* image) {
    v1::Frame frame;
    frame.set_seq(record->seq);
    frame.set_capture_time_ns(record->capture_time_ns);
    frame.set_width(record->width);
    frame.set_height(record->height);
    frame.set_encoding(static_cast<v1::FrameEncoding>(record->encoding));
    frame.set_range(record->range_data);
    frame.set_intensity(record->intensity_data);
    frame.set_crc32c(record->crc32c);
    return wire::DecodeFrame(frame, camera_, image).ok();
  };
  const auto decode = [&](int64_t index, FrameRecord* record, core::RangeImage* image) {
    return store_->LoadFrame(row_.id, index, record).empty() && decode_record(record, image);
  };
  const bool frames_ok = decode(row_.last_frame_index, &last, &last_image) &&
                         (!state.has_reference || state.reference_is_last ||
                          decode(row_.reference_frame_index, &reference, &reference_image));
  if (!frames_ok) {
    // Without its frames the tracker cannot continue the alignment; it starts over at the last
    // committed pose instead of at the origin, so the trajectory stays continuous (said loudly).
    std::fprintf(stderr,
                 "sightline-server: session '%s': the frames to resume its tracker are not "
                 "readable; registration restarts at the last pose\n",
                 row_.name.c_str());
    state.has_reference = false;
    state.reference_is_last = false;
    state.T_last_motion = Eigen::Isometry3d::Identity();
    last_image = core::RangeImage(camera_.width, camera_.height);  // all invalid
  }
  // The history lets the tracker fuse its map again and rebuild its recent keyframes, so it
  // continues exactly (with `model` or recovery on, and every frame stored: retention all).
  core::TrackerHistory history;
  std::vector<int64_t> keyframes;
  if (frames_ok && store_->LoadKeyframeIndexes(row_.id, &keyframes).empty())
    for (const int64_t index : keyframes) history.keyframes.push_back(static_cast<int>(index));
  std::string history_error;
  history.load = [&](int index, core::RangeImage* image, core::TrackedFrame* outcome) {
    Store::TrackedRecord record;
    history_error = store_->LoadTrackedFrame(row_.id, index, &record);
    if (history_error.empty() && !decode_record(&record.frame, image))
      history_error = "frame " + std::to_string(index) + " does not decode";
    if (!history_error.empty()) return false;
    outcome->T_world_sensor.matrix() = record.T_world_sensor;
    outcome->tracked = record.tracked;
    outcome->keyframe = record.keyframe;
    return true;
  };
  history.load_frame = [&](int index, core::RangeImage* image) {
    FrameRecord record;
    if (decode(index, &record, image)) return true;
    history_error = "frame " + std::to_string(index) + " is not readable";
    return false;
  };
  // The newest map snapshot, if any: the replay then starts there (Tracker::Restore checks that
  // it fits; a damaged one is said and passed over, every frame fused again).
  MapSnapshotRecord stored_snapshot;
  core::TrackerMapSnapshot snapshot;
  if (pipeline_config_.tracker.model && frames_ok) {
    std::string snapshot_error = store_->LoadMapSnapshot(row_.id, &stored_snapshot);
    if (snapshot_error.empty() && stored_snapshot.frames > 0) {
      snapshot_error = DecodeMapSnapshot(stored_snapshot.data, &snapshot);
      if (snapshot_error.empty() && snapshot.frames != stored_snapshot.frames)
        snapshot_error = "it covers " + std::to_string(snapshot.frames) + " frames, its row says " +
                         std::to_string(stored_snapshot.frames);
      if (snapshot_error.empty()) history.snapshot = &snapshot;
    }
    if (!snapshot_error.empty())
      std::fprintf(stderr,
                   "sightline-server: session '%s': its map snapshot is not usable (%s); every "
                   "frame is fused again\n",
                   row_.name.c_str(), snapshot_error.c_str());
  }
  const bool needs_history = pipeline_config_.tracker.model || pipeline_config_.tracker.recovery;
  const auto t0 = std::chrono::steady_clock::now();
  const bool exact =
      tracker->Restore(state, reference_image, last_image, frames_ok ? &history : nullptr);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (needs_history && frames_ok && exact && state.rebuilt_at > 0) {
    std::fprintf(stderr,
                 "sightline-server: session '%s': tracker restored from frames %d-%d in %.1f s "
                 "(%s from frame %d on, where an earlier restart rebuilt it from two frames)\n",
                 row_.name.c_str(), state.rebuilt_at, state.frames - 1, seconds,
                 pipeline_config_.tracker.model ? "map fused again" : "keyframes rebuilt",
                 state.rebuilt_at);
  } else if (needs_history && frames_ok && exact && tracker->restored_from_snapshot() > 0) {
    std::fprintf(stderr,
                 "sightline-server: session '%s': tracker restored from its map snapshot of "
                 "frames 0-%d and the %d frames since in %.1f s\n",
                 row_.name.c_str(), tracker->restored_from_snapshot() - 1,
                 state.frames - tracker->restored_from_snapshot(), seconds);
  } else if (needs_history && frames_ok && exact) {
    std::fprintf(stderr,
                 "sightline-server: session '%s': tracker restored from %d frames in %.1f s%s\n",
                 row_.name.c_str(), state.frames, seconds,
                 pipeline_config_.tracker.model ? " (map fused again)" : "");
  } else if (needs_history && frames_ok) {
    std::fprintf(
        stderr,
        "sightline-server: session '%s': tracker restored without its full history "
        "(%s); %s\n",
        row_.name.c_str(),
        history_error.empty() ? "it does not lead to the stored state" : history_error.c_str(),
        pipeline_config_.tracker.model
            ? "the map restarts from the reference and the newest frame, so the poses "
              "continue close to, not exactly as, an uninterrupted run's"
            : "recovery restarts from the current keyframe alone");
  }
}

void Session::Process(IngestItem& item) {
  uint64_t& accepted = accepted_through_[item.epoch];
  if (item.kind == IngestItem::Kind::kGap) {
    const uint64_t from = std::max(item.gap_from, accepted + 1);
    if (item.gap_to < from) {  // already covered: just confirm
      item.link->Send(AckOf(CommittedThrough(item.epoch), nullptr));
      return;
    }
    accepted = item.gap_to;
    auto link = item.link;
    const uint64_t epoch = item.epoch, to = item.gap_to, count = item.gap_to - from + 1;
    store_->Submit(GapRecord{row_.id, epoch, from, to, /*declared_by_agent=*/true},
                   [this, link, epoch, to, count](const std::string& error) {
                     if (!error.empty()) return OnCommitFailed(link, error);
                     {
                       std::lock_guard lock(mutex_);
                       committed_[epoch] = std::max(committed_[epoch], to);
                       stats_.set_frames_gapped(stats_.frames_gapped() + count);
                     }
                     link->Send(AckOf(to, nullptr));
                   });
    return;
  }

  const uint64_t seq = item.record.seq;
  if (seq <= accepted && !kTestNoDedupe) {
    for (const Recent& r : recent_)
      if (r.record.epoch == item.epoch && r.record.seq == seq)
        return ProcessDuplicate(item, r.record);
    std::optional<FrameRecord> stored;
    const std::string error = store_->FindFrame(row_.id, item.epoch, seq, &stored);
    if (!error.empty()) return item.link->Fail(13, "storage: " + error);
    if (!stored) {
      item.link->Send(RejectedOf(seq, kAlreadyExists,
                                 "seq " + std::to_string(seq) + " was declared lost in a gap",
                                 CommittedThrough(item.epoch)));
      return;
    }
    return ProcessDuplicate(item, *stored);
  }
  if (seq > accepted + 1) {
    // A hole the agent did not declare: record it, so the sequence has no silent gaps.
    const uint64_t from = accepted + 1, to = seq - 1, epoch = item.epoch;
    auto link = item.link;
    store_->Submit(GapRecord{row_.id, epoch, from, to, /*declared_by_agent=*/false},
                   [this, link, epoch, from, to](const std::string& error) {
                     if (!error.empty()) return OnCommitFailed(link, error);
                     std::lock_guard lock(mutex_);
                     committed_[epoch] = std::max(committed_[epoch], to);
                     stats_.set_frames_gapped(stats_.frames_gapped() + (to - from + 1));
                   });
  }
  accepted = seq;

  if (item.kind == IngestItem::Kind::kReject) {
    auto link = item.link;
    const uint64_t epoch = item.epoch;
    const int code = item.reject_code;
    const std::string reason = item.reject_reason;
    recent_.push_back({item.record, {}});
    if (recent_.size() > kRecentFrames) recent_.pop_front();
    store_->Submit(RejectedFrame{row_.id, item.record, reason},
                   [this, link, epoch, seq, code, reason](const std::string& error) {
                     if (!error.empty()) return OnCommitFailed(link, error);
                     {
                       std::lock_guard lock(mutex_);
                       committed_[epoch] = std::max(committed_[epoch], seq);
                       stats_.set_frames_rejected(stats_.frames_rejected() + 1);
                     }
                     link->Send(RejectedOf(seq, code, reason, seq));
                   });
    return;
  }
  ProcessFrame(item);
}

void Session::ProcessDuplicate(IngestItem& item, const FrameRecord& stored) {
  const uint64_t seq = item.record.seq, epoch = item.epoch;
  if (!SameContent(stored, item.record)) {
    item.link->Send(
        RejectedOf(seq, kAlreadyExists,
                   "seq " + std::to_string(seq) + " was already received with other content",
                   CommittedThrough(epoch)));
    return;
  }
  {
    std::lock_guard lock(mutex_);
    stats_.set_duplicates(stats_.duplicates() + 1);
  }
  // Acknowledge only once the first copy is committed (it may still be in the store's queue).
  auto link = item.link;
  store_->AfterCommitted([this, link, epoch, seq](const std::string& error) {
    if (!error.empty()) return OnCommitFailed(link, error);
    std::optional<v1::Pose> pose;
    if (!store_->LoadPose(row_.id, epoch, seq, &pose).empty() || !pose) {
      // A duplicate of a rejected frame: confirm the position without a pose.
      link->Send(AckOf(CommittedThrough(epoch), nullptr));
      return;
    }
    link->Send(AckOf(CommittedThrough(epoch), &*pose));
  });
}

void Session::ProcessFrame(IngestItem& item) {
  const auto t0 = std::chrono::steady_clock::now();
  const core::TrackingPipeline::Step step = pipeline_->Track(item.image);
  const core::TrackedFrame& tracked = step.frame;
  const double icp_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  const int64_t frame_index = next_frame_index_++;
  ++frames_since_surface_;

  RegisteredFrame commit;
  commit.session_id = row_.id;
  commit.frame = std::move(item.record);
  commit.frame_index = frame_index;
  commit.pose = wire::ToPose(tracked, item.epoch, commit.frame.seq, icp_ms, true);
  commit.T_world_sensor = tracked.T_world_sensor.matrix();
  if (step.mesh_due) {
    const core::TriangleMesh mesh = pipeline_->Mesh(item.image, tracked.T_world_sensor);
    if (!mesh.triangles.empty()) commit.mesh = ToPiece(mesh);
  }
  const core::TrackerMotionState state = pipeline_->tracker().MotionState();
  commit.tracker_state = SaveMotionState(state);
  const int64_t previous_reference = reference_frame_index_;
  // The newest keyframe, or the frame before one that fell back to it (frame indices are the
  // tracker's: both count registered frames from 0).
  if (state.reference_index >= 0) reference_frame_index_ = state.reference_index;
  commit.reference_frame_index = reference_frame_index_;
  // Retention: the newest frame and the current reference are always kept (resuming needs them).
  if (row_.retention != v1::FRAME_RETENTION_ALL && frame_index > 0) {
    const bool keep_keyframes = row_.retention == v1::FRAME_RETENTION_KEYFRAMES;
    const int64_t previous_last = frame_index - 1;
    if (previous_last != reference_frame_index_ && !(keep_keyframes && last_was_keyframe_))
      commit.strip_payload_frame_indexes.push_back(previous_last);
    if (previous_reference >= 0 && previous_reference != reference_frame_index_ &&
        previous_reference != previous_last && !keep_keyframes)
      commit.strip_payload_frame_indexes.push_back(previous_reference);
  }
  last_was_keyframe_ = tracked.keyframe;
  FrameRecord identity = commit.frame;  // what dedupe compares; not the payload (MBs at VGA)
  identity.range_data.clear();
  identity.intensity_data.clear();
  recent_.push_back({std::move(identity), commit.pose});
  if (recent_.size() > kRecentFrames) recent_.pop_front();

  auto link = item.link;
  const uint64_t epoch = item.epoch, seq = commit.frame.seq;
  const bool has_mesh = commit.mesh.has_value();
  const uint64_t triangles = has_mesh ? commit.mesh->triangles.size() / 3 : 0;
  v1::Pose pose = commit.pose;
  pose.clear_information();
  store_->Submit(std::move(commit), [this, link, epoch, seq, pose, has_mesh,
                                     triangles](const std::string& error) {
    if (!error.empty()) return OnCommitFailed(link, error);
    {
      std::lock_guard lock(mutex_);
      committed_[epoch] = std::max(committed_[epoch], seq);
      stats_.set_frames_received(stats_.frames_received() + 1);
      if (pose.health().tracked())
        stats_.set_frames_registered(stats_.frames_registered() + 1);
      else
        stats_.set_frames_failed(stats_.frames_failed() + 1);
      if (pose.health().keyframe()) stats_.set_keyframes(stats_.keyframes() + 1);
      if (pose.health().lost()) stats_.set_frames_lost(stats_.frames_lost() + 1);
      if (pose.health().reanchored()) stats_.set_frames_reanchored(stats_.frames_reanchored() + 1);
      if (has_mesh) {
        stats_.set_mesh_pieces(stats_.mesh_pieces() + 1);
        stats_.set_mesh_triangles(stats_.mesh_triangles() + triangles);
      }
      const Eigen::Vector3d position(pose.tx(), pose.ty(), pose.tz());
      if (last_position_)
        stats_.set_path_length_m(stats_.path_length_m() + (position - *last_position_).norm());
      last_position_ = position;
      if (stats_.frames_received() == 1) stats_.set_first_capture_time_ns(pose.capture_time_ns());
      stats_.set_last_capture_time_ns(pose.capture_time_ns());
      icp_ms_.push_back(pose.health().icp_ms());
      if (icp_ms_.size() > kIcpTimesKept) icp_ms_.pop_front();
      *stats_.mutable_last_health() = pose.health();
      stats_.set_icp_iterations_total(stats_.icp_iterations_total() + pose.health().iterations());
    }
    link->Send(AckOf(seq, &pose));
    hub_->Publish(row_.id, pose);
  });
  // After the frame's own commit in the store's queue, so a snapshot never covers a frame that
  // is not stored.
  if (map_snapshot_every_ > 0 && pipeline_config_.tracker.model &&
      (frame_index + 1) % map_snapshot_every_ == 0)
    SubmitMapSnapshot();
}

void Session::RefreshSurface() {
  frames_since_surface_ = 0;
  last_surface_ = std::chrono::steady_clock::now();
  const core::TsdfVolume* map = surface_ ? pipeline_->tracker().Map() : nullptr;
  if (!map) return;
  const core::SurfaceUpdate update = surface_->Update(*map);
  const uint64_t frames = static_cast<uint64_t>(next_frame_index_);
  const auto covered = [this, frames](const std::string& error) {
    if (!error.empty()) return;
    std::lock_guard lock(mutex_);
    stats_.set_surface_frames(std::max<uint64_t>(stats_.surface_frames(), frames));
  };
  if (update.changed.empty() && update.removed.empty()) return store_->AfterCommitted(covered);
  SurfaceRecord record;
  record.session_id = row_.id;
  record.removed = update.removed;
  record.changed.reserve(update.changed.size());
  for (const uint64_t block : update.changed) record.changed.push_back(*surface_->Piece(block));
  const size_t changed = record.changed.size();
  store_->Submit(std::move(record), [this, changed, covered](const std::string& error) {
    // Not fatal: the next refresh after a restart meshes the whole map again.
    if (!error.empty())
      std::fprintf(stderr,
                   "sightline-server: session '%s': %zu fused surface pieces not stored: %s\n",
                   row_.name.c_str(), changed, error.c_str());
    covered(error);
  });
}

void Session::SubmitMapSnapshot() {
  std::optional<core::TrackerMapSnapshot> snapshot = pipeline_->tracker().MapSnapshot();
  if (!snapshot) return;  // no map, or one rebuilt from two frames (Tracker::MapSnapshot)
  MapSnapshotRecord record;
  record.session_id = row_.id;
  record.frames = snapshot->frames;
  record.data = EncodeMapSnapshot(*snapshot);
  const int64_t frames = record.frames;
  const size_t bytes = record.data.size();
  store_->Submit(std::move(record), [this, frames, bytes](const std::string& error) {
    // Not fatal: a restart then starts from an older snapshot, or fuses every frame.
    if (!error.empty())
      std::fprintf(stderr,
                   "sightline-server: session '%s': map snapshot of %lld frames (%zu bytes) not "
                   "stored: %s\n",
                   row_.name.c_str(), static_cast<long long>(frames), bytes, error.c_str());
  });
}

void Session::OnCommitFailed(const std::shared_ptr<IngestLink>& link, const std::string& error) {
  // The tracker ran ahead of what is stored: rebuild it from the database before the next frame,
  // and end the stream so that the agent resends from the committed position.
  // The link fails first: a worker that sees needs_restore_ then also sees the link failed.
  link->Fail(14, "storage failure, retry later: " + error);
  std::fprintf(stderr, "sightline-server: session '%s': commit failed, stream ended: %s\n",
               row_.name.c_str(), error.c_str());
  needs_restore_ = true;
}

}  // namespace sightline::server
