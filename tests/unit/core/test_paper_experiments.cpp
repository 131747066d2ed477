// The paper's experiments (§4) reproduced on the DP200 simulator, plus the exactness checks of the
// registration: noise-free known motion, degeneracy of a single wall.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "core/line_of_sight_icp.hpp"
#include "core/range_correction.hpp"
#include "core/sim/dp200_simulator.hpp"
#include "core/sim/scenes.hpp"
#include "core/sim/sim_trajectories.hpp"
#include "core/tracker.hpp"

namespace sightline::core {
namespace {

// The room's surfaces lie 1.5-3.5 m away; exposure 3 puts most of them in the band where the
// paper's sensor is usable (intensity 50-350), as an operator would set the DP200.
sim::Dp200Config SensorConfig(bool with_noise, uint64_t seed = 1, double exposure = 1.0) {
  sim::Dp200Config config;
  config.with_noise = with_noise;
  config.seed = seed;
  config.exposure = exposure;
  return config;
}
constexpr double kRoomExposure = 3.0;

// What the robot does before registration: validity window and bias correction (paper §2.2).
RangeImage Corrected(const RangeImage& raw, const NoiseModel& noise) {
  return CorrectRange(raw, noise).image;
}

void ExpectPoseNear(const Eigen::Isometry3d& actual, const Eigen::Isometry3d& expected,
                    double max_angle_rad, double max_translation_m) {
  const Eigen::Isometry3d error = expected.inverse() * actual;
  EXPECT_LT(RotationAngle(error.linear()), max_angle_rad);
  EXPECT_LT(error.translation().norm(), max_translation_m);
}

// A room of planes and boxes only: the grid mesh of a noise-free render lies exactly on the
// surfaces, so at the true pose every interior pair has zero error.
sim::Scene PlanarRoom() {
  sim::Scene room;
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX(), y = Eigen::Vector3d::UnitY(),
                        z = Eigen::Vector3d::UnitZ();
  room.AddRectangle({0, 0.4, 1}, x, z, 2, 2.5, 0.7);        // floor
  room.AddRectangle({0, -2.1, 1}, x, z, 2, 2.5, 0.8);       // ceiling
  room.AddRectangle({0, -0.85, 3.5}, x, y, 2, 1.25, 0.9);   // far wall
  room.AddRectangle({2, -0.85, 1}, z, y, 2.5, 1.25, 0.6);   // right wall
  room.AddRectangle({-2, -0.85, 1}, z, y, 2.5, 1.25, 0.5);  // left wall
  room.AddAlignedBox({-1.3, -1.5, 3.0}, {-0.1, 0.4, 3.45}, 0.6);
  room.AddAlignedBox({-1.5, -0.35, 1.8}, {-0.6, 0.4, 2.6}, 0.5);
  room.AddBox(MakePose({1.0, 0, 2.0}, {0, 0.6, 0}), {0.3, 0.4, 0.3}, 0.7);
  return room;
}

IcpResult AlignNoiseFree(const sim::Scene& scene_geometry, const Eigen::Isometry3d& T_scene_model) {
  const sim::Dp200Config sensor = SensorConfig(/*with_noise=*/false);
  sim::Dp200Simulator dp200(sensor);
  const RangeImage scene = dp200.Capture(scene_geometry, Eigen::Isometry3d::Identity());
  const RangeImage model = dp200.Capture(scene_geometry, T_scene_model);
  IcpConfig config;
  config.stop_translation_m = 1e-6;  // noise-free: iterate to the float floor
  config.stop_rotation_rad = 1e-6;
  return AlignLineOfSight(PrepareSurface(model, sensor.camera, sensor.noise),
                          PrepareSurface(scene, sensor.camera, sensor.noise),
                          Eigen::Isometry3d::Identity(), config);
}

TEST(LineOfSightIcp, RecoversKnownMotionInPlanarRoomNoiseFree) {
  const Eigen::Isometry3d T_scene_model = MakePose({0.03, -0.01, 0.02}, {0.005, 0.02, -0.01});
  const IcpResult result = AlignNoiseFree(PlanarRoom(), T_scene_model);
  ASSERT_TRUE(result.converged) << "iterations " << result.iterations;
  // Exact geometry: only float rounding of the vertex maps and the 1e-6 stopping step remain.
  ExpectPoseNear(result.T_scene_model, T_scene_model, /*max_angle_rad=*/1e-4,
                 /*max_translation_m=*/1e-4);
  EXPECT_FALSE(result.degeneracy.degenerate) << result.degeneracy.min_eigen_ratio;
  EXPECT_LT(result.rms_residual_m, 1e-5);
}

TEST(LineOfSightIcp, RecoversKnownMotionInFurnishedRoomNoiseFree) {
  const Eigen::Isometry3d T_scene_model = MakePose({0.03, -0.01, 0.02}, {0.005, 0.02, -0.01});
  const IcpResult result = AlignNoiseFree(sim::FurnishedRoom(/*seed=*/7), T_scene_model);
  ASSERT_TRUE(result.converged) << "iterations " << result.iterations;
  // The room's cylinders are curved: the chords of a 64x64 grid mesh sag ~0.5 mm from them.
  ExpectPoseNear(result.T_scene_model, T_scene_model, /*max_angle_rad=*/1e-3,
                 /*max_translation_m=*/1e-3);
}

TEST(LineOfSightIcp, SingleFlatWallIsFlaggedDegenerate) {
  const sim::Scene wall = sim::FlatWall(/*distance_m=*/1.0);
  const sim::Dp200Config sensor = SensorConfig(/*with_noise=*/true, /*seed=*/3);
  sim::Dp200Simulator dp200(sensor);
  const RangeImage scene = dp200.Capture(wall, Eigen::Isometry3d::Identity());
  const RangeImage model = dp200.Capture(wall, MakePose({0, 0, 0.01}, {0, 0, 0}));
  const IcpResult result = AlignLineOfSight(PrepareSurface(model, sensor.camera, sensor.noise),
                                            PrepareSurface(scene, sensor.camera, sensor.noise),
                                            Eigen::Isometry3d::Identity(), {});
  ASSERT_GT(result.inliers, 1000);
  EXPECT_TRUE(result.degeneracy.degenerate);
  // A plane fixes depth and two tilts; in-plane translation and the roll about its normal are
  // free: three unconstrained directions.
  EXPECT_EQ(result.degeneracy.degenerate_directions, 3);
  // What the wall does constrain is still recovered: the 1 cm step along the line of sight.
  EXPECT_NEAR(result.T_scene_model.translation().z(), 0.01, 0.002);
}

TEST(LineOfSightIcp, DegeneracyHoldsUnderASampleBudget) {
  // A 320x240 frame with a budget of 2000 samples (every 9th pixel): the blocks the normals are
  // averaged over must grow with the stride, or they hold one sample each and nothing averages.
  sim::Dp200Config sensor = SensorConfig(/*with_noise=*/true, /*seed=*/3);
  sensor.camera.width = 320;
  sensor.camera.height = 240;
  sensor.camera.fx = sensor.camera.fy = 0.96 * 320;  // the DP200's ~55 deg field of view
  sensor.camera.cx = 159.5;
  sensor.camera.cy = 119.5;
  IcpConfig config;
  config.max_samples = 2000;
  for (const bool wall : {true, false}) {
    sensor.exposure = wall ? 1.0 : kRoomExposure;
    sim::Dp200Simulator dp200(sensor);
    const sim::Scene scene = wall ? sim::FlatWall(/*distance_m=*/1.0) : sim::FurnishedRoom(7);
    const RangeImage a =
        Corrected(dp200.Capture(scene, Eigen::Isometry3d::Identity()), sensor.noise);
    const RangeImage b =
        Corrected(dp200.Capture(scene, MakePose({0.01, 0, 0.01}, {0, 0.01, 0})), sensor.noise);
    const IcpResult result = AlignLineOfSight(PrepareSurface(b, sensor.camera, sensor.noise),
                                              PrepareSurface(a, sensor.camera, sensor.noise),
                                              Eigen::Isometry3d::Identity(), config);
    // (A wall alone need not converge: its in-plane directions wander; it still pairs.)
    ASSERT_GT(result.inliers, 1000) << (wall ? "wall" : "room");
    ASSERT_LE(result.samples, 2000);
    EXPECT_EQ(result.degeneracy.degenerate_directions, wall ? 3 : 0) << (wall ? "wall" : "room");
  }
}

TEST(LineOfSightIcp, FreezingDegenerateDirectionsKeepsThePriorThere) {
  // A wall fixes depth and two tilts only. The true motion also slides 3 cm along the wall,
  // which no registration can see: with the freeze that direction stays at its prior (zero),
  // without it the noise of the normals moves it.
  const sim::Scene wall = sim::FlatWall(/*distance_m=*/1.0);
  const sim::Dp200Config sensor = SensorConfig(/*with_noise=*/true, /*seed=*/3);
  sim::Dp200Simulator dp200(sensor);
  const RangeImage scene = dp200.Capture(wall, Eigen::Isometry3d::Identity());
  const RangeImage model = dp200.Capture(wall, MakePose({0.03, 0, 0.01}, {0, 0, 0}));
  const SurfaceFrame model_surface = PrepareSurface(model, sensor.camera, sensor.noise);
  const SurfaceFrame scene_surface = PrepareSurface(scene, sensor.camera, sensor.noise);
  IcpConfig frozen;
  frozen.freeze_degenerate = true;
  const IcpResult with_freeze =
      AlignLineOfSight(model_surface, scene_surface, Eigen::Isometry3d::Identity(), frozen);
  const IcpResult without =
      AlignLineOfSight(model_surface, scene_surface, Eigen::Isometry3d::Identity(), {});
  const Eigen::Vector3d t_frozen = with_freeze.T_scene_model.translation();
  std::printf("wall, in-plane translation: frozen %.2f mm, free %.2f mm\n",
              1000 * t_frozen.head<2>().norm(),
              1000 * without.T_scene_model.translation().head<2>().norm());
  ASSERT_TRUE(with_freeze.converged);
  // The frozen subspace is estimated from noisy normals, so a little leaks in: 1 mm.
  EXPECT_LT(t_frozen.head<2>().norm(), 0.001);
  EXPECT_NEAR(t_frozen.z(), 0.01, 0.002);  // depth is still measured
  EXPECT_GT(without.T_scene_model.translation().head<2>().norm(), t_frozen.head<2>().norm());
}

TEST(LineOfSightIcp, BatchedPassMatchesScalarPass) {
  // The solve pass runs four samples at a time except in the first iteration of the degeneracy
  // freeze, which needs per-block sums. A freeze whose threshold no eigenvalue reaches (ratio 0)
  // solves in all six directions, so its first iteration is the scalar pass on the same
  // arithmetic: one iteration of each must give the same pose and statistics, with and without
  // each robust kernel; so must whole runs.
  const sim::Dp200Config sensor = SensorConfig(/*with_noise=*/true, /*seed=*/9, kRoomExposure);
  sim::Dp200Simulator dp200(sensor);
  const sim::Scene room = sim::FurnishedRoom(/*seed=*/7);
  for (const bool pixel_normals : {false, true}) {
    const SurfaceFrame scene = [&] {
      SurfaceFrame f = PrepareSurface(dp200.Capture(room, Eigen::Isometry3d::Identity()),
                                      sensor.camera, sensor.noise);
      f.match_pixel_normals = pixel_normals;
      return f;
    }();
    const SurfaceFrame model = PrepareSurface(
        dp200.Capture(room, MakePose({0.03, 0, 0.02}, {0, 0.02, 0})), sensor.camera, sensor.noise);
    for (const RobustKernel kernel :
         {RobustKernel::kNone, RobustKernel::kHuber, RobustKernel::kTukey, RobustKernel::kCauchy}) {
      IcpConfig batched;
      batched.kernel = kernel;
      batched.kernel_scale_sigmas = 2.0;  // low enough that every kernel down-weighs pairs
      IcpConfig scalar = batched;
      scalar.freeze_degenerate = true;
      scalar.degenerate_eigen_ratio = 0;
      const int k = static_cast<int>(kernel);
      {
        IcpConfig batched_once = batched, scalar_once = scalar;
        batched_once.max_iterations = scalar_once.max_iterations = 1;
        const IcpResult a1 =
            AlignLineOfSight(model, scene, Eigen::Isometry3d::Identity(), batched_once);
        const IcpResult b1 =
            AlignLineOfSight(model, scene, Eigen::Isometry3d::Identity(), scalar_once);
        EXPECT_EQ(a1.inliers, b1.inliers) << "kernel " << k;
        ExpectPoseNear(a1.T_scene_model, b1.T_scene_model, /*max_angle_rad=*/1e-6,
                       /*max_translation_m=*/1e-6);
      }
      const IcpResult a = AlignLineOfSight(model, scene, Eigen::Isometry3d::Identity(), batched);
      const IcpResult b = AlignLineOfSight(model, scene, Eigen::Isometry3d::Identity(), scalar);
      ASSERT_TRUE(a.converged && b.converged) << "kernel " << k;
      EXPECT_EQ(b.degeneracy.degenerate_directions, 0);
      EXPECT_EQ(a.iterations, b.iterations) << "pixel normals " << pixel_normals << " kernel " << k;
      EXPECT_EQ(a.inliers, b.inliers) << "kernel " << k;
      // Float sums in another order, kernel weights in float vs double: ~1e-7 relative per
      // iteration; over a whole run the two stop at steps under the 1e-4 threshold that differ,
      // so the final poses agree to a fraction of it (seen: up to 1.003e-5 rad).
      ExpectPoseNear(a.T_scene_model, b.T_scene_model, /*max_angle_rad=*/2.5e-5,
                     /*max_translation_m=*/2.5e-5);
    }
  }
}

// Table 1: a stationary sensor, 50 captures, tracked sequentially; the RMS of the estimated
// positions (the truth is where it stands) with and without the paper's weighting. One seed's 50
// registrations are a random walk whose RMS varies by tens of percent from seed to seed, so the
// squared errors of several seeded runs are pooled (with 6 the 1/sigma ratio still moved between
// 0.71 and 0.79 with the order of float sums; with 24 it is 0.71 either way).
struct PositionRms {
  double distance_m = 0, x_m = 0, y_m = 0, z_m = 0;  // in the sensor's own axes
  int failures = 0;
};

PositionRms StationaryRms(const Eigen::Isometry3d& T_world_sensor, Weighting weighting, int runs) {
  const sim::Scene room = sim::FurnishedRoom(/*seed=*/7);
  PositionRms rms;
  const int frames = 50;
  for (int run = 0; run < runs; ++run) {
    const sim::Dp200Config sensor = SensorConfig(/*with_noise=*/true, 42 + run, kRoomExposure);
    sim::Dp200Simulator dp200(sensor);
    TrackerConfig config;
    config.icp.weighting = weighting;
    Tracker tracker(sensor.camera, sensor.noise, config);
    for (int i = 0; i < frames; ++i) {
      const TrackedFrame f =
          tracker.Track(Corrected(dp200.Capture(room, T_world_sensor), sensor.noise));
      rms.failures += f.tracked ? 0 : 1;
      // The tracker's world is the first frame's sensor frame: its position is the error.
      const Eigen::Vector3d p = SensorPosition(f.T_world_sensor);
      rms.x_m += p.x() * p.x();
      rms.y_m += p.y() * p.y();
      rms.z_m += p.z() * p.z();
    }
  }
  const int n = frames * runs;
  rms.distance_m = std::sqrt((rms.x_m + rms.y_m + rms.z_m) / n);
  rms.x_m = std::sqrt(rms.x_m / n);
  rms.y_m = std::sqrt(rms.y_m / n);
  rms.z_m = std::sqrt(rms.z_m / n);
  return rms;
}

void PrintRow(const char* name, const PositionRms& r) {
  std::printf("%-24s %9.3f %7.3f %7.3f %7.3f\n", name, 100 * r.distance_m, 100 * r.x_m, 100 * r.y_m,
              100 * r.z_m);
}

TEST(PaperTable1, WeightingReducesStationaryPositionError) {
  // The robot's start pose, looking down the room: table at 2 m, far wall 3.5 m away.
  const Eigen::Isometry3d T_start = Eigen::Isometry3d::Identity();
  const int runs = 24;
  const PositionRms none = StationaryRms(T_start, Weighting::kNone, runs);
  const PositionRms inv_sigma = StationaryRms(T_start, Weighting::kInverseSigma, runs);
  const PositionRms inv_var = StationaryRms(T_start, Weighting::kInverseVariance, runs);
  std::printf("Table 1 (RMS of estimated position, cm; stationary, 50 captures x 24 seeds)\n");
  std::printf("%-24s %9s %7s %7s %7s\n", "", "distance", "x", "y", "z");
  std::printf("%-24s %9.3f %7.3f %7.3f %7.3f\n", "paper, no weighting", 0.828, 0.304, 0.753, 0.160);
  std::printf("%-24s %9.3f %7.3f %7.3f %7.3f\n", "paper, 1/sigma", 0.508, 0.165, 0.462, 0.134);
  PrintRow("ours, no weighting", none);
  PrintRow("ours, 1/sigma", inv_sigma);
  PrintRow("ours, 1/sigma^2", inv_var);
  std::printf("1/sigma over none: %.0f %%, 1/sigma^2 over none: %.0f %% (paper, 1/sigma: 61 %%)\n",
              100 * inv_sigma.distance_m / none.distance_m,
              100 * inv_var.distance_m / none.distance_m);
  for (const PositionRms& r : {none, inv_sigma, inv_var}) EXPECT_LE(r.failures, runs * 50 / 100);
  // Measured: 1/sigma 71 %, 1/sigma^2 61 % of the unweighted error (paper, 1/sigma: 61 %).
  EXPECT_LE(inv_sigma.distance_m, 0.75 * none.distance_m);
  EXPECT_LE(inv_var.distance_m, 0.75 * none.distance_m);
}

TEST(PaperTable1, ErrorAlongTheLineOfSightIsSmallerThanAcross) {
  // Facing the wardrobe and the left wall 2 m away, the surfaces face the sensor, as in the
  // paper's set-up: the range then measures the position along the line of sight directly.
  const Eigen::Isometry3d T_facing_wall = MakePose({0, 0, 1}, {0, -M_PI / 2, 0});
  for (Weighting weighting : {Weighting::kNone, Weighting::kInverseSigma}) {
    const PositionRms r = StationaryRms(T_facing_wall, weighting, /*runs=*/6);
    PrintRow(weighting == Weighting::kNone ? "facing wall, none" : "facing wall, 1/sigma", r);
    EXPECT_LE(r.failures, 3);
    EXPECT_LT(r.z_m, r.x_m);  // measured: z 0.07 cm against x 0.6-1.1 and y 0.9-1.3 cm
    EXPECT_LT(r.z_m, r.y_m);
  }
}

// Figs. 10-11: iterations to converge against the step between two frames. Noise-free frames
// and a fine stopping step, so the count measures the convergence rate, not noise jitter.
int IterationsForStep(const Eigen::Vector3d& step_m, uint64_t seed) {
  const sim::Scene room = sim::FurnishedRoom(/*seed=*/7);
  const sim::Dp200Config sensor = SensorConfig(/*with_noise=*/false, seed, kRoomExposure);
  sim::Dp200Simulator dp200(sensor);
  const Eigen::Isometry3d T_scene_model = MakePose(step_m, Eigen::Vector3d::Zero());
  const RangeImage scene =
      Corrected(dp200.Capture(room, Eigen::Isometry3d::Identity()), sensor.noise);
  const RangeImage model = Corrected(dp200.Capture(room, T_scene_model), sensor.noise);
  IcpConfig config;
  config.max_iterations = 100;
  config.stop_translation_m = 1e-5;  // count iterations to a fine convergence, as the figures do
  config.stop_rotation_rad = 1e-5;
  const IcpResult r = AlignLineOfSight(PrepareSurface(model, sensor.camera, sensor.noise),
                                       PrepareSurface(scene, sensor.camera, sensor.noise),
                                       Eigen::Isometry3d::Identity(), config);
  EXPECT_TRUE(r.converged) << "step " << step_m.transpose();
  // A centimetre is the per-frame accuracy the paper's speed limit uses.
  EXPECT_LT((r.T_scene_model.translation() - step_m).norm(), 0.01) << "step " << step_m.transpose();
  return r.iterations;
}

double MeanIterations(const Eigen::Vector3d& step_m) {
  double sum = 0;
  const int trials = 4;
  for (int seed = 1; seed <= trials; ++seed) sum += IterationsForStep(step_m, seed);
  return sum / trials;
}

TEST(PaperFigs10And11, IterationsGrowWithLateralStepNotWithForwardStep) {
  std::printf("step (cm)  lateral iterations  forward iterations\n");
  std::vector<double> lateral, forward;
  for (double step_cm : {1.0, 4.0, 8.0, 12.0, 16.0}) {
    lateral.push_back(MeanIterations({step_cm / 100, 0, 0}));
    forward.push_back(MeanIterations({0, 0, step_cm / 100}));
    std::printf("%9.1f  %18.1f  %18.1f\n", step_cm, lateral.back(), forward.back());
  }
  // Sideways: each step moves every line of sight across the surface, and the linearisation has
  // more to catch up; forward: the ray measures the step directly, so the count stays nearly flat.
  // (Our Gauss-Newton with the exact rotation Jacobian converges in fewer iterations than the
  // paper's at small steps, so the growth shows over 1-16 cm rather than 1-5 cm.)
  const double lateral_growth = lateral.back() - lateral.front();
  const double forward_growth = forward.back() - forward.front();
  EXPECT_GE(lateral_growth, 3.0);
  EXPECT_LE(forward_growth, 2.0);
  EXPECT_GT(lateral_growth, forward_growth);
}

}  // namespace
}  // namespace sightline::core
