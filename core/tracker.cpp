#include "core/tracker.hpp"

#include <algorithm>

namespace sightline::core {

namespace {
constexpr int kMinLevelWidthPx = 32;
}  // namespace

Tracker::Tracker(const CameraModel& camera, const NoiseModel& noise, const TrackerConfig& config)
    : noise_(noise), config_(config) {
  cameras_.push_back(camera);
  for (int level = 1; level < std::max(config_.pyramid_levels, 1); ++level) {
    const CameraModel coarser = cameras_.back().Halved();
    // Below ~32 px a level holds too little structure: its ICP locks into wrong minima that the
    // finer levels then do not leave (measured: 5-7 cm errors on forward steps at 16x16).
    if (coarser.width < kMinLevelWidthPx || coarser.height < kMinLevelWidthPx * 3 / 4) break;
    cameras_.push_back(coarser);
  }
}

Tracker::Pyramid Tracker::BuildPyramid(const RangeImage& frame) const {
  Pyramid pyramid;
  pyramid.reserve(cameras_.size());
  pyramid.push_back(PrepareSurface(frame, cameras_[0], noise_, config_.surface));
  RangeImage image = frame;
  for (size_t level = 1; level < cameras_.size(); ++level) {
    image = Downsample2x(image, static_cast<float>(config_.surface.continuity.noise_margin_m));
    pyramid.push_back(PrepareSurface(image, cameras_[level], noise_, config_.surface));
  }
  return pyramid;
}

IcpResult Tracker::AlignPyramid(const Pyramid& model, const Pyramid& scene,
                                const Eigen::Isometry3d& T_scene_model_init) const {
  Eigen::Isometry3d T = T_scene_model_init;
  int coarse_iterations = 0;
  for (size_t level = model.size() - 1; level >= 1; --level) {
    IcpConfig coarse = config_.icp;
    coarse.max_iterations = config_.coarse_max_iterations;
    coarse.model_stride = 1;  // coarse levels are small; max_samples still caps their cost
    // Fewer pixels at a coarse level: scale the minimum so the level still counts.
    coarse.min_inliers = std::max(6, config_.icp.min_inliers >> (2 * level));
    const IcpResult r = AlignLineOfSight(model[level], scene[level], T, coarse);
    coarse_iterations += r.iterations;
    if (r.converged) T = r.T_scene_model;  // a coarse level that did not converge proves nothing
  }
  IcpResult fine = AlignLineOfSight(model[0], scene[0], T, config_.icp);
  fine.iterations += coarse_iterations;
  return fine;
}

TrackedFrame Tracker::Track(const RangeImage& frame) {
  TrackedFrame out;
  out.index = frame_count_++;
  out.t_capture_ns = frame.t_capture_ns;
  Pyramid pyramid = BuildPyramid(frame);

  if (reference_.empty()) {
    // The first usable frame defines the world frame.
    out.T_world_sensor = T_world_last_;
    out.tracked = pyramid[0].ValidNormalCount() >= config_.icp.min_inliers;
    if (out.tracked) {
      out.icp.converged = true;
      out.keyframe = true;
      reference_ = pyramid;
      T_world_reference_ = T_world_last_;
    }
    reference_is_last_ = out.keyframe;
    levels_last_ = std::move(pyramid);
    return out;
  }

  // Prediction: the paper starts at the previous pose; the motion prior adds the last motion.
  const Eigen::Isometry3d T_world_predicted =
      config_.constant_velocity ? T_world_last_ * T_last_motion_ : T_world_last_;
  const Eigen::Isometry3d T_ref_init =
      Orthonormalized(T_world_reference_.inverse() * T_world_predicted);
  out.icp = AlignPyramid(pyramid, reference_, T_ref_init);
  out.tracked = out.icp.converged;
  if (!out.tracked && config_.keyframes && !reference_is_last_) {
    // The keyframe is too far behind: fall back to the previous frame, which overlaps more.
    const IcpResult to_last = AlignPyramid(
        pyramid, levels_last_, Orthonormalized(T_world_last_.inverse() * T_world_predicted));
    if (to_last.converged) {
      reference_ = levels_last_;
      T_world_reference_ = T_world_last_;
      out.icp = to_last;
      out.tracked = true;
    }
  }
  // Composition multiplies rounding errors: without re-orthonormalising, R^T R drifts from I by
  // a factor ~3 per frame through the inverse-as-transpose of Isometry3d.
  out.T_world_sensor =
      Orthonormalized(out.tracked ? T_world_reference_ * out.icp.T_scene_model : T_world_predicted);

  T_last_motion_ =
      out.tracked ? T_world_last_.inverse() * out.T_world_sensor : Eigen::Isometry3d::Identity();
  T_world_last_ = out.T_world_sensor;

  if (out.tracked) {
    bool new_reference = true;  // the paper: every frame is the next one's reference
    if (config_.keyframes) {
      const Eigen::Isometry3d T_ref_frame = out.icp.T_scene_model;
      const int stride = std::max(config_.icp.model_stride, 1);
      const double inlier_ratio = static_cast<double>(out.icp.inliers) * stride * stride /
                                  std::max(1, pyramid[0].ValidNormalCount());
      new_reference = T_ref_frame.translation().norm() > config_.keyframe_translation_m ||
                      RotationAngle(T_ref_frame.linear()) > config_.keyframe_rotation_rad ||
                      inlier_ratio < config_.keyframe_min_inlier_ratio;
    }
    if (new_reference) {
      out.keyframe = true;
      reference_ = pyramid;
      T_world_reference_ = out.T_world_sensor;
    }
  }
  reference_is_last_ = out.keyframe;
  levels_last_ = std::move(pyramid);
  return out;
}

TrackerMotionState Tracker::MotionState() const {
  TrackerMotionState state;
  state.frames = frame_count_;
  state.T_world_reference = T_world_reference_;
  state.T_world_last = T_world_last_;
  state.T_last_motion = T_last_motion_;
  state.has_reference = !reference_.empty();
  state.reference_is_last = reference_is_last_;
  return state;
}

void Tracker::Restore(const TrackerMotionState& state, const RangeImage& reference,
                      const RangeImage& last) {
  frame_count_ = state.frames;
  T_world_reference_ = state.T_world_reference;
  T_world_last_ = state.T_world_last;
  T_last_motion_ = state.T_last_motion;
  reference_is_last_ = state.reference_is_last;
  levels_last_ = BuildPyramid(last);
  reference_.clear();
  if (state.has_reference)
    reference_ = state.reference_is_last ? levels_last_ : BuildPyramid(reference);
}

}  // namespace sightline::core
