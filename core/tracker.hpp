#pragma once
// Sequential tracking (paper §3.3): frame i is aligned to a reference frame by line-of-sight ICP,
// starting from frame i-1's pose; T_world_i = T_world_ref * T_ref_i. The world frame is the first
// frame's sensor frame, so p_i = R_i p_1 + t_i and v_i = R_i v_1 (eqs. 7, 8; core/se3.hpp).
//
// The paper's tracker is the default: previous frame as reference, zero-motion initialisation,
// full resolution. Beyond it: a coarse-to-fine pyramid, a constant-velocity motion prior, and
// frame-to-keyframe tracking; each can be switched on separately and is measured against it.
#include <memory>
#include <optional>
#include <vector>

#include "core/line_of_sight_icp.hpp"
#include "core/noise_model.hpp"
#include "core/range_image.hpp"
#include "core/surface_frame.hpp"

namespace sightline::core {

struct TrackerConfig {
  IcpConfig icp;  // used at the finest level
  SurfaceConfig surface;
  int pyramid_levels = 1;                // 1 = the paper (full resolution only); each level halves,
                                         // down to no less than 32x24 px
  int coarse_max_iterations = 15;        // ICP iterations allowed at each coarser level
  bool constant_velocity = false;        // false = the paper: start at frame i-1's pose
  bool keyframes = false;                // false = the paper: align to the previous frame; true: to
                                         // the last keyframe, falling back to the previous frame
  double keyframe_translation_m = 0.15;  // new keyframe when the frame moved this far from it,
  double keyframe_rotation_rad = 0.15;   // or turned this much,
  double keyframe_min_inlier_ratio = 0.5;  // or fewer of its samples found a match
};

// The outcome for one frame.
struct TrackedFrame {
  int index = 0;  // 0-based frame number
  int64_t t_capture_ns = 0;
  Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();
  bool tracked = false;   // false: ICP failed; the pose is the prediction
  bool keyframe = false;  // became the reference for the frames after it
  IcpResult icp;          // finest-level result (iterations summed over levels)
};

// Everything besides the two frames that the tracker carries from one frame to the next: what a
// service stores with each pose so that a restarted tracker continues exactly where it stopped.
struct TrackerMotionState {
  int frames = 0;  // frames seen
  Eigen::Isometry3d T_world_reference = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_world_last = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_last_motion = Eigen::Isometry3d::Identity();
  bool has_reference = false;      // false until a first frame was usable
  bool reference_is_last = false;  // the reference is the newest frame itself
};

class Tracker {
 public:
  Tracker(const CameraModel& camera, const NoiseModel& noise, const TrackerConfig& config);

  // Registers the next frame. Precondition: frame size equals the camera's.
  TrackedFrame Track(const RangeImage& frame);

  // The newest frame's full-resolution surface (for meshing), valid after a Track() call.
  const SurfaceFrame& LastSurface() const { return levels_last_.front(); }
  const CameraModel& camera() const { return cameras_.front(); }

  // The state after the newest Track() call (with the reference and newest frames, restorable).
  TrackerMotionState MotionState() const;
  // Continues from a saved state, with the frames it names: `reference` (ignored when
  // !state.has_reference or state.reference_is_last) and `last` (the newest frame). Track() then
  // gives bit-identical results to a tracker that never stopped.
  void Restore(const TrackerMotionState& state, const RangeImage& reference,
               const RangeImage& last);
  int frames() const { return frame_count_; }
  // Pyramid levels in use: pyramid_levels, or fewer where the coarsest would be under 32x24 px.
  int levels() const { return static_cast<int>(cameras_.size()); }

 private:
  using Pyramid = std::vector<SurfaceFrame>;
  Pyramid BuildPyramid(const RangeImage& frame) const;
  IcpResult AlignPyramid(const Pyramid& model, const Pyramid& scene,
                         const Eigen::Isometry3d& T_scene_model_init) const;

  std::vector<CameraModel> cameras_;  // one per pyramid level, finest first
  NoiseModel noise_;
  TrackerConfig config_;
  int frame_count_ = 0;
  Pyramid levels_last_;  // the newest frame
  Pyramid reference_;    // the frame new ones are aligned to
  Eigen::Isometry3d T_world_reference_ = Eigen::Isometry3d::Identity();
  bool reference_is_last_ = false;  // the reference is the newest frame itself
  Eigen::Isometry3d T_world_last_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_last_motion_ = Eigen::Isometry3d::Identity();  // T_{i-2} -> T_{i-1}
};

}  // namespace sightline::core
