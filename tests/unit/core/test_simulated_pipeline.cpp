// The paper's sensor experiments and the robot run, on the DP200 simulator: median filtering of
// a static plane (Fig. 7), calibration of sigma(I) (§2.2), and the robot run tracked end to end.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <optional>
#include <vector>

#include "core/median_filter.hpp"
#include "core/noise_calibration.hpp"
#include "core/range_correction.hpp"
#include "core/sim/dp200_simulator.hpp"
#include "core/sim/scenes.hpp"
#include "core/sim/sim_trajectories.hpp"
#include "core/tracker.hpp"
#include "core/trajectory_metrics.hpp"

namespace sightline::core {
namespace {

std::vector<RangeImage> Captures(const sim::Scene& scene, int count, uint64_t seed,
                                 double exposure) {
  sim::Dp200Config config;
  config.seed = seed;
  config.exposure = exposure;
  sim::Dp200Simulator dp200(config);
  std::vector<RangeImage> out;
  for (int i = 0; i < count; ++i)
    out.push_back(dp200.Capture(scene, Eigen::Isometry3d::Identity()));
  return out;
}

// Mean over the interior pixels of the temporal std of range (frames from `first` on).
double MeanTemporalStd(const std::vector<RangeImage>& frames, int first) {
  const int w = frames[0].width, h = frames[0].height;
  double sum = 0;
  int pixels = 0;
  for (int v = 4; v < h - 4; ++v)
    for (int u = 4; u < w - 4; ++u) {
      double s = 0, s2 = 0;
      int n = 0;
      for (size_t f = first; f < frames.size(); ++f) {
        const float r = frames[f].Range(u, v);
        if (!std::isfinite(r)) continue;
        s += r;
        s2 += r * r;
        ++n;
      }
      if (n < 10) continue;
      const double mean = s / n;
      sum += std::sqrt(std::max(0.0, s2 / n - mean * mean) * n / (n - 1));
      ++pixels;
    }
  return pixels ? sum / pixels : NAN;
}

TEST(PaperFig7, EveryMedianConfigurationLowersPerPixelSigmaOfAPlaneAt60cm) {
  // A dark plane (albedo 0.25) at 60 cm stays below saturation at exposure 1.
  const std::vector<RangeImage> raw =
      Captures(sim::FlatWall(/*distance_m=*/0.6, /*albedo=*/0.25), 100, /*seed=*/5, 1.0);
  const double raw_std = MeanTemporalStd(raw, 2);
  std::printf("Fig. 7 (per-pixel std of range, plane at 60 cm, 100 captures)\n");
  std::printf("  raw     %.2f mm\n", 1000 * raw_std);
  for (const char* size : {"1x1x3", "3x3x1", "3x3x3"}) {
    const std::optional<MedianConfig> config = ParseMedianConfig(size);
    ASSERT_TRUE(config.has_value());
    const double filtered_std = MeanTemporalStd(MedianFilterStack(raw, *config), 2);
    std::printf("  %s   %.2f mm\n", size, 1000 * filtered_std);
    // Median of 3 Gaussian samples: std ~0.67x; of 9: ~0.42x. 0.8 leaves room for the seed.
    EXPECT_LT(filtered_std, 0.8 * raw_std) << size;
  }
}

TEST(NoiseCalibration, RecoversTheSimulatorsSigmaWithin10Percent) {
  // Planes at several distances widen the intensity range, as the paper's procedure allows.
  const CameraModel camera;  // the simulator's default DP200 camera
  std::vector<std::vector<RangeImage>> captures;
  std::vector<PlaneCaptureSet> sets;
  for (double d : {0.9, 1.2, 1.6, 2.1}) {
    captures.push_back(Captures(sim::FlatWall(d, /*albedo=*/0.7), 100, /*seed=*/11, 1.0));
  }
  const double distances[] = {0.9, 1.2, 1.6, 2.1};
  for (size_t k = 0; k < captures.size(); ++k) sets.push_back({distances[k], captures[k]});
  const CalibrationResult result = CalibrateNoiseModel(sets, camera);
  ASSERT_TRUE(result.error.empty()) << result.error;
  const NoiseModel truth = sim::Dp200NoiseModel();
  ASSERT_GE(result.bins.size(), 4u);
  for (const CalibrationBin& bin : result.bins) {
    // 100 captures per pixel and >= 10 pixels per bin: the pooled std is good to ~3 %.
    const double expected = truth.Sigma(bin.intensity, 1.0);
    EXPECT_NEAR(bin.sigma_m, expected, 0.10 * expected) << "bin at I = " << bin.intensity;
    EXPECT_NEAR(result.model.Sigma(bin.intensity, 1.0), expected, 0.10 * expected);
    EXPECT_NEAR(bin.bias_m, truth.Bias(bin.intensity), 0.002) << "bin at I = " << bin.intensity;
  }
}

struct RunResult {
  TrajectoryErrors errors;
  int failures = 0;
};

RunResult TrackRobotRun(const TrackerConfig& config) {
  const sim::Scene room = sim::FurnishedRoom(/*seed=*/7);
  sim::Dp200Config sensor;
  sensor.exposure = 3.0;
  sensor.seed = 2;
  sim::Dp200Simulator dp200(sensor);
  Tracker tracker(sensor.camera, sensor.noise, config);
  const Trajectory truth = sim::RobotRunTrajectory();
  Trajectory estimate;
  RunResult run;
  for (const StampedPose& pose : truth) {
    const RangeImage frame =
        CorrectRange(dp200.Capture(room, pose.T_world_sensor), sensor.noise).image;
    const TrackedFrame f = tracker.Track(frame);
    run.failures += f.tracked ? 0 : 1;
    estimate.push_back({pose.t_s, f.T_world_sensor});
  }
  const TrajectoryEvaluation eval = EvaluateTrajectory(truth, estimate);
  EXPECT_TRUE(eval.ok()) << eval.error;
  run.errors = eval.errors;
  return run;
}

// The first `count` frames of the robot run in the furnished room (exposure 3, noise seeded),
// range-corrected as the robot does; the sensor is sim::Dp200Config's default otherwise.
std::vector<RangeImage> RobotRunFrames(uint64_t seed, int count) {
  const sim::Scene room = sim::FurnishedRoom(/*seed=*/7);
  sim::Dp200Config sensor;
  sensor.exposure = 3.0;
  sensor.seed = seed;
  sim::Dp200Simulator dp200(sensor);
  const Trajectory truth = sim::RobotRunTrajectory();
  std::vector<RangeImage> frames;
  for (int i = 0; i < count; ++i)
    frames.push_back(
        CorrectRange(dp200.Capture(room, truth[i].T_world_sensor), sensor.noise).image);
  return frames;
}

// A service restarts trackers from stored state: a restored tracker must continue bit-identically.
TEST(Tracker, RestoredFromItsStateContinuesBitIdentically) {
  const sim::Dp200Config sensor;
  TrackerConfig config;
  config.constant_velocity = true;
  config.keyframes = true;
  config.pyramid_levels = 2;
  const std::vector<RangeImage> frames = RobotRunFrames(/*seed=*/5, 24);

  Tracker uninterrupted(sensor.camera, sensor.noise, config);
  Tracker before(sensor.camera, sensor.noise, config);
  int reference_index = -1;
  const int stop_after = 15;
  for (int i = 0; i < stop_after; ++i) {
    uninterrupted.Track(frames[i]);
    if (before.Track(frames[i]).keyframe) reference_index = i;
  }
  ASSERT_GE(reference_index, 0);
  ASSERT_LT(reference_index, stop_after - 1) << "choose a stop where the keyframe is older";
  Tracker resumed(sensor.camera, sensor.noise, config);
  resumed.Restore(before.MotionState(), frames[reference_index], frames[stop_after - 1]);
  for (int i = stop_after; i < 24; ++i) {
    const TrackedFrame a = uninterrupted.Track(frames[i]);
    const TrackedFrame b = resumed.Track(frames[i]);
    EXPECT_EQ(a.index, b.index);
    EXPECT_EQ(a.keyframe, b.keyframe);
    EXPECT_EQ(a.icp.iterations, b.icp.iterations);
    EXPECT_TRUE(a.T_world_sensor.matrix() == b.T_world_sensor.matrix()) << "frame " << i;
  }
}

// A tracker stopped after `stop_after` frames and restored from its state, the reference and
// newest frames and, when `with_history`, every earlier frame with its outcome; then both track
// the rest. Returns the largest translation between their poses; `exact` says whether every pose
// was bit-identical, `restored_exactly` what Restore() returned.
// With `snapshot_after` > 0 the history carries the tracker's MapSnapshot() after that many frames
// (`edit_snapshot` may change it first); `first_loaded` is the lowest frame the restore loaded.
struct RestoreRun {
  double max_difference_m = 0;
  bool exact = true;
  bool restored_exactly = false;
  int restored_from_snapshot = 0;
  int first_loaded = -1;
};
RestoreRun StopAndRestore(const TrackerConfig& config, const std::vector<RangeImage>& frames,
                          int stop_after, bool with_history, int unreadable_frame = -1,
                          int snapshot_after = 0,
                          const std::function<void(TrackerMapSnapshot*)>& edit_snapshot = {}) {
  const sim::Dp200Config sensor;
  Tracker uninterrupted(sensor.camera, sensor.noise, config);
  std::vector<TrackedFrame> outcomes;
  TrackerHistory history;
  std::optional<TrackerMapSnapshot> snapshot;
  for (int i = 0; i < stop_after; ++i) {
    outcomes.push_back(uninterrupted.Track(frames[i]));
    if (outcomes.back().keyframe) history.keyframes.push_back(i);
    if (i + 1 == snapshot_after) {
      snapshot = uninterrupted.MapSnapshot();
      EXPECT_TRUE(snapshot.has_value());
      if (snapshot && edit_snapshot) edit_snapshot(&*snapshot);
    }
  }
  if (snapshot) history.snapshot = &*snapshot;
  RestoreRun run;
  history.load = [&](int index, RangeImage* frame, TrackedFrame* outcome) {
    run.first_loaded = run.first_loaded < 0 ? index : std::min(run.first_loaded, index);
    if (index == unreadable_frame) return false;
    *frame = frames[static_cast<size_t>(index)];
    *outcome = outcomes[static_cast<size_t>(index)];
    return true;
  };
  EXPECT_FALSE(history.keyframes.empty());
  const TrackerMotionState state = uninterrupted.MotionState();
  const int reference_index = std::max(state.reference_index, 0);
  Tracker resumed(sensor.camera, sensor.noise, config);
  run.restored_exactly = resumed.Restore(state, frames[reference_index], frames[stop_after - 1],
                                         with_history ? &history : nullptr);
  run.restored_from_snapshot = resumed.restored_from_snapshot();
  for (size_t i = static_cast<size_t>(stop_after); i < frames.size(); ++i) {
    const TrackedFrame a = uninterrupted.Track(frames[i]);
    const TrackedFrame b = resumed.Track(frames[i]);
    EXPECT_TRUE(b.tracked) << "frame " << i;
    run.exact = run.exact && a.T_world_sensor.matrix() == b.T_world_sensor.matrix() &&
                a.keyframe == b.keyframe && a.icp.iterations == b.icp.iterations;
    run.max_difference_m =
        std::max(run.max_difference_m,
                 (a.T_world_sensor.translation() - b.T_world_sensor.translation()).norm());
  }
  return run;
}

// With the frames before the stop, a restored tracker fuses its map again and rebuilds its recent
// keyframes: it continues bit-identically to one that never stopped (the service's restart),
// whether it stopped on a keyframe or between them, with and without the map.
TEST(Tracker, RestoredWithItsHistoryContinuesBitIdentically) {
  const std::vector<RangeImage> frames = RobotRunFrames(/*seed=*/5, 40);
  TrackerConfig no_model = DefaultTrackerConfig();
  no_model.model = false;
  for (const TrackerConfig& config : {DefaultTrackerConfig(), no_model})
    for (const int stop_after : {1, 2, 9, 20, 31}) {
      const RestoreRun run = StopAndRestore(config, frames, stop_after, /*with_history=*/true);
      EXPECT_TRUE(run.restored_exactly) << "model " << config.model << ", stop " << stop_after;
      EXPECT_TRUE(run.exact) << "model " << config.model << ", stop " << stop_after << ": "
                             << 1000 * run.max_difference_m << " mm";
    }
}

// A re-anchor (a frame no alignment places becomes the reference, alone in a new map) is told
// by the stored flags alone (keyframe, not tracked): a restore after it replays the map and the
// keyframes from there and continues bit-identically. A snapshot taken after it lacks the
// keyframes from before it that the restore still asks for, so every frame is replayed (exact,
// only slower: re-anchors are rare).
TEST(Tracker, RestoredAfterAReanchorContinuesBitIdentically) {
  // 6 frames of the room, then a kidnap to a wall 3 m ahead (Tracker.AFrameNoAlignmentPlaces...).
  const sim::Scene room = sim::FurnishedRoom(/*seed=*/7);
  const sim::Scene far_wall = sim::FlatWall(/*distance_m=*/3.0);
  const Trajectory truth = sim::ForwardTrajectory(/*step_m=*/0.02, /*frames=*/16);
  sim::Dp200Config sensor;
  sim::Dp200Simulator dp200(sensor);
  std::vector<RangeImage> frames;
  for (size_t i = 0; i < truth.size(); ++i) {
    frames.push_back(
        CorrectRange(dp200.Capture(i < 6 ? room : far_wall, truth[i].T_world_sensor), sensor.noise)
            .image);
    frames.back().t_capture_ns = static_cast<int64_t>(std::llround(truth[i].t_s * 1e9));
  }
  const TrackerConfig config = DefaultTrackerConfig();
  {
    Tracker probe(sensor.camera, sensor.noise, config);
    for (int i = 0; i < 7; ++i) {
      const TrackedFrame f = probe.Track(frames[static_cast<size_t>(i)]);
      ASSERT_EQ(f.reanchored, i == 6) << "frame " << i << ": the sequence must re-anchor at 6";
    }
  }
  for (const auto& [stop_after, snapshot_after] :
       {std::pair{7, 0}, std::pair{10, 0}, std::pair{12, 9}}) {
    SCOPED_TRACE(::testing::Message() << "stop " << stop_after << ", snapshot " << snapshot_after);
    const RestoreRun run = StopAndRestore(config, frames, stop_after, /*with_history=*/true,
                                          /*unreadable_frame=*/-1, snapshot_after);
    EXPECT_TRUE(run.restored_exactly);
    EXPECT_TRUE(run.exact) << 1000 * run.max_difference_m << " mm";
    EXPECT_EQ(run.restored_from_snapshot, 0);
  }
}

// With a snapshot of the map and the newest keyframes' renders (what the service stores every N
// frames) a restore fuses only the frames since it and loads none before, and still continues
// bit-identically. A snapshot that lacks a keyframe the restore needs, or whose map is damaged,
// is passed over for the full replay (exact as well); without the map there is none.
TEST(Tracker, RestoredFromAMapSnapshotContinuesBitIdentically) {
  const std::vector<RangeImage> frames = RobotRunFrames(/*seed=*/5, 40);
  const TrackerConfig config = DefaultTrackerConfig();
  for (const auto& [stop_after, snapshot_after] :
       {std::pair{20, 10}, std::pair{31, 31}, std::pair{31, 2}, std::pair{9, 1}}) {
    SCOPED_TRACE(::testing::Message() << "stop " << stop_after << ", snapshot " << snapshot_after);
    const RestoreRun run = StopAndRestore(config, frames, stop_after, /*with_history=*/true,
                                          /*unreadable_frame=*/-1, snapshot_after);
    EXPECT_TRUE(run.restored_exactly);
    EXPECT_TRUE(run.exact) << 1000 * run.max_difference_m << " mm";
    EXPECT_EQ(run.restored_from_snapshot, snapshot_after);
    // Frames before the snapshot are not loaded (after it, every one is, to be fused).
    if (snapshot_after < stop_after) {
      EXPECT_EQ(run.first_loaded, snapshot_after);
    } else {
      EXPECT_EQ(run.first_loaded, -1);
    }
  }
  const auto without_keyframes = [](TrackerMapSnapshot* s) { s->keyframes.clear(); };
  const auto damaged_map = [](TrackerMapSnapshot* s) { s->map.tsdf.pop_back(); };
  for (const auto& edit : {std::function<void(TrackerMapSnapshot*)>(without_keyframes),
                           std::function<void(TrackerMapSnapshot*)>(damaged_map)}) {
    const RestoreRun run = StopAndRestore(config, frames, 20, true, -1, 10, edit);
    EXPECT_TRUE(run.restored_exactly);
    EXPECT_TRUE(run.exact) << 1000 * run.max_difference_m << " mm";
    EXPECT_EQ(run.restored_from_snapshot, 0) << "an unusable snapshot was used";
    EXPECT_EQ(run.first_loaded, 0);
  }
  TrackerConfig no_model = config;
  no_model.model = false;
  const sim::Dp200Config sensor;
  Tracker without_map(sensor.camera, sensor.noise, no_model);
  without_map.Track(frames[0]);
  EXPECT_FALSE(without_map.MapSnapshot().has_value());
}

// Keyframes kept until their alignment fails (no distance, turn or overlap rule): on a sideways
// run the keyframe falls behind, the tracker falls back to the previous (raw) frame and aligns
// to it from then on. Stopped there and restored, it continues bit-identically too.
TEST(Tracker, RestoredWhileAlignedToAFallbackFrameContinuesBitIdentically) {
  const sim::Scene room = sim::FurnishedRoom(/*seed=*/7);
  sim::Dp200Config sensor;
  sensor.exposure = 3.0;
  sensor.seed = 4;
  sim::Dp200Simulator dp200(sensor);
  const Trajectory truth = sim::LateralTrajectory(/*step_m=*/0.06, /*frames=*/25);
  std::vector<RangeImage> frames;
  for (const StampedPose& pose : truth)
    frames.push_back(CorrectRange(dp200.Capture(room, pose.T_world_sensor), sensor.noise).image);
  for (const bool model : {true, false}) {
    TrackerConfig config = DefaultTrackerConfig();
    config.model = model;
    config.keyframe_translation_m = 1.0;
    config.keyframe_rotation_rad = 1.0;
    config.keyframe_min_inlier_ratio = 0.0;
    // The first stop at which the reference is no keyframe (measured: after 12 frames).
    Tracker probe(sensor.camera, sensor.noise, config);
    std::vector<int> keyframes;
    int stop_after = -1;
    for (int i = 0; i < static_cast<int>(frames.size()) && stop_after < 0; ++i) {
      if (probe.Track(frames[i]).keyframe) keyframes.push_back(i);
      const int reference = probe.MotionState().reference_index;
      if (reference >= 0 &&
          std::find(keyframes.begin(), keyframes.end(), reference) == keyframes.end())
        stop_after = i + 1;
    }
    ASSERT_GT(stop_after, 0) << "no fallback in this run (model " << model << ")";
    const RestoreRun run = StopAndRestore(config, frames, stop_after, /*with_history=*/true);
    EXPECT_TRUE(run.restored_exactly) << "model " << model << ", stop " << stop_after;
    EXPECT_TRUE(run.exact) << "model " << model << ", stop " << stop_after << ": "
                           << 1000 * run.max_difference_m << " mm";
  }
}

// Without the history (a session that keeps only keyframes), or with a frame of it unreadable, the
// map restarts from the reference and the newest frame, which Restore() reports; the poses then
// stay within a centimetre of the uninterrupted ones.
TEST(Tracker, RestoredWithoutItsHistoryRebuildsTheMapFromTwoFrames) {
  const std::vector<RangeImage> frames = RobotRunFrames(/*seed=*/5, 40);
  for (const int unreadable : {-1, 7}) {
    const RestoreRun run = StopAndRestore(DefaultTrackerConfig(), frames, /*stop_after=*/20,
                                          /*with_history=*/unreadable >= 0, unreadable);
    EXPECT_FALSE(run.restored_exactly) << unreadable;
    EXPECT_FALSE(run.exact) << unreadable;
    std::printf("restored tracker without its history (unreadable frame %d): at most %.2f mm off\n",
                unreadable, 1000 * run.max_difference_m);
    EXPECT_LT(run.max_difference_m, 0.01);  // measured 4.25 mm: the two maps differ by 18 frames
  }
}

// A restore without the history (an older database, or retention) rebuilds the map and recovery's
// keyframes from two frames and notes where. A later restore with the frames since then replays
// from that point the same way: it continues bit-identically to the tracker that went on after
// the first restore, and says so; without the history again it notes its own rebuild instead.
TEST(Tracker, RestoredAgainAfterATwoFrameRebuildContinuesBitIdentically) {
  const sim::Dp200Config sensor;
  const std::vector<RangeImage> frames = RobotRunFrames(/*seed=*/5, 40);
  TrackerConfig no_model = DefaultTrackerConfig();
  no_model.model = false;
  for (const TrackerConfig& config : {DefaultTrackerConfig(), no_model})
    for (const auto& [first_stop, second_stop] :
         {std::pair{12, 20}, std::pair{12, 13}, std::pair{9, 31}}) {
      SCOPED_TRACE(::testing::Message() << "model " << config.model << ", stops " << first_stop
                                        << " and " << second_stop);
      std::vector<TrackedFrame> outcomes;
      TrackerHistory history;
      auto track = [&](Tracker& tracker, int i) {
        outcomes.push_back(tracker.Track(frames[static_cast<size_t>(i)]));
        if (outcomes.back().keyframe) history.keyframes.push_back(i);
      };
      history.load = [&](int index, RangeImage* frame, TrackedFrame* outcome) {
        *frame = frames[static_cast<size_t>(index)];
        *outcome = outcomes[static_cast<size_t>(index)];
        return true;
      };
      auto restore = [&](Tracker& tracker, const TrackerMotionState& state, int stop,
                         const TrackerHistory* with) {
        return tracker.Restore(state,
                               frames[static_cast<size_t>(std::max(state.reference_index, 0))],
                               frames[static_cast<size_t>(stop - 1)], with);
      };
      Tracker before(sensor.camera, sensor.noise, config);
      for (int i = 0; i < first_stop; ++i) track(before, i);
      EXPECT_EQ(before.MotionState().rebuilt_at, 0);
      Tracker rebuilt(sensor.camera, sensor.noise, config);
      EXPECT_FALSE(restore(rebuilt, before.MotionState(), first_stop, nullptr));
      for (int i = first_stop; i < second_stop; ++i) track(rebuilt, i);
      const TrackerMotionState state = rebuilt.MotionState();
      EXPECT_EQ(state.rebuilt_at, first_stop);

      Tracker resumed(sensor.camera, sensor.noise, config);
      EXPECT_TRUE(restore(resumed, state, second_stop, &history));
      EXPECT_EQ(resumed.MotionState().rebuilt_at, first_stop);
      Tracker rebuilt_again(sensor.camera, sensor.noise, config);
      EXPECT_FALSE(restore(rebuilt_again, state, second_stop, nullptr));
      EXPECT_EQ(rebuilt_again.MotionState().rebuilt_at, second_stop);
      for (size_t i = static_cast<size_t>(second_stop); i < frames.size(); ++i) {
        const TrackedFrame a = rebuilt.Track(frames[i]);
        const TrackedFrame b = resumed.Track(frames[i]);
        EXPECT_TRUE(b.tracked) << "frame " << i;
        ASSERT_TRUE(a.T_world_sensor.matrix() == b.T_world_sensor.matrix() &&
                    a.keyframe == b.keyframe && a.icp.iterations == b.icp.iterations)
            << "frame " << i << ": "
            << 1000 * (a.T_world_sensor.translation() - b.T_world_sensor.translation()).norm()
            << " mm";
      }
    }
}

// Fusing into the map on another thread (sightline track --model --threads 2) changes nothing.
TEST(Tracker, ModelFusedInBackgroundGivesIdenticalPoses) {
  const sim::Dp200Config sensor;
  TrackerConfig config = DefaultTrackerConfig();
  config.model = true;
  const std::vector<RangeImage> frames = RobotRunFrames(/*seed=*/6, 60);
  Tracker foreground(sensor.camera, sensor.noise, config);
  Tracker background(sensor.camera, sensor.noise, config);
  background.FuseInBackground(true);
  int keyframes = 0;
  for (int i = 0; i < 60; ++i) {
    const RangeImage& frame = frames[i];
    const TrackedFrame a = foreground.Track(frame);
    const TrackedFrame b = background.Track(frame);
    keyframes += a.keyframe ? 1 : 0;
    EXPECT_EQ(a.keyframe, b.keyframe);
    EXPECT_EQ(a.icp.iterations, b.icp.iterations);
    ASSERT_TRUE(a.T_world_sensor.matrix() == b.T_world_sensor.matrix()) << "frame " << i;
  }
  EXPECT_GT(keyframes, 2);  // renders (which wait for the fusions) happened along the way
}

// The paper's robot run: 150 frames at 3 Hz, 2 m with two turns in place at 3 deg/frame.
TEST(RobotRun, TrackedEndToEndWithinTheStatedAteBound) {
  const RunResult paper = TrackRobotRun(TrackerConfig{});  // previous frame, zero-motion start
  TrackerConfig with_prior;
  with_prior.constant_velocity = true;
  const RunResult prior = TrackRobotRun(with_prior);
  TrackerConfig with_keyframes = with_prior;
  with_keyframes.keyframes = true;
  const RunResult keyframes = TrackRobotRun(with_keyframes);
  for (const auto& [name, r] :
       {std::pair{"paper (zero-motion start)", paper}, std::pair{"constant-velocity prior", prior},
        std::pair{"prior + keyframes", keyframes}})
    std::printf(
        "robot run, %-26s: %d not converged, ATE %.1f mm, RPE %.1f mm/s %.2f deg/s, "
        "path %.2f m\n",
        name, r.failures, 1000 * r.errors.ate_rmse_m, 1000 * r.errors.rpe_trans_rmse_m_per_delta,
        r.errors.rpe_rot_rmse_deg_per_delta, r.errors.gt_path_length_m);
  EXPECT_EQ(paper.errors.pairs, 150);
  // Measured (seed 2): paper 152 mm, prior 8.7 mm; over seeds 1-3 the paper's mean is 207 mm,
  // the prior's 18 mm. The paper itself reports the estimate as unstable during rotation.
  EXPECT_LT(paper.errors.ate_rmse_m, 0.30);
  EXPECT_LE(paper.failures, 10);
  EXPECT_LT(prior.errors.ate_rmse_m, 0.05);
  EXPECT_LT(prior.errors.ate_rmse_m, 0.5 * paper.errors.ate_rmse_m);
  // Frame-to-keyframe alignment caps drift: over seeds 1-3 it lowers the prior's mean ATE from
  // 18 mm to 10 mm.
  EXPECT_LT(keyframes.errors.ate_rmse_m, 0.05);
  EXPECT_LE(keyframes.failures, 3);
}

}  // namespace
}  // namespace sightline::core
