#pragma once
// What a tracker (core/tracker.hpp) gives for each frame and carries from one frame to the next,
// and what a restore reads instead of the frames before a stop.
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <vector>

#include "core/line_of_sight_icp.hpp"
#include "core/range_image.hpp"
#include "core/tsdf_volume.hpp"

namespace sightline::core {

// The outcome for one frame.
struct TrackedFrame {
  int index = 0;  // 0-based frame number
  int64_t t_capture_ns = 0;
  Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();
  bool tracked = false;     // false: ICP failed (or was unhealthy); the pose is the prediction
  bool keyframe = false;    // became the reference for the frames after it
  bool lost = false;        // recovery on: the normal alignment failed the health check
  bool recovered = false;   // lost, then re-aligned to a recent keyframe (tracked again)
  bool continued = false;   // ran out of iterations with healthy pairs and was aligned again from
                            // where it stopped (TrackerConfig::continue_unconverged)
  bool reanchored = false;  // lost and not recovered: the frame became the reference at the best
                            // estimate of its pose (the most paired alignment, else the
                            // prediction), with the map (model) started anew from it, so that the
                            // next frame tracks again. keyframe is set; tracked is not
  IcpResult icp;            // finest-level result (iterations summed over levels and attempts)
};

// Everything besides the two frames that the tracker carries from one frame to the next: what a
// service stores with each pose so that a restarted tracker continues exactly where it stopped.
struct TrackerMotionState {
  int frames = 0;  // frames seen
  Eigen::Isometry3d T_world_reference = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_world_last = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_last_motion = Eigen::Isometry3d::Identity();
  bool has_reference = false;         // false until a first frame was usable
  bool reference_is_last = false;     // the reference is the newest frame itself
  int64_t last_interval_ns = 0;       // capture interval T_last_motion spans; 0 = unknown (the
                                      // prior then assumes the next interval is the same)
  bool last_tracked = true;           // the newest frame registered (false: its pose is predicted)
  double last_inlier_ratio = 0;       // its share of paired samples (0: not tracked, or unknown)
  double typical_residual_scale = 0;  // the residual scale (IcpResult::residual_scale_sigmas)
                                      // of the frames tracked so far, a running mean; 0 = none
                                      // yet, and the next frame's residual is not judged
  int reference_index = -1;     // the reference's frame index (a keyframe, or the frame before
                                // the one that fell back to it); -1 while there is none
  int64_t last_capture_ns = 0;  // the newest frame's capture time (not stored: Restore takes it
                                // from the newest frame itself)
  // Where a restore without the full history rebuilt the map (model) and recovery's keyframes
  // from the reference and the newest frame: the frame count then (0: never; every frame since
  // the first is in the map), that reference's index, pose and whether it was the newest frame,
  // the newest frame's pose and whether it was tracked (so fused). A later restore replays from
  // there the same way, so it is exact again; it needs only those two frames' images, not their
  // stored poses (which an older database may lack: the reason for the rebuild).
  int rebuilt_at = 0;
  int rebuilt_reference_index = -1;
  bool rebuilt_reference_is_last = false;
  bool rebuilt_last_tracked = false;
  Eigen::Isometry3d T_world_rebuilt_reference = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_world_rebuilt_last = Eigen::Isometry3d::Identity();
};

// With `model` on, what Restore needs instead of the frames before `frames`: the map as it was
// after that many frames and the renders of the newest keyframes then (Tracker::MapSnapshot). A
// restart then fuses only the frames since, so its time no longer grows with the session.
struct TrackerMapSnapshot {
  int frames = 0;  // the frames the map holds: 0 .. frames - 1 (those tracked)
  TsdfState map;
  struct Keyframe {
    int index = -1;
    Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();
    RangeImage rendered;  // the map rendered at T_world_sensor then (the finest tracked size),
                          // with the frame's intensities: what the keyframe's pyramid is built of
  };
  std::vector<Keyframe> keyframes;  // the newest max(recovery_keyframes, 1) or fewer, oldest first
};

// The frames before a stop as Track() received them, with what it gave for each: what
// Tracker::Restore needs to rebuild the map and the recent keyframes exactly as they were.
struct TrackerHistory {
  std::vector<int> keyframes;  // indices of the frames that became keyframes, ascending
  // Loads frame `index` (0-based, below the state's frame count) and the outcome Track() gave
  // it (its pose and the tracked and keyframe flags are read). False: no longer available.
  std::function<bool(int index, RangeImage* frame, TrackedFrame* outcome)> load;
  // Loads frame `index` alone, whether or not its outcome is still known (for a replay of an
  // earlier restore's two-frame rebuild, whose poses the state holds). Empty: load() is used.
  std::function<bool(int index, RangeImage* frame)> load_frame;
  // Optional: start from this snapshot (taken by the same configuration at or before the state)
  // and load only the frames from snapshot->frames on. When it does not fit the state (a later
  // two-frame rebuild, a keyframe it lacks, a map it cannot hold) every frame is replayed.
  const TrackerMapSnapshot* snapshot = nullptr;
};

}  // namespace sightline::core
