#pragma once
// What a tracker is asked to do (core/tracker.hpp): every parameter, the paper's values as the
// struct's defaults, and the measured default of the service and `sightline track`.
#include <vector>

#include "core/camera_model.hpp"
#include "core/line_of_sight_icp.hpp"
#include "core/noise_model.hpp"
#include "core/surface_frame.hpp"
#include "core/tsdf_volume.hpp"

namespace sightline::core {

struct TrackerConfig {
  IcpConfig icp;  // used at the finest level, its max_samples in sensor pixels (FinestIcpConfig)
  SurfaceConfig surface;
  // The tangent baseline, in pixels, of the normals a new frame is aligned along at the finest
  // level: each sample's error is measured along its own normal (paper eq. 1). 0 = the surface's
  // (SurfaceConfig::normal_radius_px; width / 32), which scenes and coarser levels always use;
  // kAlignedNormalsFromNoise: per frame, the narrowest baseline up to the surface's whose
  // normals' noise, judged from the frame's own pixel-to-pixel range noise, stays within
  // aligned_normal_max_noise_rad (core/aligned_normal_baseline.hpp): 3 px instead of 10 for
  // 7-Scenes' Kinect frames at 320 px, whose neighbours differ far less than their sigma, and the
  // surface's for the DP200's time-of-flight pixels.
  int aligned_normal_radius_px = 0;
  double aligned_normal_max_noise_rad = 0.1;
  // Each pair's sigma across the surface from the noise model (FinestIcpConfig). A depth-only
  // model's sigma(z) is the axial noise of a depth camera (Nguyen et al. measured the Kinect's
  // in depth, nearly independent of the surface's angle up to ~60 deg), which moves a point
  // along its ray, so a pair's residual along the surface normal sees |cos| of it:
  // icp.min_incidence_cos becomes the cosine of surface.continuity.max_incidence_deg, the
  // steepest incidence still kept as surface.
  // Intensity (time-of-flight) models keep icp.min_incidence_cos: the simulated DP200 runs
  // tracked worse with the projection (docs/benchmarks.md, 2026-12-22 and 2026-12-24).
  bool incidence_sigma_from_noise = false;
  int pyramid_levels = 1;  // 1 = the paper (full resolution only); each level halves,
                           // down to no less than 32x24 px
  int max_width_px = 0;    // 0 = the ICP ends at full resolution (the paper); W: at the image
                           // halved until at most W px wide (a 640x480 depth frame holds more
                           // pixels than a pose needs, and preparing them costs most of a frame)
  int coarse_max_iterations = 15;        // ICP iterations allowed at each coarser level
  bool coarse_budget_scales = false;     // the finest budget / 4^level at coarser levels (min 500)
  bool constant_velocity = false;        // false = the paper: start at frame i-1's pose
  bool keyframes = false;                // false = the paper: align to the previous frame; true: to
                                         // the last keyframe, falling back to the previous frame
  double keyframe_translation_m = 0.15;  // new keyframe when the frame moved this far from it,
  double keyframe_rotation_rad = 0.15;   // or turned this much,
  double keyframe_min_inlier_ratio = 0.5;  // or fewer of its samples found a match
  // Tracking-loss detection and recovery. Off = the paper: any converged ICP counts as tracked.
  // On: a registration is accepted only when healthy by geometry, i.e. converged (or continued,
  // below) with at least loss_min_inlier_ratio of the model samples paired and at most
  // loss_max_degenerate_directions unconstrained directions, and with a residual in proportion
  // to the sequence's own: a robust residual scale (IcpResult::residual_scale_sigmas) within
  // loss_max_residual_jump times the typical one of the frames tracked before it
  // (TrackerMotionState::typical_residual_scale). The noise model's sigma sets no bound: a real
  // sensor's residuals exceed it by a factor that varies with the scene and the motion (TUM
  // fr1/desk: 2-4x, where a fixed bound of 4 sigma called healthy alignments lost and the
  // tracker never came back). Otherwise the frame is re-aligned to the recent keyframes and,
  // when none is healthy, re-anchored (TrackedFrame::reanchored).
  bool recovery = false;
  double loss_min_inlier_ratio = 0.3;
  double loss_max_residual_jump = 3.0;     // a wrong minimum's residuals spread far wider
  int loss_max_degenerate_directions = 3;  // a single plane (3 free) is still a registration
  int recovery_keyframes = 4;              // recent keyframes kept for re-alignment
  double recovery_max_distance_scale = 4;  // wider pairing distance at coarse recovery levels
  double recovery_turn_rad = 0.2;          // turned starts tried when re-aligning (and twice it)
  // The ICP iterations one frame may spend on re-alignments (recovery, wide starts), on top of
  // its first alignment and continuation: bounds a frame's cost (at 320x240 ~0.1 ms each). 800
  // still tries every wide start once (24 alignments of ~30 iterations).
  int frame_iteration_budget = 800;
  // An alignment that ran out of iterations while its pairs are healthy (as above) is usually
  // still sliding along a weakly constrained direction: continue it once from where it stopped
  // before the frame counts as lost. Off = the paper. Measured (bench/speed_limits.cpp
  // --in-motion, 160x120 sideways at 120-240 cm/s): 1.6-2.7x fewer iterations per frame, since the
  // recovery's dozens of re-alignments are no longer needed.
  bool continue_unconverged = false;
  // Wide starts. Off = the paper: one alignment from the start pose. On: when that start is only a
  // guess (no motion is known yet: the first frames, or after a lost frame), when the alignment
  // paired fewer than wide_start_below_inlier_ratio of its samples, or when its share of paired
  // samples fell below wide_start_below_inlier_drop times the previous frame's (a sudden drop: a
  // turn that starts from standing still leaves the prior 3 deg off, and in a corridor the ICP
  // then turned the wrong way and slid 10 cm sideways, pairing 56 % against 85 % the frame
  // before, where the right pose pairs 81 %; 0 = off), the frame is aligned again
  // from the start shifted by +-wide_start_shift_m and twice that along each sensor axis, and
  // turned by +-wide_start_turn_rad and twice that about each; a healthy result that pairs
  // wide_start_min_gain more than the first replaces it (a wrong minimum pairs fewer: a step or
  // turn of the robot larger than the ICP's basin stays near the start).
  bool wide_starts = false;
  double wide_start_below_inlier_ratio = 0.5;
  double wide_start_below_inlier_drop = 0.85;
  double wide_start_shift_m = 0.1;
  double wide_start_turn_rad = 0.15;
  double wide_start_min_gain = 0.1;
  // Frame-to-model. Off = the paper: the reference is a raw frame. On: every tracked frame is
  // fused into a TSDF map (core/tsdf_volume.hpp) at the tracked width, and a frame that becomes
  // the reference is replaced by the map rendered at its pose. With keyframes off that is
  // KinectFusion's frame-to-model tracking; with keyframes on the map is rendered only when the
  // reference changes. On in DefaultTrackerConfig.
  bool model = false;
  TsdfConfig tsdf;
};

// The paper's tracker (TrackerConfig{} itself) and the service's default: every improvement on,
// as measured in docs/registration.md and docs/benchmarks.md.
inline TrackerConfig PaperTrackerConfig() { return TrackerConfig{}; }
inline constexpr int kAlignedNormalsFromNoise = -1;  // TrackerConfig::aligned_normal_radius_px
TrackerConfig DefaultTrackerConfig();

// The normal radius of a new frame's finest level (`range_m` at `camera`, the finest tracked
// size) that `setting` (TrackerConfig::aligned_normal_radius_px) asks for.
int AlignedNormalRadiusPx(int setting, double max_noise_rad, const SurfaceConfig& surface,
                          const std::vector<float>& range_m, const CameraModel& camera);
// How many times max_width_px halves a frame of `input` size before the finest tracked level.
int TrackedHalvings(const TrackerConfig& config, const CameraModel& input);
// config.icp for the finest tracked level of a sensor of `input` size. icp.max_samples counts the
// sensor's pixels: it is divided by 4 for each halving, since a halved pixel averages four. So
// one budget samples every pixel of a 160x120 sensor and 4800 of a 640x480 one's 320x240 (the
// stride's count jumps 4x from 1 to 2, docs/registration.md).
// With incidence_sigma_from_noise, icp.min_incidence_cos follows `noise` (see there).
IcpConfig FinestIcpConfig(const TrackerConfig& config, const CameraModel& input,
                          const NoiseModel& noise);
// The tracked cameras for a sensor of `input` size, finest first: the finest is `input` halved
// for max_width_px, each coarser one halves again, down to no less than 32x24 px.
std::vector<CameraModel> TrackedCameras(const TrackerConfig& config, const CameraModel& input);

}  // namespace sightline::core
