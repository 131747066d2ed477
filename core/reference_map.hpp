#pragma once
// The reference map of frame-to-model tracking (TrackerConfig::model): the TSDF that tracked
// frames are fused into, the renders of it that new keyframes are replaced by, and the snapshot a
// restart reads instead of the frames before it.
#include <cstddef>
#include <deque>
#include <future>
#include <vector>

#include "core/camera_model.hpp"
#include "core/surface_frame.hpp"
#include "core/tracker_state.hpp"
#include "core/tsdf_volume.hpp"

namespace sightline::core {

class ReferenceMap {
 public:
  // `camera`: the finest tracked level's, which every fused and rendered image has. The newest
  // `kept_renders` renders are kept for Snapshot().
  ReferenceMap(const TsdfConfig& config, const CameraModel& camera, size_t kept_renders);
  ~ReferenceMap();
  ReferenceMap(const ReferenceMap&) = delete;
  ReferenceMap& operator=(const ReferenceMap&) = delete;

  // Fuse() on another thread, one fusion after another in call order, and renders on two
  // threads: the same results.
  void FuseInBackground(bool on) { background_ = on; }

  // An empty map without renders.
  void Reset();
  // Fuses a tracked frame's finest level at T_world_sensor. The pyramid is shared, so it outlives
  // a background fusion; only its range is read (a later MakeScene writes other members).
  void Fuse(std::shared_ptr<const std::vector<SurfaceFrame>> frame,
            const Eigen::Isometry3d& T_world_sensor);
  // The same, now, for an image of the camera's size.
  void Integrate(const std::vector<float>& range_m, const Eigen::Isometry3d& T_world_sensor);
  // The map seen from T_world_sensor, with `frame`'s intensities (so that the noise model gives
  // the same sigma) and its range as the hint of where each ray meets the surface. With
  // `index` >= 0 the render is kept for Snapshot() as keyframe `index`'s.
  RangeImage Render(const SurfaceFrame& frame, const std::vector<float>& intensity,
                    const Eigen::Isometry3d& T_world_sensor, int index = -1);
  // Keeps `keyframe` among the newest renders (Render does for its keyframes).
  void Remember(TrackerMapSnapshot::Keyframe keyframe);
  // The map and the newest renders, as the map holds frames 0 .. frames - 1.
  TrackerMapSnapshot Snapshot(int frames);
  // The map set to a snapshot's (false: refused, the map unchanged; TsdfVolume::SetState).
  bool SetState(const TsdfState& state);
  // The map itself, e.g. for surface extraction (waits for a background fusion).
  const TsdfVolume& Volume();

 private:
  void WaitForFusion();  // before anything reads or replaces the map

  TsdfConfig config_;
  CameraModel camera_;
  size_t kept_renders_;
  std::unique_ptr<TsdfVolume> volume_;
  std::deque<TrackerMapSnapshot::Keyframe> renders_;  // newest last
  bool background_ = false;
  std::future<void> fusion_;  // the background fusion in progress, if any
};

}  // namespace sightline::core
