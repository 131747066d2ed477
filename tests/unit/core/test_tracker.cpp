// The tracker's improvements beyond the paper on simulated sequences with known truth: the
// degeneracy freeze in front of a flat wall, fast sideways motion, recovery after dropped
// frames, wide starts for a large step from rest, frame-to-model tracking. Each test also runs with
// its feature switched off and requires that to be worse.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <tuple>
#include <vector>

#include "core/cubic_spline.hpp"
#include "core/map_refinement.hpp"
#include "core/range_correction.hpp"
#include "core/sim/dp200_noise_model.hpp"
#include "core/sim/dp200_simulator.hpp"
#include "core/sim/scenes.hpp"
#include "core/sim/sim_trajectories.hpp"
#include "core/tracker.hpp"
#include "core/trajectory_metrics.hpp"
#include "test_cameras.hpp"

namespace sightline::core {
namespace {

struct SequenceRun {
  std::vector<TrackedFrame> frames;
  Trajectory truth, estimate;
  int untracked = 0, lost = 0, recovered = 0;
  double max_translation_error_m = 0;  // over tracked frames, world frame = first frame's
};

// Captures `truth` in `scene` (DP200, `exposure`, noise seeded unless `with_noise` is false,
// range-corrected as the robot does), stamps frames with the truth's times and tracks them.
// Frames listed in `dropped` are never captured, as if the link lost them.
SequenceRun TrackSequence(const sim::Scene& scene, const Trajectory& truth,
                          const TrackerConfig& config, uint64_t seed,
                          const std::vector<int>& dropped = {}, double exposure = 3.0,
                          const CameraModel& camera = sim::Dp200Config{}.camera,
                          bool with_noise = true) {
  sim::Dp200Config sensor;
  sensor.camera = camera;
  sensor.exposure = exposure;
  sensor.seed = seed;
  sensor.with_noise = with_noise;
  if (!with_noise) sensor.noise.bias_of_intensity = CubicSpline();  // none added, none removed
  sim::Dp200Simulator dp200(sensor);
  Tracker tracker(sensor.camera, sensor.noise, config);
  SequenceRun run;
  const Eigen::Isometry3d T_first = truth.front().T_world_sensor;
  for (size_t i = 0; i < truth.size(); ++i) {
    if (std::find(dropped.begin(), dropped.end(), static_cast<int>(i)) != dropped.end()) continue;
    RangeImage frame =
        CorrectRange(dp200.Capture(scene, truth[i].T_world_sensor), sensor.noise).image;
    frame.t_capture_ns = static_cast<int64_t>(std::llround(truth[i].t_s * 1e9));
    const TrackedFrame f = tracker.Track(frame);
    run.frames.push_back(f);
    run.untracked += f.tracked ? 0 : 1;
    run.lost += f.lost ? 1 : 0;
    run.recovered += f.recovered ? 1 : 0;
    const Eigen::Isometry3d T_true = T_first.inverse() * truth[i].T_world_sensor;
    if (f.tracked)
      run.max_translation_error_m =
          std::max(run.max_translation_error_m,
                   (f.T_world_sensor.translation() - T_true.translation()).norm());
    run.truth.push_back({truth[i].t_s, T_true});
    run.estimate.push_back({truth[i].t_s, f.T_world_sensor});
  }
  return run;
}

// The range-corrected DP200 frame of `scene` at `pose`, stamped with its time.
RangeImage CaptureAt(sim::Dp200Simulator& dp200, const sim::Scene& scene, const StampedPose& pose,
                     const NoiseModel& noise) {
  RangeImage frame = CorrectRange(dp200.Capture(scene, pose.T_world_sensor), noise).image;
  frame.t_capture_ns = static_cast<int64_t>(std::llround(pose.t_s * 1e9));
  return frame;
}

double Ate(const SequenceRun& run) {
  const TrajectoryEvaluation eval = EvaluateTrajectory(run.truth, run.estimate);
  EXPECT_TRUE(eval.ok()) << eval.error;
  return eval.errors.ate_rmse_m;
}

// Sideways (x) from x0_m, the step growing by accel_step_m every frame: a robot speeding up.
Trajectory AcceleratingSideways(double x0_m, double accel_step_m, int frames, double rate_hz) {
  Trajectory t;
  double x = x0_m, step = 0;
  for (int k = 0; k < frames; ++k) {
    StampedPose p;
    p.t_s = k / rate_hz;
    p.T_world_sensor.translation() = Eigen::Vector3d(x, 0, 0);
    t.push_back(p);
    step += accel_step_m;
    x += step;
  }
  return t;
}

TEST(Tracker, MaxWidthTracksTheHalvedImage) {
  // A 128x128 sensor tracked with max_width_px = 64: the ICP runs on the image halved once, and
  // still follows a 2 cm/frame sideways run.
  const sim::Scene room = sim::FurnishedRoom(/*seed=*/7);
  sim::Dp200Config sensor;
  sensor.exposure = 3.0;
  sensor.seed = 6;
  sensor.camera.width = sensor.camera.height = 128;
  sensor.camera.fx = sensor.camera.fy = 2 * sensor.camera.fx;
  sensor.camera.cx = sensor.camera.cy = 63.5;
  sim::Dp200Simulator dp200(sensor);
  TrackerConfig config = DefaultTrackerConfig();
  config.max_width_px = 64;
  Tracker tracker(sensor.camera, sensor.noise, config);
  const Trajectory truth = sim::LateralTrajectory(/*step_m=*/0.02, /*frames=*/10);
  for (const StampedPose& pose : truth) {
    const TrackedFrame f =
        tracker.Track(CorrectRange(dp200.Capture(room, pose.T_world_sensor), sensor.noise).image);
    ASSERT_TRUE(f.tracked) << f.index;
    // 64x64 tracking noise accumulates ~1 mm per frame over 9 steps.
    EXPECT_LT((f.T_world_sensor.translation() - pose.T_world_sensor.translation()).norm(), 0.01);
  }
  EXPECT_EQ(tracker.LastSurface().width(), 64);
  EXPECT_EQ(tracker.camera().width, 128);
}

TEST(Tracker, TheSampleBudgetCountsTheSensorsPixels) {
  // The default budget, 19200 sensor pixels, at the finest tracked level: a 640x480 frame is
  // halved to 320x240, whose pixels average four each, so 4800 of them; a 160x120 frame is not
  // halved and keeps every pixel (4800 of them lost half the accuracy in motion).
  const TrackerConfig config = DefaultTrackerConfig();
  EXPECT_EQ(TrackedHalvings(config, test::SmallCamera(640, 480)), 1);
  EXPECT_EQ(TrackedHalvings(config, test::SmallCamera(1280, 960)), 2);
  EXPECT_EQ(TrackedHalvings(config, test::SmallCamera(160, 120)), 0);
  EXPECT_EQ(FinestIcpConfig(config, test::SmallCamera(640, 480), KinectDepthNoise()).max_samples,
            4800);
  EXPECT_EQ(FinestIcpConfig(config, test::SmallCamera(1280, 960), KinectDepthNoise()).max_samples,
            1200);
  EXPECT_EQ(FinestIcpConfig(config, test::SmallCamera(160, 120), KinectDepthNoise()).max_samples,
            19200);
  EXPECT_EQ(FinestIcpConfig(PaperTrackerConfig(), test::SmallCamera(640, 480), KinectDepthNoise())
                .max_samples,
            0);
  // The refinement runs at the tracked width with twice the finest budget.
  EXPECT_EQ(MapRefinementConfigFor(config, test::SmallCamera(640, 480), KinectDepthNoise())
                .icp.max_samples,
            9600);

  // What the ICP then samples of a frame of the room, by sensor size.
  const sim::Scene room = sim::FurnishedRoom(/*seed=*/7);
  for (const auto& [width, height, max_samples] :
       {std::tuple{160, 120, 160 * 120}, std::tuple{320, 240, 4800}}) {
    sim::Dp200Config sensor;
    sensor.exposure = 3.0;
    sensor.seed = 4;
    sensor.camera = test::SmallCamera(width, height);
    TrackerConfig halving = config;
    halving.max_width_px = 160;  // the 320x240 sensor is tracked at 160x120 too
    Tracker tracker(sensor.camera, sensor.noise, halving);
    sim::Dp200Simulator dp200(sensor);
    TrackedFrame f;
    for (const StampedPose& pose : sim::LateralTrajectory(/*step_m=*/0.02, /*frames=*/3))
      f = tracker.Track(CorrectRange(dp200.Capture(room, pose.T_world_sensor), sensor.noise).image);
    ASSERT_TRUE(f.tracked) << width;
    EXPECT_EQ(tracker.LastSurface().width(), 160);
    // Samples are the grid's pixels with a normal and a sigma: most of them, never more.
    EXPECT_LE(f.icp.samples, max_samples) << width;
    EXPECT_GT(f.icp.samples, max_samples / 2) << width;
  }
}

TEST(Tracker, EachPairsSigmaAcrossTheSurfaceFollowsTheNoiseModel) {
  // A depth camera's sigma(z) is along the line of sight: projected onto the normal, down to the
  // steepest incidence kept as surface (80 deg). A time-of-flight model's sigma stays as it is.
  const CameraModel vga = test::SmallCamera(640, 480);
  const double steepest = std::cos(80 * M_PI / 180);
  const TrackerConfig config = DefaultTrackerConfig();
  EXPECT_NEAR(FinestIcpConfig(config, vga, KinectDepthNoise()).min_incidence_cos, steepest, 1e-12);
  EXPECT_EQ(FinestIcpConfig(config, vga, sim::Dp200NoiseModel()).min_incidence_cos, 1.0);
  EXPECT_NEAR(MapRefinementConfigFor(config, vga, KinectDepthNoise()).icp.min_incidence_cos,
              steepest, 1e-12);
  EXPECT_EQ(FinestIcpConfig(PaperTrackerConfig(), vga, KinectDepthNoise()).min_incidence_cos, 1.0);
  TrackerConfig fixed =
      config;  // tuning {incidence_sigma_from_noise: false, min_incidence_cos: 0.5}
  fixed.incidence_sigma_from_noise = false;
  fixed.icp.min_incidence_cos = 0.5;
  EXPECT_EQ(FinestIcpConfig(fixed, vga, KinectDepthNoise()).min_incidence_cos, 0.5);
  EXPECT_EQ(FinestIcpConfig(fixed, vga, sim::Dp200NoiseModel()).min_incidence_cos, 0.5);
}

TEST(Tracker, FlatWallDoesNotDriftAlongTheWallBeyondThePrior) {
  // Driving straight at a wall (1.2 m -> 1.0 m, 1 cm per frame): the wall fixes depth and two
  // tilts; sideways translation and the roll about its normal are free. With the freeze those
  // follow the motion prior, which has nothing sideways; without it the normals' noise moves them.
  const sim::Scene wall = sim::FlatWall(/*distance_m=*/1.2);
  const Trajectory truth = sim::ForwardTrajectory(/*step_m=*/0.01, /*frames=*/21);
  TrackerConfig with_freeze = DefaultTrackerConfig();
  TrackerConfig without = with_freeze;
  without.icp.freeze_degenerate = false;
  // Exposure 1: the wall at 1.0-1.2 m returns intensity 170-250, inside the valid window.
  const SequenceRun frozen = TrackSequence(wall, truth, with_freeze, /*seed=*/3, {}, 1.0);
  const SequenceRun free = TrackSequence(wall, truth, without, /*seed=*/3, {}, 1.0);
  auto max_sideways = [](const SequenceRun& r) {
    double m = 0;
    for (const TrackedFrame& f : r.frames)
      m = std::max(m, f.T_world_sensor.translation().head<2>().norm());
    return m;
  };
  auto max_roll = [](const SequenceRun& r) {
    double m = 0;
    for (const TrackedFrame& f : r.frames)
      m = std::max(m, std::abs(LogSO3(f.T_world_sensor.linear()).z()));
    return m;
  };
  std::printf(
      "wall: sideways drift frozen %.2f mm, free %.2f mm; roll frozen %.4f deg, free %.4f deg\n",
      1000 * max_sideways(frozen), 1000 * max_sideways(free), max_roll(frozen) * 180 / M_PI,
      max_roll(free) * 180 / M_PI);
  EXPECT_EQ(frozen.untracked, 0);
  for (size_t k = 1; k < frozen.frames.size(); ++k) {
    // The degeneracy travels with each pose, and a single plane is not a tracking loss.
    EXPECT_EQ(frozen.frames[k].icp.degeneracy.degenerate_directions, 3) << "frame " << k;
    EXPECT_FALSE(frozen.frames[k].lost) << "frame " << k;
    // Depth is still measured: within 2 mm (a 64x64 plane's depth noise averages to ~0.1 mm per
    // frame; bias correction leaves ~1 mm).
    EXPECT_NEAR(frozen.frames[k].T_world_sensor.translation().z(),
                frozen.truth[k].T_world_sensor.translation().z(), 0.002);
  }
  // The subspace is estimated from noisy normals, so a little leaks in: 1 mm over 20 frames.
  EXPECT_LT(max_sideways(frozen), 0.001);
  EXPECT_GT(max_sideways(free), 2 * max_sideways(frozen));
}

TEST(Tracker, FastSidewaysSequenceThePaperLosesIsTracked) {
  // Speeding up sideways by 1.5 cm per frame to 22.5 cm per frame (150 cm/s at 150 ms, the
  // issue's target; the paper measured 30 cm/s), 15 frames across the room.
  const sim::Scene room = sim::FurnishedRoom(/*seed=*/7);
  const Trajectory truth = AcceleratingSideways(/*x0_m=*/-1.2, /*accel_step_m=*/0.015,
                                                /*frames=*/15, /*rate_hz=*/1 / 0.15);
  TrackerConfig no_prior = DefaultTrackerConfig();
  no_prior.constant_velocity = false;
  const SequenceRun best = TrackSequence(room, truth, DefaultTrackerConfig(), /*seed=*/4);
  const SequenceRun paper = TrackSequence(room, truth, PaperTrackerConfig(), /*seed=*/4);
  const SequenceRun without_prior = TrackSequence(room, truth, no_prior, /*seed=*/4);
  for (const auto& [name, r] : {std::pair{"default", &best}, std::pair{"paper", &paper},
                                std::pair{"default without prior", &without_prior}})
    std::printf("fast sideways, %-22s: %d untracked, max error %.1f mm, ATE %.1f mm\n", name,
                r->untracked, 1000 * r->max_translation_error_m, 1000 * Ate(*r));
  EXPECT_EQ(best.untracked, 0);
  // Each step is predicted to within the 1.5 cm acceleration; what remains is noise, 1-2 mm per
  // frame, accumulated over 2.4 m: 3 cm.
  EXPECT_LT(best.max_translation_error_m, 0.03);
  // Lost = a frame not tracked, or a pose off by more than 10 cm.
  auto lost = [](const SequenceRun& r) {
    return r.untracked > 0 || r.max_translation_error_m > 0.10;
  };
  EXPECT_TRUE(lost(paper));
  EXPECT_TRUE(lost(without_prior));
}

TEST(Tracker, AFrameWithoutValidPixelsIsLostNotTracked) {
  // A sensor blinded (saturated by a wall at a few centimetres, or covered) returns no valid
  // pixel. Such a frame has no samples, and was reported tracked at the predicted pose
  // ("recovered"): the corridor's robot run drove into a wall with 70 such frames.
  const sim::Scene room = sim::FurnishedRoom(/*seed=*/7);
  const Trajectory truth = sim::ForwardTrajectory(/*step_m=*/0.02, /*frames=*/6);
  sim::Dp200Config sensor;
  sim::Dp200Simulator dp200(sensor);
  Tracker tracker(sensor.camera, sensor.noise, DefaultTrackerConfig());
  for (size_t i = 0; i < truth.size(); ++i) {
    RangeImage frame = CaptureAt(dp200, room, truth[i], sensor.noise);
    const bool blind = i == 3 || i == 4;
    if (blind) std::fill(frame.range_m.begin(), frame.range_m.end(), kInvalidRange);
    const TrackedFrame f = tracker.Track(frame);
    EXPECT_EQ(f.tracked, !blind) << "frame " << i;
    EXPECT_FALSE(f.recovered) << "frame " << i;
    if (blind) {
      EXPECT_TRUE(f.lost) << "frame " << i;
    }
    if (i == 5) {  // back from the last tracked pose (frame 2), three steps on
      EXPECT_NEAR((f.T_world_sensor.translation() - Eigen::Vector3d(0, 0, 0.10)).norm(), 0, 0.01);
    }
  }
}

TEST(Tracker, ACameraItCannotHandleIsRefusedNotACrash) {
  // Issue 32's probe: a session with fx = 1e12 crashed the server at its second frame, when the
  // association cast pixel coordinates beyond int's range into an index. Frames rendered with a
  // sane camera are handed to trackers whose camera is absurd: each frame is reported untracked.
  const sim::Scene room = sim::FurnishedRoom(/*seed=*/7);
  const Trajectory truth = sim::ForwardTrajectory(/*step_m=*/0.02, /*frames=*/3);
  sim::Dp200Config sensor;
  sim::Dp200Simulator dp200(sensor);
  for (auto edit : {+[](CameraModel& c) { c.fx = 1e12; }, +[](CameraModel& c) { c.fx = 1e308; },
                    +[](CameraModel& c) { c.cx = -1e12; }, +[](CameraModel& c) { c.cy = 1e20; }}) {
    CameraModel camera = sensor.camera;
    edit(camera);
    EXPECT_FALSE(CameraProblem(camera).empty());
    Tracker tracker(camera, sensor.noise, DefaultTrackerConfig());
    EXPECT_EQ(tracker.camera_problem(), CameraProblem(camera));
    for (const StampedPose& pose : truth) {
      const TrackedFrame f =
          tracker.Track(CorrectRange(dp200.Capture(room, pose.T_world_sensor), sensor.noise).image);
      EXPECT_FALSE(f.tracked);
    }
  }
  EXPECT_EQ(CameraProblem(sensor.camera), "");
}

TEST(LineOfSight, PixelCoordinatesBeyondIntsRangeFindNoMatch) {
  // The association itself: a point that projects to u = 1e12 (a camera no validation would
  // pass) has no match, where the cast to int once read outside the scene's arrays.
  const sim::Scene room = sim::FurnishedRoom(/*seed=*/7);
  sim::Dp200Config sensor;
  sim::Dp200Simulator dp200(sensor);
  const RangeImage image =
      CorrectRange(dp200.Capture(room, Eigen::Isometry3d::Identity()), sensor.noise).image;
  SurfaceFrame scene = PrepareSurface(image, sensor.camera, sensor.noise, SurfaceConfig{});
  scene.planes = TrianglePlanes(scene);
  scene.camera.fx = 1e12;
  scene.camera.cx = 1e12;
  EXPECT_FALSE(IntersectLineOfSight(scene, Eigen::Vector3f(0.1f, 0.1f, 1.0f)));
  scene.camera.cx = -1e12;
  EXPECT_FALSE(IntersectLineOfSight(scene, Eigen::Vector3f(0.1f, 0.1f, 1.0f)));
}

// The sensor's noise model with every sigma scaled by `factor` (a model that is wrong).
NoiseModel ScaledSigma(NoiseModel noise, double factor) {
  std::vector<double> ys = noise.sigma_of_intensity.ys();
  for (double& y : ys) y *= factor;
  noise.sigma_of_intensity = CubicSpline(noise.sigma_of_intensity.xs(), ys);
  return noise;
}

TEST(Tracker, AHealthyAlignmentWithResidualsAboveTheNoiseModelIsTracked) {
  // A real sensor's residuals exceed its noise model by a factor of its own (TUM fr1/desk: 2-4x,
  // where a fixed bound of 4 model sigmas called every frame from 112 on lost, for good). Here
  // the tracker is told a sigma 10x smaller than the simulator's: the residuals are many model
  // sigmas, and every frame still tracks, judged against the sequence's own residual level.
  const sim::Scene room = sim::FurnishedRoom(/*seed=*/7);
  const Trajectory truth = sim::LateralTrajectory(/*step_m=*/0.02, /*frames=*/12);
  sim::Dp200Config sensor;
  sim::Dp200Simulator dp200(sensor);
  Tracker tracker(sensor.camera, ScaledSigma(sensor.noise, 0.1), DefaultTrackerConfig());
  const Eigen::Isometry3d T_first = truth.front().T_world_sensor;
  for (size_t i = 0; i < truth.size(); ++i) {
    RangeImage frame = CaptureAt(dp200, room, truth[i], sensor.noise);
    const TrackedFrame f = tracker.Track(frame);
    EXPECT_TRUE(f.tracked) << "frame " << i;
    EXPECT_FALSE(f.lost) << "frame " << i;
    if (i > 0) {
      EXPECT_GT(f.icp.rms_residual_sigmas, 4) << "frame " << i;  // the old bound
    }
    const Eigen::Vector3d true_t = (T_first.inverse() * truth[i].T_world_sensor).translation();
    EXPECT_LT((f.T_world_sensor.translation() - true_t).norm(), 0.02) << "frame " << i;
  }
}

TEST(Tracker, AFrameNoAlignmentPlacesReanchorsAndTheNextFramesTrack) {
  // A kidnapped sensor: from frame 6 on it sees another place (a wall 3 m ahead, where the room
  // had surfaces within 1-2 m) and moves on towards it. Frame 6 pairs nothing the tracker holds
  // (no pair within the ICP's 10 cm, from any start recovery tries): it is lost and re-anchored (a
  // new reference and map at the best estimate), and the frames after it track against it,
  // with their motion relative to it right. Without the re-anchor every later frame was lost
  // against the room's keyframes. Each frame's re-alignments stay within the budget.
  const sim::Scene room = sim::FurnishedRoom(/*seed=*/7);
  const sim::Scene far_wall = sim::FlatWall(/*distance_m=*/3.0);
  const Trajectory truth = sim::ForwardTrajectory(/*step_m=*/0.02, /*frames=*/12);
  sim::Dp200Config sensor;
  sim::Dp200Simulator dp200(sensor);
  const TrackerConfig config = DefaultTrackerConfig();
  Tracker tracker(sensor.camera, sensor.noise, config);
  std::vector<TrackedFrame> frames;
  for (size_t i = 0; i < truth.size(); ++i) {
    frames.push_back(
        tracker.Track(CaptureAt(dp200, i < 6 ? room : far_wall, truth[i], sensor.noise)));
    // First alignment and continuation (each at most 30 + 2 x 15 iterations), the budget, and
    // the one alignment that may start just under it.
    EXPECT_LE(frames.back().icp.iterations, 2 * 60 + config.frame_iteration_budget + 60);
  }
  for (int i = 0; i < 6; ++i) EXPECT_TRUE(frames[i].tracked) << "frame " << i;
  EXPECT_TRUE(frames[6].lost);
  EXPECT_TRUE(frames[6].reanchored);
  EXPECT_TRUE(frames[6].keyframe);
  EXPECT_FALSE(frames[6].tracked);
  for (size_t i = 7; i < truth.size(); ++i) {
    EXPECT_TRUE(frames[i].tracked) << "frame " << i;
    EXPECT_FALSE(frames[i].lost) << "frame " << i;
    const Eigen::Isometry3d true_motion =
        truth[6].T_world_sensor.inverse() * truth[i].T_world_sensor;
    const Eigen::Isometry3d motion = frames[6].T_world_sensor.inverse() * frames[i].T_world_sensor;
    EXPECT_LT((motion.translation() - true_motion.translation()).norm(), 0.01) << "frame " << i;
  }
}

TEST(Tracker, TimestampsThatJumpOrGoBackAndNearlyEmptyFramesNeitherCrashNorStick) {
  // Bad input from a real link: a capture time that goes backwards (frame 4), one that jumps
  // 100 s ahead (frame 7), a frame with a handful of valid pixels (frame 9), one with none
  // (frame 10). Each is tracked or reported lost, and the frames after them track again.
  const sim::Scene room = sim::FurnishedRoom(/*seed=*/7);
  const Trajectory truth = sim::LateralTrajectory(/*step_m=*/0.01, /*frames=*/15);
  sim::Dp200Config sensor;
  sim::Dp200Simulator dp200(sensor);
  Tracker tracker(sensor.camera, sensor.noise, DefaultTrackerConfig());
  for (size_t i = 0; i < truth.size(); ++i) {
    RangeImage frame = CaptureAt(dp200, room, truth[i], sensor.noise);
    if (i == 4) frame.t_capture_ns -= 2'000'000'000;
    if (i >= 7) frame.t_capture_ns += 100'000'000'000;
    if (i == 9)
      for (size_t k = 0; k < frame.range_m.size(); ++k)
        if (k % 409 != 0) frame.range_m[k] = kInvalidRange;  // 10 of 4096 left
    if (i == 10) std::fill(frame.range_m.begin(), frame.range_m.end(), kInvalidRange);
    const TrackedFrame f = tracker.Track(frame);
    EXPECT_TRUE(f.T_world_sensor.matrix().allFinite()) << "frame " << i;
    if (i == 9 || i == 10) {
      EXPECT_FALSE(f.tracked) << "frame " << i;
      EXPECT_TRUE(f.lost) << "frame " << i;
    }
    if (i >= 12) {
      EXPECT_TRUE(f.tracked) << "frame " << i;
    }
  }
}

TEST(Tracker, DroppedFramesSequenceRecovers) {
  // The robot run with six frames lost by the link while the robot starts its first turn (truth
  // frames 40-45): the next frame arrives 21 deg turned, against a prior that says "standing".
  const sim::Scene room = sim::FurnishedRoom(/*seed=*/7);
  const std::vector<int> dropped = {40, 41, 42, 43, 44, 45};
  TrackerConfig no_recovery = DefaultTrackerConfig();
  no_recovery.recovery = false;
  const SequenceRun best =
      TrackSequence(room, sim::RobotRunTrajectory(), DefaultTrackerConfig(), /*seed=*/2, dropped);
  const SequenceRun without =
      TrackSequence(room, sim::RobotRunTrajectory(), no_recovery, /*seed=*/2, dropped);
  for (const auto& [name, r] :
       {std::pair{"default", &best}, std::pair{"default without recovery", &without}})
    std::printf(
        "dropped frames, %-25s: %d untracked, %d lost, %d recovered, max error %.1f mm, "
        "ATE %.1f mm\n",
        name, r->untracked, r->lost, r->recovered, 1000 * r->max_translation_error_m,
        1000 * Ate(*r));
  // The frame after the gap is detected as lost and re-aligned; every loss is recovered (one
  // more frame of the turn was measured lost and recovered too).
  ASSERT_EQ(best.frames.size(), 150u - dropped.size());
  EXPECT_TRUE(best.frames[40].lost);
  EXPECT_TRUE(best.frames[40].recovered);
  EXPECT_EQ(best.untracked, 0);
  EXPECT_EQ(best.lost, best.recovered);
  EXPECT_LE(best.lost, 3);
  // As the run without drops (3.7 mm ATE, 15 mm at most): the gap costs a few millimetres.
  EXPECT_LT(best.max_translation_error_m, 0.03);
  EXPECT_LT(Ate(best), 0.02);
  // Without recovery the turn is missed and the rest of the run is off (42 mm ATE, 6 frames
  // untracked).
  EXPECT_GT(Ate(without), 0.03);
  EXPECT_GT(without.untracked, 0);
}

// The DP200's field of view at 160x120.
CameraModel Camera160x120() {
  CameraModel camera;
  camera.width = 160;
  camera.height = 120;
  camera.fx = camera.fy = 0.96 * 160;
  camera.cx = 79.5;
  camera.cy = 59.5;
  return camera;
}

// Sideways from rest at 2 m/s^2 up to `speed_m_s`, then cruising, from x = -1.1 m of the
// furnished room, one frame every 150 ms (bench/speed_limits.cpp --in-motion).
Trajectory SidewaysInMotion(double speed_m_s, int frames) {
  Trajectory truth;
  const double t_top = speed_m_s / 2.0;
  for (int k = 0; k < frames; ++k) {
    const double t = 0.15 * k;
    const double x = t <= t_top ? t * t : 0.5 * speed_m_s * t_top + speed_m_s * (t - t_top);
    StampedPose pose;
    pose.t_s = t;
    pose.T_world_sensor.translation() = Eigen::Vector3d(-1.1 + x, 0, 0);
    truth.push_back(pose);
  }
  return truth;
}

// The worst frame-to-frame translation error of a run.
double MaxStepError(const SequenceRun& run) {
  double max_step_error_m = 0;
  for (size_t k = 1; k < run.truth.size(); ++k) {
    const Eigen::Vector3d step_true =
        run.truth[k].T_world_sensor.translation() - run.truth[k - 1].T_world_sensor.translation();
    const Eigen::Vector3d step = run.estimate[k].T_world_sensor.translation() -
                                 run.estimate[k - 1].T_world_sensor.translation();
    max_step_error_m = std::max(max_step_error_m, (step - step_true).norm());
  }
  return max_step_error_m;
}

TEST(Tracker, AnUnconvergedAlignmentIsReplacedOnlyByOneThatPairsMore) {
  // 160x120 sideways to 150 cm/s (22.5 cm per frame), without the continuation (next test), so
  // that the frame that runs out of iterations while its pairs agree within the noise goes to
  // the recovery. Were it replaced by any healthy re-alignment, seed 103 would take one a whole
  // step (22.5 cm) off where the alignment that ran out of iterations was right, and lose two
  // frames after it (measured with the rule taken out).
  const sim::Scene room = sim::FurnishedRoom(/*seed=*/7);
  const CameraModel camera = Camera160x120();
  const Trajectory truth = SidewaysInMotion(1.5, 9);
  TrackerConfig config = DefaultTrackerConfig();
  config.continue_unconverged = false;
  for (const uint64_t seed : {101, 102, 103}) {
    const SequenceRun run = TrackSequence(room, truth, config, seed, {}, 3.0, camera);
    const double max_step_error_m = MaxStepError(run);
    std::printf("seed %d: %d untracked, %d lost, %d recovered, max step error %.1f mm\n",
                static_cast<int>(seed), run.untracked, run.lost, run.recovered,
                1000 * max_step_error_m);
    EXPECT_GE(run.lost, 1) << "seed " << seed << ": nothing went to the recovery";
    EXPECT_EQ(run.untracked, 0) << "seed " << seed;
    EXPECT_LT(max_step_error_m, 0.01) << "seed " << seed;
  }
}

TEST(Tracker, AnAlignmentOutOfIterationsWithHealthyPairsIsContinuedNotLost) {
  // 160x120 sideways to 150 cm/s (22.5 cm per frame): frame 5 runs out of iterations while
  // sliding sideways with 84 % of its samples paired at 0.8 sigma. Continued once from where it
  // stopped, it converges; without that the recovery re-aligns it to every recent keyframe from
  // 14 starts before keeping it (bench/speed_limits.cpp --in-motion, seeds 101-103 alike).
  const CameraModel camera = Camera160x120();
  const Trajectory truth = SidewaysInMotion(1.5, 7);
  const sim::Scene room = sim::FurnishedRoom(/*seed=*/7);
  TrackerConfig without = DefaultTrackerConfig();
  ASSERT_TRUE(without.continue_unconverged);
  without.continue_unconverged = false;
  const SequenceRun continued =
      TrackSequence(room, truth, DefaultTrackerConfig(), /*seed=*/101, {}, 3.0, camera);
  const SequenceRun recovered = TrackSequence(room, truth, without, /*seed=*/101, {}, 3.0, camera);
  EXPECT_EQ(continued.untracked, 0);
  EXPECT_EQ(continued.lost, 0);
  EXPECT_LT(MaxStepError(continued), 0.01);
  ASSERT_EQ(recovered.lost, 1);
  for (size_t k = 0; k < recovered.frames.size(); ++k) {
    if (!recovered.frames[k].lost) continue;
    const int continuing = continued.frames[k].icp.iterations;
    const int recovering = recovered.frames[k].icp.iterations;
    std::printf("frame %zu: %d iterations continued, %d through the recovery\n", k, continuing,
                recovering);
    EXPECT_LT(5 * continuing, recovering);
    EXPECT_TRUE(continued.frames[k].continued);
    EXPECT_FALSE(recovered.frames[k].continued);
  }
}

TEST(Tracker, AStepOrTurnFromRestBeyondTheBasinIsFoundFromWideStarts) {
  // Two frames of the room 22.5 cm sideways (150 cm/s at the paper's 150 ms sampling) or 38 cm
  // forward (253 cm/s) apart, or turned by 15 deg, so there is no motion yet for the prior to
  // extrapolate. From the previous pose alone the ICP converges near it on some seeds, healthy but
  // with fewer pairs (bench/speed_limits.cpp, from rest); the wide starts find the step.
  const sim::Scene room = sim::FurnishedRoom(/*seed=*/7);
  TrackerConfig single_start = DefaultTrackerConfig();
  ASSERT_TRUE(single_start.wide_starts);
  single_start.wide_starts = false;
  for (const Eigen::Vector3d& step_m :
       {Eigen::Vector3d(0.225, 0, 0), Eigen::Vector3d(0, 0, 0.38)}) {
    Trajectory truth(2);
    truth[1].t_s = 0.15;
    truth[1].T_world_sensor.translation() = step_m;
    double worst_wide_m = 0, worst_single_m = 0;
    for (uint64_t seed = 1; seed <= 5; ++seed) {
      const SequenceRun wide = TrackSequence(room, truth, DefaultTrackerConfig(), seed);
      const SequenceRun single = TrackSequence(room, truth, single_start, seed);
      EXPECT_EQ(wide.untracked, 0) << seed;
      worst_wide_m = std::max(worst_wide_m, wide.max_translation_error_m);
      worst_single_m = std::max(worst_single_m, single.max_translation_error_m);
    }
    std::printf(
        "step (%.3f %.3f %.3f) m from rest, worst of 5 seeds: %.1f mm, single start %.1f mm\n",
        step_m.x(), step_m.y(), step_m.z(), 1000 * worst_wide_m, 1000 * worst_single_m);
    EXPECT_LT(worst_wide_m, 0.01);    // the speed limit's bound
    EXPECT_GT(worst_single_m, 0.05);  // a wrong minimum, not noise
  }
  // A robot turning on the spot by 15 deg between two frames: the image shifts as for a sideways
  // step, and from the previous pose some seeds end with the turn right but 20-50 cm sideways.
  Trajectory turn(2);
  turn[1].t_s = 0.15;
  turn[1].T_world_sensor = MakePose(Eigen::Vector3d::Zero(), {0, 15 * M_PI / 180, 0});
  double worst_wide_m = 0, worst_single_m = 0;
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    const SequenceRun wide = TrackSequence(room, turn, DefaultTrackerConfig(), seed);
    const SequenceRun single = TrackSequence(room, turn, single_start, seed);
    EXPECT_EQ(wide.untracked, 0) << seed;
    EXPECT_LT(RotationAngle(wide.frames[1].T_world_sensor.linear().transpose() *
                            turn[1].T_world_sensor.linear()),
              0.5 * M_PI / 180)
        << seed;
    worst_wide_m = std::max(worst_wide_m, wide.max_translation_error_m);
    worst_single_m = std::max(worst_single_m, single.max_translation_error_m);
  }
  std::printf("15 deg turn from rest, worst of 5 seeds: %.1f mm, single start %.1f mm\n",
              1000 * worst_wide_m, 1000 * worst_single_m);
  EXPECT_LT(worst_wide_m, 0.01);
  EXPECT_GT(worst_single_m, 0.05);
}

TEST(Tracker, ATurnStartingFromStandingStillInACorridorIsFoundFromWideStarts) {
  // The robot run in the corridor: 1.2 m along the axis, a stop, then a turn on the spot at
  // 3 deg a frame. The prior (standing still) is 3 deg off at the turn's first frame, and there
  // the ICP turned the wrong way and slid 10 cm sideways, healthy, pairing 56 % of its samples
  // against 85 % the frame before. The sudden drop re-aligns the frame from wide starts. (Later
  // in the turn the corridor's axis leaves the view and the position slides along it: 3-6 cm by
  // the sixth frame, not fixed.)
  const sim::Scene corridor = sim::Corridor();
  Trajectory truth = sim::RobotRunTrajectory();
  truth.resize(43);  // frames 40-42 turn
  TrackerConfig without_drop = DefaultTrackerConfig();
  without_drop.wide_start_below_inlier_drop = 0;
  // The error the turn's first three frames add to the one the run had before it.
  auto added_by_turn = [](const SequenceRun& run) {
    auto error = [&](size_t i) {
      return (run.estimate[i].T_world_sensor.translation() -
              run.truth[i].T_world_sensor.translation())
          .norm();
    };
    double m = 0;
    for (size_t i = 40; i < run.frames.size(); ++i) m = std::max(m, error(i) - error(39));
    return m;
  };
  double worst_m = 0, worst_without_m = 0;
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    const SequenceRun run = TrackSequence(corridor, truth, DefaultTrackerConfig(), seed);
    EXPECT_EQ(run.untracked, 0) << seed;
    worst_m = std::max(worst_m, added_by_turn(run));
    worst_without_m = std::max(worst_without_m,
                               added_by_turn(TrackSequence(corridor, truth, without_drop, seed)));
  }
  std::printf(
      "corridor turn from standing, worst of 3 seeds: +%.1f mm; without the drop +%.1f mm\n",
      1000 * worst_m, 1000 * worst_without_m);
  EXPECT_LT(worst_m, 0.01);
  EXPECT_GT(worst_without_m, 0.05);
}

TEST(Tracker, ARobotTurningOnTheSpotAt120DegPerSecondIsTracked) {
  // Turning about the vertical axis, speeding up by 60 deg/s a frame (150 ms) to 120 deg/s, then
  // 4 frames at it: 18 deg a frame, a third of the field of view. The motion prior carries the
  // turn (without it and the wide starts: 55 cm and 15 deg off); the paper's variant, starting
  // at the previous pose, is 41 cm off (bench/speed_limits.cpp --turning: the default passes to
  // 150 deg/s, the paper 0).
  const sim::Scene room = sim::FurnishedRoom(/*seed=*/7);
  Trajectory truth;
  double angle_rad = 0, rate_rad_s = 0;
  for (int i = 0; i < 7; ++i) {
    truth.push_back({0.15 * i, MakePose(Eigen::Vector3d::Zero(), {0, angle_rad, 0})});
    rate_rad_s = std::min(rate_rad_s + 60 * M_PI / 180, 120 * M_PI / 180);
    angle_rad += rate_rad_s * 0.15;
  }
  double worst_m = 0, worst_rad = 0, worst_paper_m = 0;
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    const SequenceRun run = TrackSequence(room, truth, DefaultTrackerConfig(), seed);
    EXPECT_EQ(run.untracked, 0) << seed;
    for (size_t i = 0; i < run.frames.size(); ++i)
      worst_rad =
          std::max(worst_rad, RotationAngle(run.estimate[i].T_world_sensor.linear().transpose() *
                                            run.truth[i].T_world_sensor.linear()));
    worst_m = std::max(worst_m, run.max_translation_error_m);
    worst_paper_m = std::max(
        worst_paper_m, TrackSequence(room, truth, TrackerConfig{}, seed).max_translation_error_m);
  }
  std::printf("120 deg/s turn, worst of 3 seeds: %.1f mm, %.2f deg; paper %.1f mm\n",
              1000 * worst_m, worst_rad * 180 / M_PI, 1000 * worst_paper_m);
  EXPECT_LT(worst_m, 0.01);
  EXPECT_LT(worst_rad, 1.0 * M_PI / 180);
  EXPECT_GT(worst_paper_m, 0.05);  // the improvement, not an easy case
}

TEST(Tracker, WideStartsRunOnlyWhereNoMotionIsKnownEvenWithoutCaptureTimes) {
  // A sideways run whose frames carry no capture times (all 0): the motion prior still has the
  // measured motion, so only the second frame is aligned again from the wide starts; every later
  // frame costs what it costs without them (an interval-based test used to search every frame).
  const sim::Scene room = sim::FurnishedRoom(/*seed=*/7);
  Trajectory truth = sim::LateralTrajectory(/*step_m=*/0.02, /*frames=*/10);
  for (StampedPose& pose : truth) pose.t_s = 0;
  TrackerConfig without = DefaultTrackerConfig();
  without.wide_starts = false;
  const SequenceRun wide = TrackSequence(room, truth, DefaultTrackerConfig(), /*seed=*/4);
  const SequenceRun single = TrackSequence(room, truth, without, /*seed=*/4);
  ASSERT_EQ(wide.frames.size(), single.frames.size());
  EXPECT_GT(wide.frames[1].icp.iterations, single.frames[1].icp.iterations);
  for (size_t k = 2; k < wide.frames.size(); ++k) {
    EXPECT_EQ(wide.frames[k].icp.iterations, single.frames[k].icp.iterations) << "frame " << k;
    EXPECT_TRUE(wide.frames[k].T_world_sensor.isApprox(single.frames[k].T_world_sensor, 0))
        << "frame " << k;
  }
}

TEST(Tracker, AFramesNormalsAreAsNarrowAsItsOwnNoiseAllows) {
  // The robot run seen by a quiet 160x120 sensor (exact ranges): the new frames' finest normals
  // then come from the nearest neighbours (core/aligned_normal_baseline.hpp), not smoothed over
  // width / 32 = 5 px, and the run drifts 7 % less (sideways runs 3-9 % less, forward runs
  // 10-15 % more: docs/benchmarks.md). With the DP200's noise the rule keeps 5 px there
  // (AlignedNormalBaseline tests), so noisy runs are as before.
  const sim::Scene room = sim::FurnishedRoom(/*seed=*/7);
  CameraModel camera = sim::Dp200Config{}.camera;
  camera.width = 160;
  camera.height = 120;
  camera.fx = camera.fy = camera.fx * 160 / 64;
  camera.cx = 79.5;
  camera.cy = 59.5;
  TrackerConfig wide = DefaultTrackerConfig();
  wide.aligned_normal_radius_px = 0;
  const Trajectory truth = sim::RobotRunTrajectory();
  const SequenceRun narrow = TrackSequence(room, truth, DefaultTrackerConfig(), /*seed=*/1, {}, 3.0,
                                           camera, /*with_noise=*/false);
  const SequenceRun smoothed =
      TrackSequence(room, truth, wide, /*seed=*/1, {}, 3.0, camera, /*with_noise=*/false);
  std::printf(
      "quiet 160x120 robot run: ATE %.3f mm with the frame's own baseline, %.3f mm at "
      "width / 32\n",
      1000 * Ate(narrow), 1000 * Ate(smoothed));
  EXPECT_EQ(narrow.untracked, 0);
  EXPECT_LT(Ate(narrow), 0.97 * Ate(smoothed));
}

TEST(Tracker, FrameToModelDriftsLessOnTheRobotRun) {
  // The robot run (150 frames, two turns) aligned to the TSDF map rendered at each keyframe
  // instead of to the raw keyframe: the map averages every frame that saw a surface, so each new
  // keyframe inherits less of its predecessors' error.
  const sim::Scene room = sim::FurnishedRoom(/*seed=*/7);
  ASSERT_TRUE(DefaultTrackerConfig().model);
  TrackerConfig without_model = DefaultTrackerConfig();
  without_model.model = false;
  for (const uint64_t seed : {2u, 3u}) {
    const SequenceRun best =
        TrackSequence(room, sim::RobotRunTrajectory(), DefaultTrackerConfig(), seed);
    const SequenceRun without = TrackSequence(room, sim::RobotRunTrajectory(), without_model, seed);
    std::printf("robot run seed %d: model ATE %.2f mm (max %.1f mm), keyframes ATE %.2f mm\n",
                static_cast<int>(seed), 1000 * Ate(best), 1000 * best.max_translation_error_m,
                1000 * Ate(without));
    EXPECT_EQ(best.untracked, 0);
    EXPECT_LT(Ate(best), Ate(without));
  }
}

}  // namespace
}  // namespace sightline::core
