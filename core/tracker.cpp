#include "core/tracker.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/aligned_normal_baseline.hpp"

namespace sightline::core {

namespace {

// Keyframe `index` of `snapshot`, or null (SnapshotFits checks that every one needed is there).
const TrackerMapSnapshot::Keyframe* SnapshotKeyframe(const TrackerMapSnapshot& snapshot,
                                                     int index) {
  for (const TrackerMapSnapshot::Keyframe& kf : snapshot.keyframes)
    if (kf.index == index) return &kf;
  return nullptr;
}

constexpr int kMinLevelWidthPx = 32;
// The prior follows the capture times only when an interval differs clearly from the last one
// (dropped frames, a stalled sensor): timestamp jitter must not modulate the prediction.
constexpr double kMinIntervalChange = 0.25;
constexpr double kMaxIntervalRatio = 10;  // beyond this the last motion says little

// The share of a registration's samples that paired.
double InlierRatio(const IcpResult& r) {
  return static_cast<double>(r.inliers) / std::max(1, r.samples);
}

// The pose turned by angle_rad about sensor axis `axis` (0 x, 1 y, 2 z): a start to re-align from.
Eigen::Isometry3d TurnAbout(int axis, double angle_rad) {
  Eigen::Isometry3d turn = Eigen::Isometry3d::Identity();
  turn.linear() = Eigen::AngleAxisd(angle_rad, Eigen::Vector3d::Unit(axis)).toRotationMatrix();
  return turn;
}
}  // namespace

TrackerConfig DefaultTrackerConfig() {
  TrackerConfig config;
  config.pyramid_levels = 3;
  config.constant_velocity = true;
  config.keyframes = true;
  config.recovery = true;
  config.icp.weighting = Weighting::kInverseVariance;
  config.icp.kernel = RobustKernel::kHuber;
  config.icp.kernel_scale_sigmas = 3.0;
  config.icp.freeze_degenerate = true;
  config.icp.max_samples = 19200;  // sensor pixels: 160x120 in full, 4800 of a 640x480 frame
  config.max_width_px = 320;
  config.coarse_budget_scales = true;
  config.model = true;
  config.wide_starts = true;
  config.continue_unconverged = true;
  config.aligned_normal_radius_px = kAlignedNormalsFromNoise;
  config.incidence_sigma_from_noise = true;
  return config;
}

namespace {

// The finest tracked camera for a sensor of `input` size (and, if asked, how many halvings led
// to it).
CameraModel TrackedCamera(const TrackerConfig& config, const CameraModel& input,
                          int* halvings = nullptr) {
  CameraModel finest = input;
  int count = 0;
  while (config.max_width_px > 0 && finest.width > config.max_width_px) {
    const CameraModel coarser = finest.Halved();
    if (coarser.width < kMinLevelWidthPx || coarser.height < kMinLevelWidthPx * 3 / 4) break;
    finest = coarser;
    ++count;
  }
  if (halvings) *halvings = count;
  return finest;
}

}  // namespace

int AlignedNormalRadiusPx(int setting, double max_noise_rad, const SurfaceConfig& surface,
                          const std::vector<float>& range_m, const CameraModel& camera) {
  const int widest = NormalRadiusPx(surface, camera.width);
  if (setting == 0) return widest;
  if (setting > 0) return setting;
  return NarrowestNormalRadiusPx(PixelNoisePerPitch(range_m, camera), max_noise_rad, widest);
}

int TrackedHalvings(const TrackerConfig& config, const CameraModel& input) {
  int halvings = 0;
  TrackedCamera(config, input, &halvings);
  return halvings;
}

IcpConfig FinestIcpConfig(const TrackerConfig& config, const CameraModel& input,
                          const NoiseModel& noise) {
  IcpConfig icp = config.icp;
  if (icp.max_samples > 0)
    icp.max_samples = std::max(1, icp.max_samples >> (2 * TrackedHalvings(config, input)));
  if (config.incidence_sigma_from_noise && noise.kind == NoiseKind::kDepth)
    icp.min_incidence_cos = std::cos(config.surface.continuity.max_incidence_deg * M_PI / 180.0);
  return icp;
}

Tracker::Tracker(const CameraModel& camera, const NoiseModel& noise, const TrackerConfig& config)
    : input_camera_(camera),
      camera_problem_(CameraProblem(camera)),
      noise_(noise),
      config_(config),
      finest_icp_(FinestIcpConfig(config, camera, noise)) {
  if (config_.model) model_ = std::make_unique<TsdfVolume>(config_.tsdf);
  cameras_.push_back(TrackedCamera(config_, camera));
  for (int level = 1; level < std::max(config_.pyramid_levels, 1); ++level) {
    const CameraModel coarser = cameras_.back().Halved();
    // Below ~32 px a level holds too little structure: its ICP locks into wrong minima that the
    // finer levels then do not leave (measured: 5-7 cm errors on forward steps at 16x16).
    if (coarser.width < kMinLevelWidthPx || coarser.height < kMinLevelWidthPx * 3 / 4) break;
    cameras_.push_back(coarser);
  }
}

Tracker::~Tracker() {
  if (fusion_.valid()) fusion_.wait();  // not get(): a destructor must not throw
}

void Tracker::Fuse(PyramidPtr frame, const Eigen::Isometry3d& T_world_sensor) {
  WaitForFusion();  // fusions run in frame order
  // The pyramid is shared, so it outlives a background fusion; only its range is read here (a
  // later MakeScene on the same pyramid writes its normals, points and planes, other members).
  auto fuse = [this, frame = std::move(frame), T_world_sensor] {
    model_->Integrate(frame->front().range_m, cameras_[0], T_world_sensor);
  };
  if (fuse_in_background_)
    fusion_ = std::async(std::launch::async, std::move(fuse));
  else
    fuse();
}

void Tracker::WaitForFusion() {
  if (fusion_.valid()) fusion_.get();
}

Tracker::Pyramid Tracker::BuildPyramid(const RangeImage& frame,
                                       std::vector<float>* finest_intensity, bool as_scene) const {
  // Without keyframes every frame becomes the next one's scene.
  auto normal_stride = [&](size_t level) {
    return as_scene || !config_.keyframes
               ? 1
               : ModelSampleStride(cameras_[level].width, cameras_[level].height,
                                   LevelIcpConfig(level));
  };
  Pyramid pyramid;
  pyramid.reserve(cameras_.size());
  const float max_jump_m = static_cast<float>(config_.surface.continuity.noise_margin_m);
  RangeImage image;
  const RangeImage* finest = &FinestImage(frame, &image);
  // A frame to be aligned takes its finest normals from the aligned baseline; should it become a
  // scene after all, MakeScene estimates them again with the surface's.
  SurfaceConfig finest_surface = config_.surface;
  if (!as_scene)
    finest_surface.normal_radius_px = AlignedNormalRadiusPx(
        config_.aligned_normal_radius_px, config_.aligned_normal_max_noise_rad, config_.surface,
        finest->range_m, cameras_[0]);
  pyramid.push_back(PrepareSurface(*finest, cameras_[0], noise_, finest_surface, normal_stride(0)));
  if (finest_intensity) *finest_intensity = finest->intensity;
  for (size_t level = 1; level < cameras_.size(); ++level) {
    image = Downsample2x(level == 1 ? *finest : image, max_jump_m);
    pyramid.push_back(
        PrepareSurface(image, cameras_[level], noise_, config_.surface, normal_stride(level)));
  }
  return pyramid;
}

const RangeImage& Tracker::FinestImage(const RangeImage& frame, RangeImage* scratch) const {
  // max_width_px: halve before the finest level (without copying the full-size frame first).
  const float max_jump_m = static_cast<float>(config_.surface.continuity.noise_margin_m);
  const RangeImage* finest = &frame;
  while (finest->width > cameras_[0].width) {
    *scratch = Downsample2x(*finest, max_jump_m);
    finest = scratch;
  }
  return *finest;
}

Tracker::PyramidPtr Tracker::RenderModel(const SurfaceFrame& frame,
                                         const std::vector<float>& intensity,
                                         const Eigen::Isometry3d& T_world_sensor, int index) {
  WaitForFusion();
  RangeImage rendered;
  rendered.width = frame.width();
  rendered.height = frame.height();
  // The frame just fused from this pose says where each ray meets the surface (to within the
  // noise): the render searches only there.
  rendered.range_m =
      model_->Render(frame.camera, T_world_sensor, frame.range_m, fuse_in_background_ ? 2 : 1);
  rendered.intensity = intensity;
  PyramidPtr scene = SceneFromRender(rendered);
  if (index >= 0) RememberRender({index, T_world_sensor, std::move(rendered)});
  return scene;
}

Tracker::PyramidPtr Tracker::SceneFromRender(const RangeImage& rendered) const {
  return std::make_shared<Pyramid>(BuildPyramid(rendered, nullptr, /*as_scene=*/true));
}

size_t Tracker::KeptKeyframes() const {
  return config_.recovery ? static_cast<size_t>(std::max(config_.recovery_keyframes, 1)) : 1;
}

void Tracker::RememberRender(TrackerMapSnapshot::Keyframe keyframe) {
  keyframe_renders_.push_back(std::move(keyframe));
  while (keyframe_renders_.size() > KeptKeyframes()) keyframe_renders_.pop_front();
}

std::optional<TrackerMapSnapshot> Tracker::MapSnapshot() {
  // After a two-frame rebuild the map lacks the frames before it; a restore replays from there
  // (ReplayRebuild), and a snapshot would have to say so too. Not worth it: rare, and short.
  if (!model_ || rebuilt_at_ > 0) return std::nullopt;
  WaitForFusion();
  TrackerMapSnapshot snapshot;
  snapshot.frames = frame_count_;
  snapshot.map = model_->State();
  snapshot.keyframes.assign(keyframe_renders_.begin(), keyframe_renders_.end());
  return snapshot;
}

void Tracker::MakeScene(Pyramid& pyramid) const {
  for (SurfaceFrame& level : pyramid) {
    CompleteNormals(level, config_.surface);
    if (level.planes.empty()) level.planes = TrianglePlanes(level);
  }
}

IcpConfig Tracker::LevelIcpConfig(size_t level, double coarse_distance_scale) const {
  if (level == 0) return finest_icp_;
  IcpConfig coarse = finest_icp_;
  coarse.max_iterations = config_.coarse_max_iterations;
  coarse.max_distance_m *= coarse_distance_scale;
  coarse.model_stride = 1;  // coarse levels are small; max_samples still caps their cost
  // A coarse level only has to bring the pose into the finer level's basin: a quarter of the
  // budget per level down (as its pixel count) is enough, and three full budgets cost as much.
  if (config_.coarse_budget_scales && coarse.max_samples > 0)
    coarse.max_samples = std::max(500, coarse.max_samples >> (2 * level));
  // Fewer pixels at a coarse level: scale the minimum so the level still counts.
  coarse.min_inliers = std::max(6, config_.icp.min_inliers >> (2 * level));
  return coarse;
}

IcpResult Tracker::AlignPyramid(const Pyramid& model, const Pyramid& scene,
                                const Eigen::Isometry3d& T_scene_model_init,
                                double coarse_distance_scale) const {
  Eigen::Isometry3d T = T_scene_model_init;
  int coarse_iterations = 0;
  for (size_t level = model.size() - 1; level >= 1; --level) {
    const IcpResult r = AlignLineOfSight(model[level], scene[level], T,
                                         LevelIcpConfig(level, coarse_distance_scale));
    coarse_iterations += r.iterations;
    if (!r.converged) continue;  // a coarse level that did not converge proves nothing
    if (config_.icp.freeze_degenerate && r.degeneracy.degenerate) {
      // What the coarse level's pairs do not constrain stays at the prior: a coarse image of a
      // few hundred pairs often leaves directions free, and sliding along one put the finer
      // level into a wrong minimum (the agent's simulated robot run, frame 29: 8 cm sideways).
      const Vector6d step = LogSE3(r.T_scene_model * T.inverse());
      T = Orthonormalized(ExpSE3(ProjectConstrained(step, r.degeneracy)) * T);
    } else {
      T = r.T_scene_model;
    }
  }
  IcpResult fine = AlignLineOfSight(model[0], scene[0], T, finest_icp_);
  fine.iterations += coarse_iterations;
  if (finest_icp_.freeze_degenerate && fine.degeneracy.degenerate && fine.converged) {
    // The freeze judges from block-averaged geometry, which a 320x240 depth frame's fine
    // structure can still constrain: solved free from the frozen pose, the residual then falls
    // clearly, where along a truly free direction it falls by ~k/N (k directions, N pairs) and
    // by the pairs that sliding gains or loses at the image border (a 64x64 wall: 1-2 %). TUM
    // fr1/desk 29.8 -> 3.9 cm ATE, every other sequence of the suite unchanged
    // (docs/benchmarks.md, 2026-12-25).
    constexpr double kMaxResidualRatioToUnfreeze = 0.98;
    IcpConfig free = finest_icp_;
    free.freeze_degenerate = false;
    IcpResult unfrozen = AlignLineOfSight(model[0], scene[0], fine.T_scene_model, free);
    unfrozen.iterations += fine.iterations;
    if (unfrozen.converged && unfrozen.inliers >= fine.inliers &&
        unfrozen.rms_residual_m <= kMaxResidualRatioToUnfreeze * fine.rms_residual_m)
      return unfrozen;
    fine.iterations = unfrozen.iterations;
  }
  return fine;
}

int Tracker::AlignFromWideStarts(const Pyramid& pyramid, const Eigen::Isometry3d& T_world_start,
                                 int budget, IcpResult* best) const {
  // Shifted along and turned about each sensor axis by one and two steps either way: a step
  // from rest beyond the basin is a translation (sideways, forward) or a turn (a robot turning
  // on the spot), and the image alone does not say which. The single steps first, so that a
  // budget spent early has tried every axis.
  std::vector<Eigen::Isometry3d> offsets;
  for (const double steps : {1.0, -1.0, 2.0, -2.0})
    for (int axis = 0; axis < 3; ++axis) {
      Eigen::Isometry3d shift = Eigen::Isometry3d::Identity();
      shift.translation()[axis] = steps * config_.wide_start_shift_m;
      offsets.push_back(shift);
      offsets.push_back(TurnAbout(axis, steps * config_.wide_start_turn_rad));
    }
  int iterations = 0;
  const int first_inliers = best->inliers;
  for (const Eigen::Isometry3d& offset : offsets) {
    if (iterations >= budget) break;
    const IcpResult r =
        AlignPyramid(pyramid, *reference_,
                     Orthonormalized(T_world_reference_.inverse() * T_world_start * offset));
    iterations += r.iterations;
    if (!Healthy(r)) continue;
    if (r.inliers <= (1 + config_.wide_start_min_gain) * first_inliers) continue;
    if (r.inliers <= best->inliers) continue;
    *best = r;
  }
  return iterations;
}

bool Tracker::Healthy(const IcpResult& r) const {
  if (!r.converged) return false;
  if (!config_.recovery) return true;  // the paper: converged is tracked
  return PairsHealthy(r);
}

bool Tracker::RanOutWithHealthyPairs(const IcpResult& r) const {
  return !r.converged && PairsHealthy(r);
}

bool Tracker::PairsHealthy(const IcpResult& r) const {
  // With the ICP's own minimum count a frame without valid pixels stays lost (it was reported
  // tracked at the predicted pose, "recovered"). Until a frame was tracked there is no residual
  // to compare with, and none is judged.
  const double max_scale = typical_residual_scale_ > 0
                               ? config_.loss_max_residual_jump * typical_residual_scale_
                               : std::numeric_limits<double>::infinity();
  return core::PairsHealthy(r, config_.icp.min_inliers, config_.loss_min_inlier_ratio, max_scale,
                            config_.loss_max_degenerate_directions);
}

Tracker::PyramidPtr Tracker::AnchorReference(const PyramidPtr& frame,
                                             const std::vector<float>& finest_intensity,
                                             const Eigen::Isometry3d& T_world_sensor, int index) {
  PyramidPtr scene = frame;
  if (model_) {
    WaitForFusion();
    model_ = std::make_unique<TsdfVolume>(config_.tsdf);
    keyframe_renders_.clear();  // renders of the map before (MapSnapshot)
    Fuse(frame, T_world_sensor);
    scene = RenderModel(frame->front(), finest_intensity, T_world_sensor, index);
  }
  MakeScene(*scene);
  reference_ = scene;
  T_world_reference_ = T_world_sensor;
  reference_index_ = index;
  if (config_.recovery) recent_keyframes_.assign(1, {scene, T_world_sensor, index});
  return scene;
}

Eigen::Isometry3d Tracker::Predict(int64_t t_capture_ns) const {
  // The paper starts at the previous pose; the motion prior adds the last motion, scaled to the
  // new capture interval when that differs clearly from the last one (dropped frames).
  if (!config_.constant_velocity) return T_world_last_;
  const int64_t interval_ns = t_capture_ns - t_last_ns_;
  if (last_interval_ns_ > 0 && interval_ns > 0) {
    const double ratio = static_cast<double>(interval_ns) / static_cast<double>(last_interval_ns_);
    if (std::abs(ratio - 1) > kMinIntervalChange)
      return T_world_last_ * ExpSE3(std::min(ratio, kMaxIntervalRatio) * LogSE3(T_last_motion_));
  }
  return T_world_last_ * T_last_motion_;
}

PreparedFrame Tracker::Prepare(const RangeImage& frame) const {
  PreparedFrame prepared;
  prepared.t_capture_ns_ = frame.t_capture_ns;
  if (!camera_problem_.empty()) return prepared;  // Track() reports it untracked
  prepared.pyramid_ = std::make_shared<Pyramid>(
      BuildPyramid(frame, config_.model ? &prepared.finest_intensity_ : nullptr));
  return prepared;
}

TrackedFrame Tracker::Track(PreparedFrame prepared) {
  const int64_t t_capture_ns = prepared.t_capture_ns_;
  TrackedFrame out;
  out.index = frame_count_++;
  out.t_capture_ns = t_capture_ns;
  PyramidPtr pyramid = std::move(prepared.pyramid_);
  if (!pyramid) {  // camera_problem(): nothing was prepared
    out.T_world_sensor = T_world_last_;
    return out;
  }
  const int64_t interval_ns = frame_count_ > 1 ? t_capture_ns - t_last_ns_ : 0;

  if (!reference_) {
    // The first usable frame defines the world frame.
    out.T_world_sensor = T_world_last_;
    MakeScene(*pyramid);  // every normal, to count them
    out.tracked = pyramid->front().ValidNormalCount() >= config_.icp.min_inliers;
    if (out.tracked) {
      out.icp.converged = true;
      out.keyframe = true;
      AnchorReference(pyramid, prepared.finest_intensity_, T_world_last_, out.index);
    }
    reference_is_last_ = out.keyframe;
    levels_last_ = std::move(pyramid);
    t_last_ns_ = t_capture_ns;
    last_tracked_ = out.tracked;
    return out;
  }

  const Eigen::Isometry3d T_world_predicted = Predict(t_capture_ns);
  out.icp = AlignPyramid(*pyramid, *reference_,
                         Orthonormalized(T_world_reference_.inverse() * T_world_predicted));
  out.tracked = Healthy(out.icp);
  int attempts_iterations = out.icp.iterations;
  if (config_.continue_unconverged && RanOutWithHealthyPairs(out.icp)) {
    // Only a converged continuation is tracked: counting one still sliding after twice the
    // iterations as tracked took TUM fr1/desk from 2.7 to 53 cm ATE (frames 288-297 slid along a
    // direction the degeneracy freeze held), where recovery's re-alignments to other keyframes
    // found converged poses (docs/benchmarks.md, 2026-12-25).
    const IcpResult more = AlignPyramid(*pyramid, *reference_, out.icp.T_scene_model);
    attempts_iterations += more.iterations;
    out.continued = true;
    if (PairsHealthy(more)) {
      out.icp = more;
      out.tracked = Healthy(more);
    }
  }
  // What re-alignments (recovery, wide starts) may spend from here on.
  const int budget_end = attempts_iterations + std::max(0, config_.frame_iteration_budget);
  // The best estimate should the frame stay lost: the first alignment, if it paired enough.
  const IcpResult first = out.icp;
  if (!out.tracked && config_.keyframes && !reference_is_last_ && last_tracked_) {
    // The keyframe is too far behind: fall back to the previous frame, which overlaps more (not
    // when that frame was itself lost: its pose is only a prediction).
    MakeScene(*levels_last_);
    const IcpResult to_last = AlignPyramid(
        *pyramid, *levels_last_, Orthonormalized(T_world_last_.inverse() * T_world_predicted));
    attempts_iterations += to_last.iterations;
    if (Healthy(to_last)) {
      reference_ = levels_last_;
      T_world_reference_ = T_world_last_;
      reference_index_ = out.index - 1;
      out.icp = to_last;
      out.tracked = true;
    }
  }
  if (!out.tracked && config_.recovery) {
    // Lost: re-align to the recent keyframes, newest first, with a wider pairing distance at the
    // coarse levels (a larger basin), from the prediction, the newest pose, and that pose turned
    // by +-recovery_turn_rad and twice that about each sensor axis (a turn during dropped frames
    // is what the motion prior cannot know). Of the healthy results for a keyframe the one with
    // the most pairs wins: a wrong minimum pairs fewer.
    out.lost = true;
    // An alignment that ran out of iterations while its pairs agree within the noise (it slides
    // slowly along a weakly constrained direction) is usually right: a re-alignment must pair
    // more than it does to replace it (measured: 160x120 sideways at 90 cm/s, 88 % paired at
    // 1.0 sigma, not converged after 30 iterations; the best re-alignment paired 61 % and was
    // 23 cm off).
    const IcpResult unconverged = out.icp;
    const bool unconverged_plausible = RanOutWithHealthyPairs(unconverged);
    std::vector<Eigen::Isometry3d> starts = {T_world_predicted, T_world_last_};
    for (int axis = 0; axis < 3; ++axis)
      for (const double angle_rad : {config_.recovery_turn_rad, -config_.recovery_turn_rad,
                                     2 * config_.recovery_turn_rad, -2 * config_.recovery_turn_rad})
        starts.push_back(T_world_last_ * TurnAbout(axis, angle_rad));
    for (auto kf = recent_keyframes_.rbegin(); kf != recent_keyframes_.rend() && !out.tracked;
         ++kf) {
      for (const Eigen::Isometry3d& T_world_start : starts) {
        if (attempts_iterations >= budget_end) break;
        const IcpResult r = AlignPyramid(
            *pyramid, *kf->levels, Orthonormalized(kf->T_world_sensor.inverse() * T_world_start),
            config_.recovery_max_distance_scale);
        attempts_iterations += r.iterations;
        if (!Healthy(r) || (out.recovered && r.inliers <= out.icp.inliers)) continue;
        if (unconverged_plausible && r.inliers <= unconverged.inliers) continue;
        reference_ = kf->levels;
        T_world_reference_ = kf->T_world_sensor;
        reference_index_ = kf->index;
        out.icp = r;
        out.tracked = out.recovered = true;
      }
    }
    if (!out.tracked && unconverged_plausible) {
      // No re-alignment paired more: the first alignment stands (against the reference).
      out.icp = unconverged;
      out.tracked = out.recovered = true;
    }
  }
  if (out.tracked && config_.wide_starts) {
    // The start is only a guess when no motion is known (the second frame, or the first after a
    // lost one): a step from rest larger than the ICP's basin then converges near the start, with
    // fewer pairs but healthy (measured: 22.5 cm sideways at 64x64, 57 % paired instead of 71 %).
    // T_last_motion_ is exactly the identity then and only then (a measured motion, even of a
    // sensor standing still, never is); capture times do not enter, since frames without them
    // still carry a measured motion (with them unknown, every frame of the restore tests paid).
    const bool start_is_guess =
        !config_.constant_velocity || T_last_motion_.matrix() == Eigen::Matrix4d::Identity();
    const double inlier_ratio = InlierRatio(out.icp);
    if (start_is_guess || inlier_ratio < config_.wide_start_below_inlier_ratio ||
        inlier_ratio < config_.wide_start_below_inlier_drop * last_inlier_ratio_)
      attempts_iterations += AlignFromWideStarts(*pyramid, T_world_predicted,
                                                 budget_end - attempts_iterations, &out.icp);
  }
  if (!out.tracked && config_.recovery && first.samples >= config_.icp.min_inliers) {
    // Lost for good: re-anchored at the best estimate. (A frame without enough valid pixels
    // cannot be a reference: it stays at the prediction, and the next frame tries again.)
    out.reanchored = true;
    const bool first_paired = first.inliers >= config_.icp.min_inliers &&
                              first.inliers >= config_.loss_min_inlier_ratio * first.samples;
    out.icp = first;
    out.T_world_sensor = Orthonormalized(first_paired ? T_world_reference_ * first.T_scene_model
                                                      : T_world_predicted);
  }
  out.icp.iterations = attempts_iterations;
  // Composition multiplies rounding errors: without re-orthonormalising, R^T R drifts from I by
  // a factor ~3 per frame through the inverse-as-transpose of Isometry3d.
  if (!out.reanchored)
    out.T_world_sensor = Orthonormalized(out.tracked ? T_world_reference_ * out.icp.T_scene_model
                                                     : T_world_predicted);
  if (out.tracked && out.icp.residual_scale_sigmas > 0) {
    // A running mean over the last ~10 tracked frames: follows a scene's or a motion's residual
    // level, while one wrong minimum stands out against it.
    constexpr double kTypicalResidualGain = 0.1;
    typical_residual_scale_ =
        typical_residual_scale_ > 0
            ? typical_residual_scale_ +
                  kTypicalResidualGain * (out.icp.residual_scale_sigmas - typical_residual_scale_)
            : out.icp.residual_scale_sigmas;
  }

  T_last_motion_ =
      out.tracked ? T_world_last_.inverse() * out.T_world_sensor : Eigen::Isometry3d::Identity();
  last_interval_ns_ = out.tracked ? interval_ns : 0;
  last_tracked_ = out.tracked;
  last_inlier_ratio_ = out.tracked ? InlierRatio(out.icp) : 0.0;
  T_world_last_ = out.T_world_sensor;

  if (out.reanchored) {
    // The map and the older keyframes placed the frame nowhere healthy; fused into them at a
    // wrong pose it would spoil what the next frames align to. Alone in a new map, it lets them
    // track again, relative to the best estimate.
    out.keyframe = true;
    AnchorReference(pyramid, prepared.finest_intensity_, out.T_world_sensor, out.index);
  }
  if (out.tracked && model_) Fuse(pyramid, out.T_world_sensor);
  if (out.tracked) {
    bool new_reference = true;  // the paper: every frame is the next one's reference
    if (config_.keyframes) {
      const Eigen::Isometry3d T_ref_frame = out.icp.T_scene_model;
      const double inlier_ratio = InlierRatio(out.icp);
      new_reference = T_ref_frame.translation().norm() > config_.keyframe_translation_m ||
                      RotationAngle(T_ref_frame.linear()) > config_.keyframe_rotation_rad ||
                      inlier_ratio < config_.keyframe_min_inlier_ratio;
    }
    if (new_reference) {
      out.keyframe = true;
      const PyramidPtr scene = model_ ? RenderModel(pyramid->front(), prepared.finest_intensity_,
                                                    out.T_world_sensor, out.index)
                                      : pyramid;
      MakeScene(*scene);
      reference_ = scene;
      T_world_reference_ = out.T_world_sensor;
      reference_index_ = out.index;
      if (config_.recovery) {
        recent_keyframes_.push_back({scene, out.T_world_sensor, out.index});
        const size_t keep = KeptKeyframes();
        if (recent_keyframes_.size() > keep)
          recent_keyframes_.erase(recent_keyframes_.begin(),
                                  recent_keyframes_.end() - static_cast<ptrdiff_t>(keep));
      }
    }
  }
  reference_is_last_ = out.keyframe;
  levels_last_ = std::move(pyramid);
  t_last_ns_ = t_capture_ns;
  return out;
}

TrackerMotionState Tracker::MotionState() const {
  TrackerMotionState state;
  state.frames = frame_count_;
  state.T_world_reference = T_world_reference_;
  state.T_world_last = T_world_last_;
  state.T_last_motion = T_last_motion_;
  state.has_reference = reference_ != nullptr;
  state.reference_is_last = reference_is_last_;
  state.last_interval_ns = last_interval_ns_;
  state.last_tracked = last_tracked_;
  state.last_inlier_ratio = last_inlier_ratio_;
  state.typical_residual_scale = typical_residual_scale_;
  state.reference_index = reference_ ? reference_index_ : -1;
  state.rebuilt_at = rebuilt_at_;
  state.rebuilt_reference_index = rebuilt_reference_index_;
  state.rebuilt_reference_is_last = rebuilt_reference_is_last_;
  state.rebuilt_last_tracked = rebuilt_last_tracked_;
  state.T_world_rebuilt_reference = T_world_rebuilt_reference_;
  state.T_world_rebuilt_last = T_world_rebuilt_last_;
  return state;
}

bool Tracker::Restore(const TrackerMotionState& state, const RangeImage& reference,
                      const RangeImage& last, const TrackerHistory* history) {
  frame_count_ = state.frames;
  if (!camera_problem_.empty()) return false;  // Track() reports every frame untracked
  T_world_reference_ = state.T_world_reference;
  reference_index_ = state.reference_index;
  T_world_last_ = state.T_world_last;
  T_last_motion_ = state.T_last_motion;
  reference_is_last_ = state.reference_is_last;
  last_interval_ns_ = state.last_interval_ns;
  last_tracked_ = state.last_tracked;
  last_inlier_ratio_ = state.last_inlier_ratio;
  typical_residual_scale_ = state.typical_residual_scale;
  rebuilt_at_ = state.rebuilt_at;
  rebuilt_reference_index_ = state.rebuilt_reference_index;
  rebuilt_reference_is_last_ = state.rebuilt_reference_is_last;
  rebuilt_last_tracked_ = state.rebuilt_last_tracked;
  T_world_rebuilt_reference_ = state.T_world_rebuilt_reference;
  T_world_rebuilt_last_ = state.T_world_rebuilt_last;
  t_last_ns_ = last.t_capture_ns;
  std::vector<float> last_intensity;
  levels_last_ = std::make_shared<Pyramid>(BuildPyramid(last, model_ ? &last_intensity : nullptr));
  reference_.reset();
  recent_keyframes_.clear();
  keyframe_renders_.clear();
  restored_from_snapshot_ = 0;
  WaitForFusion();
  if (model_) model_ = std::make_unique<TsdfVolume>(config_.tsdf);
  if (!state.has_reference) return true;
  // Only the map and the recent keyframes need the frames before the stop.
  const bool needs_history = model_ || config_.recovery;
  if (needs_history && history && ReplayHistory(state, reference, *history)) return true;
  restored_from_snapshot_ = 0;  // a replay that failed after starting from it

  // Without a usable history: the map restarts from the two frames the state names.
  std::vector<float> reference_intensity;
  PyramidPtr reference_levels = state.reference_is_last
                                    ? levels_last_
                                    : std::make_shared<Pyramid>(BuildPyramid(
                                          reference, model_ ? &reference_intensity : nullptr));
  if (state.reference_is_last) reference_intensity = last_intensity;
  RebuildFromTwoFrames(std::move(reference_levels), reference_intensity, *levels_last_,
                       !state.reference_is_last && state.last_tracked, T_world_reference_,
                       T_world_last_, reference_index_);
  if (!needs_history) return true;
  // Noted in the state, so that a later restore rebuilds the same map from here.
  rebuilt_at_ = state.frames;
  rebuilt_reference_index_ = state.reference_index;
  rebuilt_reference_is_last_ = state.reference_is_last;
  rebuilt_last_tracked_ = state.last_tracked;
  T_world_rebuilt_reference_ = T_world_reference_;
  T_world_rebuilt_last_ = T_world_last_;
  return false;
}

void Tracker::RebuildFromTwoFrames(PyramidPtr reference_levels,
                                   const std::vector<float>& reference_intensity,
                                   const Pyramid& last_levels, bool fuse_last,
                                   const Eigen::Isometry3d& T_world_reference,
                                   const Eigen::Isometry3d& T_world_last, int reference_index) {
  recent_keyframes_.clear();
  keyframe_renders_.clear();  // no snapshots from a rebuilt map (MapSnapshot)
  reference_ = std::move(reference_levels);
  if (model_) {
    model_ = std::make_unique<TsdfVolume>(config_.tsdf);
    model_->Integrate(reference_->front().range_m, cameras_[0], T_world_reference);
    if (fuse_last) model_->Integrate(last_levels.front().range_m, cameras_[0], T_world_last);
    reference_ = RenderModel(reference_->front(), reference_intensity, T_world_reference);
  }
  MakeScene(*reference_);
  // Older keyframes: recovery restarts from the reference alone.
  if (config_.recovery)
    recent_keyframes_.push_back({reference_, T_world_reference, reference_index});
}

bool Tracker::ReplayRebuild(const TrackerMotionState& state, const TrackerHistory& history,
                            std::vector<Keyframe>* keyframes) {
  const int newest = state.rebuilt_at - 1;
  const bool is_last = state.rebuilt_reference_is_last;
  auto load = [&](int index, RangeImage* frame) {
    TrackedFrame ignored;  // the poses are the state's
    return (history.load_frame ? history.load_frame(index, frame)
                               : history.load(index, frame, &ignored)) &&
           frame->width == input_camera_.width && frame->height == input_camera_.height;
  };
  RangeImage reference, last;
  if (state.rebuilt_reference_index < 0 || state.rebuilt_reference_index > newest ||
      is_last != (state.rebuilt_reference_index == newest) || !load(newest, &last) ||
      (!is_last && !load(state.rebuilt_reference_index, &reference)))
    return false;
  std::vector<float> last_intensity, reference_intensity;
  const PyramidPtr last_levels =
      std::make_shared<Pyramid>(BuildPyramid(last, model_ ? &last_intensity : nullptr));
  PyramidPtr reference_levels = is_last ? last_levels
                                        : std::make_shared<Pyramid>(BuildPyramid(
                                              reference, model_ ? &reference_intensity : nullptr));
  if (is_last) reference_intensity = last_intensity;
  RebuildFromTwoFrames(std::move(reference_levels), reference_intensity, *last_levels,
                       !is_last && state.rebuilt_last_tracked, state.T_world_rebuilt_reference,
                       state.T_world_rebuilt_last, state.rebuilt_reference_index);
  keyframes->push_back(
      {reference_, state.T_world_rebuilt_reference, state.rebuilt_reference_index});
  reference_.reset();  // chosen among the keyframes, like any other
  return true;
}

bool Tracker::SnapshotFits(const TrackerMapSnapshot& snapshot, const TrackerMotionState& state,
                           const std::vector<int>& wanted) const {
  // Taken by this tracker's configuration on the way to `state`: no rebuild since, and every
  // keyframe the restore needs from before it, at the size this tracker renders.
  if (state.rebuilt_at != 0 || snapshot.frames <= 0 || snapshot.frames > state.frames) return false;
  for (const int index : wanted) {
    if (index >= snapshot.frames) break;
    const TrackerMapSnapshot::Keyframe* kf = SnapshotKeyframe(snapshot, index);
    if (!kf || kf->rendered.width != cameras_[0].width ||
        kf->rendered.height != cameras_[0].height ||
        kf->rendered.range_m.size() != static_cast<size_t>(cameras_[0].PixelCount()) ||
        (!kf->rendered.intensity.empty() &&
         kf->rendered.intensity.size() != kf->rendered.range_m.size()))
      return false;
  }
  return true;
}

bool Tracker::ReplayHistory(const TrackerMotionState& state, const RangeImage& reference,
                            const TrackerHistory& history) {
  if (!history.load) return false;
  // The keyframes Track() would still hold: the newest (the reference, unless a fallback or a
  // recovery moved it) and, with recovery, the ones before it.
  const size_t keep = KeptKeyframes();
  // An earlier restore rebuilt the map from two frames at `start`: the frames before were never
  // fused into the map the tracker went on with, nor were their keyframes kept.
  const int start = state.rebuilt_at;
  if (start < 0 || start > state.frames) return false;
  std::vector<int> wanted;
  for (const int index : history.keyframes)
    if (index >= start && index < state.frames) wanted.push_back(index);
  if (wanted.empty() && start == 0) return false;
  if (wanted.size() > keep)
    wanted.erase(wanted.begin(), wanted.end() - static_cast<ptrdiff_t>(keep));

  std::vector<Keyframe> keyframes;
  RangeImage frame, scratch;
  TrackedFrame outcome;
  if (start > 0 && !ReplayRebuild(state, history, &keyframes)) return false;
  size_t next_wanted = 0;
  // With the map every frame is fused again, in order; without it only the keyframes are needed.
  int first = model_ ? start : wanted.empty() ? state.frames : wanted.front();
  if (const TrackerMapSnapshot* snapshot = history.snapshot;
      model_ && snapshot && SnapshotFits(*snapshot, state, wanted) &&
      model_->SetState(snapshot->map)) {
    // The map after snapshot->frames frames, and the keyframes before it as rendered then.
    for (; next_wanted < wanted.size() && wanted[next_wanted] < snapshot->frames; ++next_wanted) {
      const TrackerMapSnapshot::Keyframe& kf = *SnapshotKeyframe(*snapshot, wanted[next_wanted]);
      PyramidPtr scene = SceneFromRender(kf.rendered);
      MakeScene(*scene);
      keyframes.push_back({scene, kf.T_world_sensor, kf.index});
      RememberRender(kf);
    }
    first = snapshot->frames;
    restored_from_snapshot_ = snapshot->frames;
  }
  for (int index = first; index < state.frames; ++index) {
    const bool is_wanted = next_wanted < wanted.size() && wanted[next_wanted] == index;
    if (!model_ && !is_wanted) continue;
    outcome = TrackedFrame{};
    if (!history.load(index, &frame, &outcome)) return false;
    if (frame.width != input_camera_.width || frame.height != input_camera_.height) return false;
    // A keyframe that was not tracked was re-anchored: the map and the keyframes restart there.
    const bool reanchored = outcome.keyframe && !outcome.tracked;
    if (is_wanted && !outcome.keyframe) return false;
    if (model_ && reanchored) {
      model_ = std::make_unique<TsdfVolume>(config_.tsdf);
      keyframe_renders_.clear();
    }
    if (model_ && (outcome.tracked || reanchored))
      model_->Integrate(FinestImage(frame, &scratch).range_m, cameras_[0], outcome.T_world_sensor);
    if (!is_wanted) continue;
    ++next_wanted;
    if (reanchored) keyframes.clear();
    std::vector<float> intensity;
    PyramidPtr scene = std::make_shared<Pyramid>(
        BuildPyramid(frame, model_ ? &intensity : nullptr, /*as_scene=*/!model_));
    if (model_) scene = RenderModel(scene->front(), intensity, outcome.T_world_sensor, index);
    MakeScene(*scene);
    keyframes.push_back({scene, outcome.T_world_sensor, index});
  }
  if (next_wanted != wanted.size()) return false;
  if (keyframes.size() > keep)
    keyframes.erase(keyframes.begin(), keyframes.end() - static_cast<ptrdiff_t>(keep));
  // The reference is one of these keyframes (the newest, or an older one a recovery went back
  // to), or the raw frame before the one that fell back to it (not a keyframe: Track() aligned
  // to that frame's own pyramid, which `reference` is).
  for (auto kf = keyframes.rbegin(); kf != keyframes.rend(); ++kf)
    if (kf->index == state.reference_index &&
        kf->T_world_sensor.matrix() == state.T_world_reference.matrix()) {
      reference_ = kf->levels;
      break;
    }
  const bool reference_is_keyframe = std::find(history.keyframes.begin(), history.keyframes.end(),
                                               state.reference_index) != history.keyframes.end();
  if (!reference_ && !reference_is_keyframe && !state.reference_is_last &&
      state.reference_index >= 0 && state.reference_index < state.frames &&
      reference.width == input_camera_.width && reference.height == input_camera_.height) {
    reference_ = std::make_shared<Pyramid>(BuildPyramid(reference, nullptr, /*as_scene=*/true));
    MakeScene(*reference_);
  }
  if (!reference_) return false;
  if (state.reference_is_last && keyframes.back().levels != reference_) return false;
  if (config_.recovery) recent_keyframes_ = std::move(keyframes);
  return true;
}

}  // namespace sightline::core
