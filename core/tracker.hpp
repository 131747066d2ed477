#pragma once
// Sequential tracking (paper §3.3): frame i is aligned to a reference frame by line-of-sight ICP,
// starting from frame i-1's pose; T_world_i = T_world_ref * T_ref_i. The world frame is the first
// frame's sensor frame, so p_i = R_i p_1 + t_i and v_i = R_i v_1 (eqs. 7, 8; core/se3.hpp).
//
// The paper's tracker is the default: previous frame as reference, zero-motion initialisation,
// full resolution. Beyond it: a coarse-to-fine pyramid, a constant-velocity motion prior,
// frame-to-keyframe tracking, a robust kernel and the degeneracy freeze (IcpConfig), and
// tracking-loss detection with recovery against recent keyframes; each can be switched on
// separately and is measured against it. DefaultTrackerConfig() is the measured best of them.
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/line_of_sight_icp.hpp"
#include "core/noise_model.hpp"
#include "core/range_image.hpp"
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
  int reference_index = -1;  // the reference's frame index (a keyframe, or the frame before
                             // the one that fell back to it); -1 while there is none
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

// A frame made ready for Tracker::Track by Tracker::Prepare: its image pyramid with surfaces.
class PreparedFrame {
 public:
  int64_t t_capture_ns() const { return t_capture_ns_; }

 private:
  friend class Tracker;
  std::shared_ptr<std::vector<SurfaceFrame>> pyramid_;
  std::vector<float> finest_intensity_;  // model only: the rendered reference's intensities
  int64_t t_capture_ns_ = 0;
};

class Tracker {
 public:
  Tracker(const CameraModel& camera, const NoiseModel& noise, const TrackerConfig& config);
  ~Tracker();
  Tracker(const Tracker&) = delete;
  Tracker& operator=(const Tracker&) = delete;

  // With `model` on: fuse each frame into the map on another thread while the next frame
  // registers (registration reads only its reference, never the map), and render a new
  // keyframe's reference on both threads. Fusions still run one after another in frame order,
  // and a render waits for them, so results are identical.
  void FuseInBackground(bool on) { fuse_in_background_ = on; }

  // Why this tracker's camera cannot be tracked (CameraProblem), or "". With a problem every
  // frame is reported untracked at the first pose: callers validate the camera first (the
  // server's Sessions.Create, sensor.json), and this guard keeps the core from reading outside
  // an image should one slip through.
  const std::string& camera_problem() const { return camera_problem_; }

  // Registers the next frame. Precondition: frame size equals the camera's.
  TrackedFrame Track(const RangeImage& frame) { return Track(Prepare(frame)); }
  // The same in two steps. Prepare() depends on the frame and the configuration only (it reads no
  // tracking state and may run on another thread, e.g. for frame i+1 while frame i is being
  // registered); Track() takes prepared frames in capture order. Results are identical.
  // Precondition: `frame` comes from this tracker's Prepare().
  PreparedFrame Prepare(const RangeImage& frame) const;
  TrackedFrame Track(PreparedFrame frame);

  // The newest frame's surface at the finest level tracked (full resolution unless
  // max_width_px caps it), valid after a Track() call. Its normals may be only those the ICP
  // sampled (SurfaceFrame::normal_stride).
  const SurfaceFrame& LastSurface() const { return levels_last_->front(); }
  const CameraModel& camera() const { return input_camera_; }

  // The state after the newest Track() call (with the reference and newest frames, restorable).
  TrackerMotionState MotionState() const;
  // Continues from a saved state, with the frames it names: `reference`, the frame
  // state.reference_index (ignored when !state.has_reference or state.reference_is_last), and
  // `last` (the newest frame). With
  // `history`, the map (`model` on) is fused again from every frame before the stop and the
  // recent keyframes (`recovery` on) are rebuilt, so Track() then gives bit-identical results to
  // a tracker that never stopped; true when it does. Without the history, or when it cannot be
  // loaded or does not match the state, the map restarts from these two frames and recovery from
  // the reference alone (false); without `model` and `recovery` no history is needed.
  bool Restore(const TrackerMotionState& state, const RangeImage& reference, const RangeImage& last,
               const TrackerHistory* history = nullptr);
  int frames() const { return frame_count_; }
  // The map and the newest keyframes' renders after the newest Track() (waits for a background
  // fusion). Only with `model` on and while every frame since the first is in the map (not after
  // a restore that rebuilt it from two frames); nullopt otherwise.
  std::optional<TrackerMapSnapshot> MapSnapshot();
  // The snapshot's frame count the last Restore() started from (0: it replayed every frame, or
  // needed none).
  int restored_from_snapshot() const { return restored_from_snapshot_; }
  // Pyramid levels in use (from the finest tracked down): pyramid_levels, or fewer where the
  // coarsest would be under 32x24 px.
  int levels() const { return static_cast<int>(cameras_.size()); }

 private:
  // Shared, not copied, when a frame becomes the reference or a recent keyframe (a 640x480 level
  // is ~10 MB); modified only once, by MakeScene, before its first use as a scene.
  using Pyramid = std::vector<SurfaceFrame>;
  using PyramidPtr = std::shared_ptr<Pyramid>;
  struct Keyframe {
    PyramidPtr levels;
    Eigen::Isometry3d T_world_sensor;
    int index = -1;  // frame index
  };
  // `finest_intensity`, when not null, receives the finest level's intensities. A frame's
  // pyramid gets normals only where its registrations sample it (with keyframes most frames
  // never become a scene; a normal per pixel was a fifth of a 640x480 frame's cost); MakeScene
  // completes them. `as_scene`: every normal at once.
  Pyramid BuildPyramid(const RangeImage& frame, std::vector<float>* finest_intensity = nullptr,
                       bool as_scene = false) const;
  // The frame at the finest level tracked: `frame` itself, or halved into `scratch`.
  const RangeImage& FinestImage(const RangeImage& frame, RangeImage* scratch) const;
  // Restore's exact part: fuses the history's frames again (model) and renders or rebuilds the
  // recent keyframes, from state.rebuilt_at on. False when the history is incomplete or does not
  // lead to `state`.
  bool ReplayHistory(const TrackerMotionState& state, const RangeImage& reference,
                     const TrackerHistory& history);
  // Whether ReplayHistory can start from `snapshot` on the way to `state`, needing the keyframes
  // `wanted` (ascending).
  bool SnapshotFits(const TrackerMapSnapshot& snapshot, const TrackerMotionState& state,
                    const std::vector<int>& wanted) const;
  // The two-frame rebuild of an earlier restore (state.rebuilt_*) done again from the history;
  // appends the reference it rendered to `keyframes`.
  bool ReplayRebuild(const TrackerMotionState& state, const TrackerHistory& history,
                     std::vector<Keyframe>* keyframes);
  // What a restore without the full history starts from: the map (model) fused from two frames
  // only, `reference_levels` (the reference frame's pyramid) at T_world_reference and, when
  // `fuse_last`, the newest frame's finest level at T_world_last; the reference rendered from it
  // (with `reference_intensity`) or, without the map, the frame itself; recovery's keyframes the
  // reference alone.
  void RebuildFromTwoFrames(PyramidPtr reference_levels,
                            const std::vector<float>& reference_intensity,
                            const Pyramid& last_levels, bool fuse_last,
                            const Eigen::Isometry3d& T_world_reference,
                            const Eigen::Isometry3d& T_world_last, int reference_index);
  // With `model` on, what a frame that becomes the reference is replaced by: the map rendered at
  // its pose, with the frame's intensities (so that the noise model gives the same sigma).
  // With `index` >= 0 the render is also kept for MapSnapshot as keyframe `index`'s.
  PyramidPtr RenderModel(const SurfaceFrame& frame, const std::vector<float>& intensity,
                         const Eigen::Isometry3d& T_world_sensor, int index = -1);
  // A keyframe's pyramid from its render (RenderModel's second half).
  PyramidPtr SceneFromRender(const RangeImage& rendered) const;
  // Keeps `keyframe` among the newest keyframes' renders (at most KeptKeyframes()).
  void RememberRender(TrackerMapSnapshot::Keyframe keyframe);
  // How many keyframes the tracker holds: recovery's recent ones, else the reference alone.
  size_t KeptKeyframes() const;
  // Adds what a scene needs to every level, once: the normals BuildPyramid skipped and the
  // triangle planes (SurfaceFrame::planes).
  void MakeScene(Pyramid& pyramid) const;
  // The ICP settings of pyramid level `level` (0 = finest) for frames aligned to a scene.
  IcpConfig LevelIcpConfig(size_t level, double coarse_distance_scale = 1.0) const;
  // Aligns `pyramid` to the reference from T_world_start shifted along and turned about each
  // sensor axis (wide starts); replaces *best with the result that pairs most, if it pairs enough
  // more; starts no alignment once `budget` iterations are spent. Returns the iterations spent.
  int AlignFromWideStarts(const Pyramid& pyramid, const Eigen::Isometry3d& T_world_start,
                          int budget, IcpResult* best) const;
  IcpResult AlignPyramid(const Pyramid& model, const Pyramid& scene,
                         const Eigen::Isometry3d& T_scene_model_init,
                         double coarse_distance_scale = 1.0) const;
  bool Healthy(const IcpResult& result) const;
  // Healthy's tests of the pairs (inlier ratio, residual, degeneracy) without convergence.
  bool PairsHealthy(const IcpResult& result) const;
  // Starts the map anew from one frame at T_world_sensor and renders its reference (model), or
  // takes the frame itself as the reference (no model): the first frame's and a re-anchor's.
  PyramidPtr AnchorReference(const PyramidPtr& frame, const std::vector<float>& finest_intensity,
                             const Eigen::Isometry3d& T_world_sensor, int index);
  // Out of iterations while its pairs pass those tests: usually still sliding, not wrong.
  bool RanOutWithHealthyPairs(const IcpResult& result) const;
  // The constant-velocity prediction for a frame captured at t_capture_ns.
  Eigen::Isometry3d Predict(int64_t t_capture_ns) const;

  CameraModel input_camera_;
  std::string camera_problem_;        // CameraProblem(input_camera_)
  std::vector<CameraModel> cameras_;  // one per pyramid level in use, finest first
  NoiseModel noise_;
  TrackerConfig config_;
  IcpConfig finest_icp_;  // FinestIcpConfig(config_, input_camera_, noise_)
  int frame_count_ = 0;
  PyramidPtr levels_last_;  // the newest frame
  PyramidPtr reference_;    // the frame new ones are aligned to; null before the first
  Eigen::Isometry3d T_world_reference_ = Eigen::Isometry3d::Identity();
  int reference_index_ = -1;
  bool reference_is_last_ = false;  // the reference is the newest frame itself
  Eigen::Isometry3d T_world_last_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_last_motion_ = Eigen::Isometry3d::Identity();  // T_{i-2} -> T_{i-1}
  int64_t t_last_ns_ = 0;              // capture time of the newest frame
  int64_t last_interval_ns_ = 0;       // the interval T_last_motion_ spans (0 = unknown)
  bool last_tracked_ = true;           // the newest frame registered (its pose is not a prediction)
  double last_inlier_ratio_ = 0;       // its share of paired samples; 0 when not tracked
  double typical_residual_scale_ = 0;  // TrackerMotionState::typical_residual_scale
  std::vector<Keyframe> recent_keyframes_;  // recovery only: newest last, the reference among them
  // TrackerMotionState's rebuilt_*: where a restore last rebuilt the map from two frames.
  int rebuilt_at_ = 0;
  int rebuilt_reference_index_ = -1;
  bool rebuilt_reference_is_last_ = false;
  bool rebuilt_last_tracked_ = false;
  Eigen::Isometry3d T_world_rebuilt_reference_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_world_rebuilt_last_ = Eigen::Isometry3d::Identity();
  // Fuses a tracked frame into the map, now or (FuseInBackground) on another thread.
  void Fuse(PyramidPtr frame, const Eigen::Isometry3d& T_world_sensor);
  void WaitForFusion();  // before anything reads or replaces the map

  std::unique_ptr<TsdfVolume> model_;                          // config_.model only
  std::deque<TrackerMapSnapshot::Keyframe> keyframe_renders_;  // model only: newest last
  int restored_from_snapshot_ = 0;
  bool fuse_in_background_ = false;
  std::future<void> fusion_;  // the background fusion in progress, if any
};

}  // namespace sightline::core
