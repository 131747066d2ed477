#include "core/tracker.hpp"

#include <algorithm>
#include <utility>

#include "core/motion_prior.hpp"
#include "core/pyramid_alignment.hpp"
#include "core/relocalization.hpp"
#include "core/se3.hpp"

namespace sightline::core {

Tracker::Tracker(const CameraModel& camera, const NoiseModel& noise, const TrackerConfig& config)
    : input_camera_(camera),
      camera_problem_(CameraProblem(camera)),
      noise_(noise),
      config_(config),
      finest_icp_(FinestIcpConfig(config, camera, noise)),
      pyramids_(camera, noise, config) {
  if (config_.model)
    map_ =
        std::make_unique<ReferenceMap>(config_.tsdf, pyramids_.cameras().front(), KeptKeyframes());
}

Tracker::~Tracker() = default;

void Tracker::FuseInBackground(bool on) {
  if (map_) map_->FuseInBackground(on);
}

size_t Tracker::KeptKeyframes() const {
  return config_.recovery ? static_cast<size_t>(std::max(config_.recovery_keyframes, 1)) : 1;
}

IcpResult Tracker::Align(const Pyramid& model, const Pyramid& scene,
                         const Eigen::Isometry3d& T_scene_model_init,
                         double coarse_distance_scale) const {
  return AlignPyramid(config_, finest_icp_, model, scene, T_scene_model_init,
                      coarse_distance_scale);
}

PyramidPtr Tracker::RenderReference(const SurfaceFrame& frame, const std::vector<float>& intensity,
                                    const Eigen::Isometry3d& T_world_sensor, int index) {
  return pyramids_.BuildScene(map_->Render(frame, intensity, T_world_sensor, index));
}

void Tracker::SetReference(PyramidPtr scene, const Eigen::Isometry3d& T_world_sensor, int index) {
  reference_ = std::move(scene);
  state_.T_world_reference = T_world_sensor;
  state_.reference_index = index;
}

const TsdfVolume* Tracker::Map() { return map_ ? &map_->Volume() : nullptr; }

std::optional<TrackerMapSnapshot> Tracker::MapSnapshot() {
  // After a two-frame rebuild the map lacks the frames before it; a restore replays from there
  // (ReplayRebuild), and a snapshot would have to say so too. Not worth it: rare, and short.
  if (!map_ || state_.rebuilt_at > 0) return std::nullopt;
  return map_->Snapshot(state_.frames);
}

int Tracker::AlignFromWideStarts(const Pyramid& pyramid, const Eigen::Isometry3d& T_world_start,
                                 int budget, IcpResult* best) const {
  int iterations = 0;
  const int first_inliers = best->inliers;
  const LossJudge judge = Judge();
  for (const Eigen::Isometry3d& offset :
       StartOffsets(config_.wide_start_shift_m, config_.wide_start_turn_rad)) {
    if (iterations >= budget) break;
    const IcpResult r =
        Align(pyramid, *reference_,
              Orthonormalized(state_.T_world_reference.inverse() * T_world_start * offset));
    iterations += r.iterations;
    if (!judge.Healthy(r)) continue;
    if (r.inliers <= (1 + config_.wide_start_min_gain) * first_inliers) continue;
    if (r.inliers <= best->inliers) continue;
    *best = r;
  }
  return iterations;
}

void Tracker::Recover(const Pyramid& pyramid, const Eigen::Isometry3d& T_world_predicted,
                      const IcpResult& unconverged, int budget_end, int* iterations,
                      TrackedFrame* out) {
  // With a wider pairing distance at the coarse levels (a larger basin), from the prediction,
  // the newest pose, and that pose turned by each of StartOffsets (a turn during dropped frames
  // is what the motion prior cannot know). Of the healthy results for a keyframe the one with
  // the most pairs wins: a wrong minimum pairs fewer.
  // An alignment that ran out of iterations while its pairs agree within the noise (it slides
  // slowly along a weakly constrained direction) is usually right: a re-alignment must pair more
  // than it does to replace it (measured: 160x120 sideways at 90 cm/s, 88 % paired at 1.0 sigma,
  // not converged after 30 iterations; the best re-alignment paired 61 % and was 23 cm off).
  const LossJudge judge = Judge();
  const bool unconverged_plausible = judge.RanOutWithHealthyPairs(unconverged);
  std::vector<Eigen::Isometry3d> starts = {T_world_predicted, state_.T_world_last};
  for (const Eigen::Isometry3d& offset : StartOffsets(0, config_.recovery_turn_rad))
    starts.push_back(state_.T_world_last * offset);
  for (auto kf = recent_keyframes_.rbegin(); kf != recent_keyframes_.rend() && !out->tracked;
       ++kf) {
    for (const Eigen::Isometry3d& T_world_start : starts) {
      if (*iterations >= budget_end) break;
      const IcpResult r =
          Align(pyramid, *kf->levels, Orthonormalized(kf->T_world_sensor.inverse() * T_world_start),
                config_.recovery_max_distance_scale);
      *iterations += r.iterations;
      if (!judge.Healthy(r) || (out->recovered && r.inliers <= out->icp.inliers)) continue;
      if (unconverged_plausible && r.inliers <= unconverged.inliers) continue;
      SetReference(kf->levels, kf->T_world_sensor, kf->index);
      out->icp = r;
      out->tracked = out->recovered = true;
    }
  }
  if (!out->tracked && unconverged_plausible) {
    // No re-alignment paired more: the first alignment stands (against the reference).
    out->icp = unconverged;
    out->tracked = out->recovered = true;
  }
}

void Tracker::AnchorReference(const PyramidPtr& frame, const std::vector<float>& finest_intensity,
                              const Eigen::Isometry3d& T_world_sensor, int index) {
  PyramidPtr scene = frame;
  if (map_) {
    map_->Reset();
    map_->Fuse(frame, T_world_sensor);
    scene = RenderReference(frame->front(), finest_intensity, T_world_sensor, index);
  }
  pyramids_.MakeScene(*scene);
  SetReference(scene, T_world_sensor, index);
  if (config_.recovery) recent_keyframes_.assign(1, {scene, T_world_sensor, index});
}

PreparedFrame Tracker::Prepare(const RangeImage& frame) const {
  PreparedFrame prepared;
  prepared.t_capture_ns_ = frame.t_capture_ns;
  if (!camera_problem_.empty()) return prepared;  // Track() reports it untracked
  prepared.pyramid_ = std::make_shared<Pyramid>(
      pyramids_.Build(frame, config_.model ? &prepared.finest_intensity_ : nullptr));
  return prepared;
}

TrackedFrame Tracker::Track(PreparedFrame prepared) {
  const int64_t t_capture_ns = prepared.t_capture_ns_;
  TrackedFrame out;
  out.index = state_.frames++;
  out.t_capture_ns = t_capture_ns;
  PyramidPtr pyramid = std::move(prepared.pyramid_);
  if (!pyramid) {  // camera_problem(): nothing was prepared
    out.T_world_sensor = state_.T_world_last;
    return out;
  }
  const int64_t interval_ns = state_.frames > 1 ? t_capture_ns - state_.last_capture_ns : 0;

  if (!reference_) {
    // The first usable frame defines the world frame.
    out.T_world_sensor = state_.T_world_last;
    pyramids_.MakeScene(*pyramid);  // every normal, to count them
    out.tracked = pyramid->front().ValidNormalCount() >= config_.icp.min_inliers;
    if (out.tracked) {
      out.icp.converged = true;
      out.keyframe = true;
      AnchorReference(pyramid, prepared.finest_intensity_, state_.T_world_last, out.index);
      state_.has_reference = true;
    }
    state_.reference_is_last = out.keyframe;
    levels_last_ = std::move(pyramid);
    state_.last_capture_ns = t_capture_ns;
    state_.last_tracked = out.tracked;
    return out;
  }

  const Eigen::Isometry3d T_world_predicted =
      PredictPose(state_, config_.constant_velocity, t_capture_ns);
  out.icp = Align(*pyramid, *reference_,
                  Orthonormalized(state_.T_world_reference.inverse() * T_world_predicted));
  out.tracked = Judge().Healthy(out.icp);
  int attempts_iterations = out.icp.iterations;
  if (config_.continue_unconverged && Judge().RanOutWithHealthyPairs(out.icp)) {
    // Only a converged continuation is tracked: counting one still sliding after twice the
    // iterations as tracked let frames slide along a direction the degeneracy freeze held, where
    // recovery's re-alignments to other keyframes found converged poses (docs/benchmarks.md).
    const IcpResult more = Align(*pyramid, *reference_, out.icp.T_scene_model);
    attempts_iterations += more.iterations;
    out.continued = true;
    if (Judge().PairsHealthy(more)) {
      out.icp = more;
      out.tracked = Judge().Healthy(more);
    }
  }
  // What re-alignments (recovery, wide starts) may spend from here on.
  const int budget_end = attempts_iterations + std::max(0, config_.frame_iteration_budget);
  // The best estimate should the frame stay lost: the first alignment, if it paired enough.
  const IcpResult first = out.icp;
  if (!out.tracked && config_.keyframes && !state_.reference_is_last && state_.last_tracked) {
    // The keyframe is too far behind: fall back to the previous frame, which overlaps more (not
    // when that frame was itself lost: its pose is only a prediction).
    pyramids_.MakeScene(*levels_last_);
    const IcpResult to_last =
        Align(*pyramid, *levels_last_,
              Orthonormalized(state_.T_world_last.inverse() * T_world_predicted));
    attempts_iterations += to_last.iterations;
    if (Judge().Healthy(to_last)) {
      SetReference(levels_last_, state_.T_world_last, out.index - 1);
      out.icp = to_last;
      out.tracked = true;
    }
  }
  if (!out.tracked && config_.recovery) {
    out.lost = true;
    Recover(*pyramid, T_world_predicted, first, budget_end, &attempts_iterations, &out);
  }
  if (out.tracked && WantsWideStarts(config_, state_, out.icp))
    attempts_iterations += AlignFromWideStarts(*pyramid, T_world_predicted,
                                               budget_end - attempts_iterations, &out.icp);
  if (!out.tracked && config_.recovery && first.samples >= config_.icp.min_inliers) {
    // Lost for good: re-anchored at the best estimate. (A frame without enough valid pixels
    // cannot be a reference: it stays at the prediction, and the next frame tries again.)
    out.reanchored = true;
    const bool first_paired = first.inliers >= config_.icp.min_inliers &&
                              first.inliers >= config_.loss_min_inlier_ratio * first.samples;
    out.icp = first;
    out.T_world_sensor = Orthonormalized(
        first_paired ? state_.T_world_reference * first.T_scene_model : T_world_predicted);
  }
  out.icp.iterations = attempts_iterations;
  // Composition multiplies rounding errors: without re-orthonormalising, R^T R drifts from I by
  // a factor ~3 per frame through the inverse-as-transpose of Isometry3d.
  if (!out.reanchored)
    out.T_world_sensor = Orthonormalized(
        out.tracked ? state_.T_world_reference * out.icp.T_scene_model : T_world_predicted);
  if (out.tracked)
    state_.typical_residual_scale =
        TypicalResidualScaleAfter(state_.typical_residual_scale, out.icp);
  state_ = AdvancedMotion(std::move(state_), out, interval_ns);

  if (out.reanchored) {
    // The map and the older keyframes placed the frame nowhere healthy; fused into them at a
    // wrong pose it would spoil what the next frames align to. Alone in a new map, it lets them
    // track again, relative to the best estimate.
    out.keyframe = true;
    AnchorReference(pyramid, prepared.finest_intensity_, out.T_world_sensor, out.index);
  }
  if (out.tracked && map_) map_->Fuse(pyramid, out.T_world_sensor);
  if (out.tracked) {
    bool new_reference = true;  // the paper: every frame is the next one's reference
    if (config_.keyframes) {
      const Eigen::Isometry3d T_ref_frame = out.icp.T_scene_model;
      new_reference = T_ref_frame.translation().norm() > config_.keyframe_translation_m ||
                      RotationAngle(T_ref_frame.linear()) > config_.keyframe_rotation_rad ||
                      InlierRatio(out.icp) < config_.keyframe_min_inlier_ratio;
    }
    if (new_reference) {
      out.keyframe = true;
      const PyramidPtr scene = map_ ? RenderReference(pyramid->front(), prepared.finest_intensity_,
                                                      out.T_world_sensor, out.index)
                                    : pyramid;
      pyramids_.MakeScene(*scene);
      SetReference(scene, out.T_world_sensor, out.index);
      if (config_.recovery) {
        recent_keyframes_.push_back({scene, out.T_world_sensor, out.index});
        const size_t keep = KeptKeyframes();
        if (recent_keyframes_.size() > keep)
          recent_keyframes_.erase(recent_keyframes_.begin(),
                                  recent_keyframes_.end() - static_cast<ptrdiff_t>(keep));
      }
    }
  }
  state_.reference_is_last = out.keyframe;
  levels_last_ = std::move(pyramid);
  return out;
}

TrackerMotionState Tracker::MotionState() const {
  TrackerMotionState state = state_;
  state.has_reference = reference_ != nullptr;
  if (!reference_) state.reference_index = -1;
  return state;
}

}  // namespace sightline::core
