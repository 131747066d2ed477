#pragma once
// Sequential tracking (paper §3.3): frame i is aligned to a reference frame by line-of-sight ICP,
// starting from frame i-1's pose; T_world_i = T_world_ref * T_ref_i. The world frame is the first
// frame's sensor frame, so p_i = R_i p_1 + t_i and v_i = R_i v_1 (eqs. 7, 8; core/se3.hpp).
//
// The paper's tracker is TrackerConfig{}: previous frame as reference, zero-motion
// initialisation, full resolution. Beyond it: a coarse-to-fine pyramid, a constant-velocity
// motion prior, frame-to-keyframe tracking, a robust kernel and the degeneracy freeze
// (IcpConfig), tracking-loss detection with recovery against recent keyframes, and
// frame-to-model tracking; each can be switched on separately and is measured against it.
// DefaultTrackerConfig() is the measured best of them.
//
// The parts, one concept each: pyramid preparation (core/tracker_pyramid.hpp), coarse-to-fine
// alignment (core/pyramid_alignment.hpp), the motion prior (core/motion_prior.hpp), loss
// judgement (core/tracking_loss.hpp) and relocalization's starts (core/relocalization.hpp), the
// reference map (core/reference_map.hpp) and restore (core/tracker_restore.cpp). This class holds
// the frames and the one state value (TrackerMotionState) and runs the steps in order.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/line_of_sight_icp.hpp"
#include "core/noise_model.hpp"
#include "core/range_image.hpp"
#include "core/reference_map.hpp"
#include "core/tracker_config.hpp"
#include "core/tracker_pyramid.hpp"
#include "core/tracker_state.hpp"
#include "core/tracking_loss.hpp"

namespace sightline::core {

// A frame made ready for Tracker::Track by Tracker::Prepare: its image pyramid with surfaces.
class PreparedFrame {
 public:
  int64_t t_capture_ns() const { return t_capture_ns_; }

 private:
  friend class Tracker;
  PyramidPtr pyramid_;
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
  void FuseInBackground(bool on);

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
  int frames() const { return state_.frames; }
  // The map and the newest keyframes' renders after the newest Track() (waits for a background
  // fusion). Only with `model` on and while every frame since the first is in the map (not after
  // a restore that rebuilt it from two frames); nullopt otherwise.
  std::optional<TrackerMapSnapshot> MapSnapshot();
  // The map after the newest Track() (waits for a background fusion); null without `model`.
  const TsdfVolume* Map();
  // The snapshot's frame count the last Restore() started from (0: it replayed every frame, or
  // needed none).
  int restored_from_snapshot() const { return restored_from_snapshot_; }
  // Pyramid levels in use (from the finest tracked down): pyramid_levels, or fewer where the
  // coarsest would be under 32x24 px.
  int levels() const { return static_cast<int>(pyramids_.cameras().size()); }

 private:
  struct Keyframe {
    PyramidPtr levels;
    Eigen::Isometry3d T_world_sensor;
    int index = -1;  // frame index
  };

  // Coarse-to-fine alignment with this tracker's settings (AlignPyramid).
  IcpResult Align(const Pyramid& model, const Pyramid& scene,
                  const Eigen::Isometry3d& T_scene_model_init,
                  double coarse_distance_scale = 1.0) const;
  LossJudge Judge() const { return LossJudge(config_, state_.typical_residual_scale); }
  // Aligns `pyramid` to the reference from T_world_start moved by each of StartOffsets (wide
  // starts); replaces *best with the result that pairs most, if it pairs enough more; starts no
  // alignment once `budget` iterations are spent. Returns the iterations spent.
  int AlignFromWideStarts(const Pyramid& pyramid, const Eigen::Isometry3d& T_world_start,
                          int budget, IcpResult* best) const;
  // Recovery of a lost frame: re-aligns it to the recent keyframes, newest first, until
  // `budget_end` iterations are spent in all (*iterations counts them); *out takes the result
  // and the reference moves to its keyframe when one is healthy. `unconverged`: the first
  // alignment, which stands when it ran out with healthy pairs and nothing pairs more.
  void Recover(const Pyramid& pyramid, const Eigen::Isometry3d& T_world_predicted,
               const IcpResult& unconverged, int budget_end, int* iterations, TrackedFrame* out);
  // The reference new frames are aligned to from now on.
  void SetReference(PyramidPtr scene, const Eigen::Isometry3d& T_world_sensor, int index);
  // With `model` on, what a frame that becomes the reference is replaced by: the map rendered at
  // its pose, with the frame's intensities. With `index` >= 0 the render is also kept for
  // MapSnapshot as keyframe `index`'s.
  PyramidPtr RenderReference(const SurfaceFrame& frame, const std::vector<float>& intensity,
                             const Eigen::Isometry3d& T_world_sensor, int index = -1);
  // Starts the map anew from one frame at T_world_sensor and renders its reference (model), or
  // takes the frame itself as the reference (no model): the first frame's and a re-anchor's.
  void AnchorReference(const PyramidPtr& frame, const std::vector<float>& finest_intensity,
                       const Eigen::Isometry3d& T_world_sensor, int index);
  // How many keyframes the tracker holds: recovery's recent ones, else the reference alone.
  size_t KeptKeyframes() const;

  // Restore's parts (core/tracker_restore.cpp).
  // The exact part: fuses the history's frames again (model) and renders or rebuilds the recent
  // keyframes, from state.rebuilt_at on. False when the history is incomplete or does not lead
  // to `state`.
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

  CameraModel input_camera_;
  std::string camera_problem_;  // CameraProblem(input_camera_)
  NoiseModel noise_;
  TrackerConfig config_;
  IcpConfig finest_icp_;  // FinestIcpConfig(config_, input_camera_, noise_)
  PyramidBuilder pyramids_;
  TrackerMotionState state_;  // everything carried from frame to frame besides the frames below
  PyramidPtr levels_last_;    // the newest frame
  PyramidPtr reference_;      // the frame new ones are aligned to; null before the first
  std::vector<Keyframe> recent_keyframes_;  // recovery only: newest last, the reference among them
  std::unique_ptr<ReferenceMap> map_;       // config_.model only
  int restored_from_snapshot_ = 0;
};

}  // namespace sightline::core
