#include <gtest/gtest.h>
#include <stdlib.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <string>

#include "core/trajectory_metrics.hpp"
#include "core/tum_format.hpp"

namespace sightline::core {
namespace {

constexpr double kDegPerRad = 180.0 / std::numbers::pi;

// A smooth, non-planar path with changing orientation: T_world_sensor at time t (s).
Eigen::Isometry3d SmoothPose(double t_s) {
  const Eigen::Vector3d p(std::cos(0.3 * t_s) * 2.0, std::sin(0.5 * t_s) * 1.5, 0.2 * t_s);
  const Eigen::Vector3d w(0.1 * std::sin(0.7 * t_s), 0.4 * t_s, 0.2 * std::cos(0.2 * t_s));
  return MakePose(p, w);
}

Trajectory SampleSmooth(int count, double dt_s) {
  Trajectory trajectory;
  for (int i = 0; i < count; ++i) trajectory.push_back({i * dt_s, SmoothPose(i * dt_s)});
  return trajectory;
}

TEST(Associate, GreedyNearestNeighbourEachGtOnce) {
  Trajectory gt, est;
  for (double t : {0.0, 1.0, 2.0, 3.0}) gt.push_back({t, {}});
  for (double t : {0.005, 0.01, 1.5, 2.99, 3.5}) est.push_back({t, {}});
  const std::vector<AssociatedPair> pairs = Associate(gt, est, /*max_diff_s=*/0.02);
  // 0.005 takes gt 0; 0.01 finds gt 0 used and gt 1 too far; 1.5 and 3.5 have none in reach.
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0].gt_index, 0);
  EXPECT_EQ(pairs[0].est_index, 0);
  EXPECT_EQ(pairs[1].gt_index, 3);
  EXPECT_EQ(pairs[1].est_index, 3);
}

TEST(Associate, TieGoesToEarlierAndWindowIsInclusive) {
  // Binary-exact stamps so the tie and the boundary are exact.
  const Trajectory gt = {{0.0, {}}, {0.5, {}}};
  const std::vector<AssociatedPair> tie = Associate(gt, {{0.25, {}}}, /*max_diff_s=*/0.25);
  ASSERT_EQ(tie.size(), 1u);
  EXPECT_EQ(tie[0].gt_index, 0);
  EXPECT_TRUE(Associate(gt, {{0.25, {}}}, /*max_diff_s=*/0.125).empty());
}

TEST(AlignRigid, RecoversKnownTransformAndNeverReflects) {
  std::mt19937 rng(3);
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::Matrix3Xd from(3, 50);
  for (int i = 0; i < from.cols(); ++i)
    from.col(i) = Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
  const Eigen::Isometry3d T_to_from = MakePose({1.0, -2.0, 0.5}, {0.3, 2.5, -0.7});
  const Eigen::Isometry3d found = AlignRigid(from, T_to_from * from);
  // Exact correspondences: only rounding remains.
  EXPECT_LT(RotationAngle(found.linear().transpose() * T_to_from.linear()), 1e-12);
  EXPECT_LT((found.translation() - T_to_from.translation()).norm(), 1e-12);

  // A mirrored cloud has a reflection as its best orthogonal fit; we must return a rotation.
  Eigen::Matrix3Xd mirrored = from;
  mirrored.row(2) *= -1;
  EXPECT_NEAR(AlignRigid(from, mirrored).linear().determinant(), 1.0, 1e-12);
}

TEST(EvaluateTrajectory, RigidlyMovedCopyHasZeroError) {
  const Trajectory gt = SampleSmooth(/*count=*/200, /*dt_s=*/0.05);
  const Eigen::Isometry3d T_gtworld_estworld = MakePose({3, -1, 2}, {0.4, -1.2, 2.0});
  Trajectory est = gt;
  for (StampedPose& pose : est)
    pose.T_world_sensor = T_gtworld_estworld.inverse() * pose.T_world_sensor;
  const TrajectoryEvaluation evaluation = EvaluateTrajectory(gt, est);
  ASSERT_TRUE(evaluation.ok()) << evaluation.error;
  EXPECT_EQ(evaluation.errors.pairs, 200);
  EXPECT_EQ(evaluation.errors.estimated, 200);
  EXPECT_LT(evaluation.errors.ate_rmse_m, 1e-9);  // exact copy: rounding only
  EXPECT_LT(evaluation.errors.rpe_trans_rmse_m_per_delta, 1e-9);
  // arccos near 1 turns 1e-16 of trace rounding into ~1e-8 rad (~1e-6 deg): allow 1e-5 deg.
  EXPECT_LT(evaluation.errors.rpe_rot_rmse_deg_per_delta, 1e-5);
}

TEST(EvaluateTrajectory, ConstantDriftGivesKnownRpe) {
  // Ground truth: 1 m/s along x, no rotation; stamps binary-exact (1/8 s) so that deltas of
  // 1 s land exactly on samples.
  constexpr double kDtS = 0.125;
  constexpr double kDriftMPerS = 0.05;      // estimate also moves 5 cm/s along y
  constexpr double kYawRateRadPerS = 0.02;  // second estimate also yaws 0.02 rad/s
  Trajectory gt, est_drift, est_yaw;
  for (int i = 0; i <= 80; ++i) {
    const double t = i * kDtS;
    gt.push_back({t, MakePose({t, 0, 0}, Eigen::Vector3d::Zero())});
    est_drift.push_back({t, MakePose({t, kDriftMPerS * t, 0}, Eigen::Vector3d::Zero())});
    est_yaw.push_back({t, MakePose({t, 0, 0}, {0, 0, kYawRateRadPerS * t})});
  }
  const TrajectoryEvaluation drift = EvaluateTrajectory(gt, est_drift);
  ASSERT_TRUE(drift.ok()) << drift.error;
  // Every 1 s pair: relative motion differs by exactly 0.05 m along y, no rotation.
  EXPECT_NEAR(drift.errors.rpe_trans_rmse_m_per_delta, kDriftMPerS, 1e-12);
  EXPECT_LT(drift.errors.rpe_rot_rmse_deg_per_delta, 1e-5);  // arccos near 1, see above
  EXPECT_NEAR(drift.errors.gt_path_length_m, 10.0, 1e-12);   // 80 steps of 0.125 m

  const TrajectoryEvaluation yaw = EvaluateTrajectory(gt, est_yaw);
  ASSERT_TRUE(yaw.ok()) << yaw.error;
  // Relative rotation error over 1 s is exactly the 0.02 rad of extra yaw.
  EXPECT_NEAR(yaw.errors.rpe_rot_rmse_deg_per_delta, kYawRateRadPerS * kDegPerRad, 1e-9);

  // With delta 0.5 s the drift per delta halves.
  const TrajectoryEvaluation half = EvaluateTrajectory(gt, est_drift, {.delta_s = 0.5});
  ASSERT_TRUE(half.ok());
  EXPECT_NEAR(half.errors.rpe_trans_rmse_m_per_delta, kDriftMPerS * 0.5, 1e-12);
}

TEST(EvaluateTrajectory, ErrorsInsteadOfCrashes) {
  const Trajectory gt = SampleSmooth(10, 0.1);
  Trajectory two(gt.begin(), gt.begin() + 2);
  EXPECT_NE(EvaluateTrajectory(gt, two).error.find("only 2 associated"), std::string::npos);
  EXPECT_FALSE(EvaluateTrajectory({}, {}).ok());
  EXPECT_FALSE(EvaluateTrajectory(gt, {}).ok());
  // Stamps 1 s away from all gt stamps: nothing associates.
  Trajectory shifted = gt;
  for (StampedPose& pose : shifted) pose.t_s += 100;
  EXPECT_NE(EvaluateTrajectory(gt, shifted).error.find("only 0"), std::string::npos);
  Trajectory unsorted = gt;
  std::swap(unsorted[2], unsorted[5]);
  EXPECT_NE(EvaluateTrajectory(gt, unsorted).error.find("sorted"), std::string::npos);
  EXPECT_FALSE(EvaluateTrajectory(gt, gt, {.delta_s = 0}).ok());
  EXPECT_FALSE(EvaluateTrajectory(gt, gt, {.max_diff_s = -1}).ok());
  // Exactly 3 pairs but all closer than delta: fine, RPE is NaN (as the tool reports).
  Trajectory three(gt.begin(), gt.begin() + 3);
  const TrajectoryEvaluation short_run = EvaluateTrajectory(three, three);
  ASSERT_TRUE(short_run.ok()) << short_run.error;
  EXPECT_TRUE(std::isnan(short_run.errors.rpe_trans_rmse_m_per_delta));
  EXPECT_TRUE(std::isnan(short_run.errors.rpe_rot_rmse_deg_per_delta));
}

// ---- Agreement with the reference tool ----------------------------------------------------

const char* kPython = "/usr/bin/python3";

std::string ToolPath() { return std::string(SIGHTLINE_SHARED_TOOLS_DIR) + "/evaluate_traj.py"; }

double JsonNumber(const std::string& json, const std::string& key) {
  const size_t at = json.find("\"" + key + "\":");
  if (at == std::string::npos) return std::nan("");
  return std::strtod(json.c_str() + at + key.size() + 3, nullptr);  // strtod reads "NaN" too
}

std::string RunTool(const std::string& gt, const std::string& est, const std::string& extra) {
  const std::string command =
      std::string(kPython) + " " + ToolPath() + " " + gt + " " + est + " --json " + extra + " 2>&1";
  std::FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return {};
  std::string output;
  char buffer[4096];
  while (size_t n = std::fread(buffer, 1, sizeof(buffer), pipe)) output.append(buffer, n);
  pclose(pipe);
  return output;
}

// Noisy estimate of a jittery ground truth, in another world frame, with estimate stamps that
// sometimes fall outside the association window and a few poses beyond the ground truth.
void MakeNoisyPair(unsigned seed, Trajectory* gt, Trajectory* est) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter_s(-0.004, 0.004);
  std::uniform_real_distribution<double> est_jitter_s(-0.012, 0.012);
  std::normal_distribution<double> noise(0.0, 1.0);
  const Eigen::Isometry3d T_estworld_gtworld = MakePose({0.5, 1.0, -0.3}, {0.1, 0.2, 1.4});
  constexpr double kDtS = 1.0 / 30;
  for (int i = 0; i < 320; ++i) {
    const double t = 100.0 + i * kDtS + jitter_s(rng);
    gt->push_back({t, SmoothPose(t - 100.0)});
  }
  for (int i = -3; i < 330; ++i) {
    double t = 100.0 + i * kDtS + est_jitter_s(rng);
    if (i % 13 == 0) t += 0.45 * kDtS;  // lands between gt stamps: often beyond 0.02 s
    if (i % 29 == 0) continue;          // dropped frames
    const Eigen::Vector3d dp = 0.01 * Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    const Eigen::Vector3d dw = 0.005 * Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    est->push_back({t, T_estworld_gtworld * SmoothPose(t - 100.0) * MakePose(dp, dw)});
  }
}

TEST(EvaluateTrajectory, AgreesWithReferenceTool) {
  if (!std::filesystem::exists(ToolPath())) GTEST_SKIP() << "reference tool absent: " << ToolPath();
  if (std::system((std::string(kPython) + " -c 'import numpy' >/dev/null 2>&1").c_str()) != 0)
    GTEST_SKIP() << kPython << " cannot import numpy";

  char dir_template[] = "/tmp/sightline_metrics_XXXXXX";
  ASSERT_NE(mkdtemp(dir_template), nullptr);
  const std::filesystem::path dir(dir_template);

  struct Config {
    unsigned seed;
    EvaluationOptions options;
    std::string flags;
  };
  const Config configs[] = {
      {1, {}, ""},
      {2, {.max_diff_s = 0.015, .delta_s = 0.5}, "--max-diff 0.015 --delta 0.5"},
      {3, {.max_diff_s = 0.02, .delta_s = 2.0}, "--delta 2.0"},
  };
  for (const Config& config : configs) {
    Trajectory gt, est;
    MakeNoisyPair(config.seed, &gt, &est);
    const std::string gt_path = (dir / "gt.txt").string(), est_path = (dir / "est.txt").string();
    {
      std::ofstream gt_out(gt_path), est_out(est_path);
      WriteTum(gt_out, gt);
      WriteTum(est_out, est);
    }
    // Evaluate what was written, exactly as the tool will see it.
    std::ifstream gt_in(gt_path), est_in(est_path);
    const TumReadResult gt_read = ReadTum(gt_in), est_read = ReadTum(est_in);
    ASSERT_TRUE(gt_read.ok() && est_read.ok());
    const TrajectoryEvaluation ours =
        EvaluateTrajectory(gt_read.trajectory, est_read.trajectory, config.options);
    ASSERT_TRUE(ours.ok()) << ours.error;
    const std::string json = RunTool(gt_path, est_path, config.flags);
    SCOPED_TRACE("seed " + std::to_string(config.seed) + ", tool said: " + json);
    // The data must exercise the association: some estimates unmatched.
    EXPECT_LT(ours.errors.pairs, ours.errors.estimated);
    EXPECT_GT(ours.errors.pairs, 250);
    EXPECT_EQ(JsonNumber(json, "pairs"), ours.errors.pairs);
    EXPECT_EQ(JsonNumber(json, "estimated"), ours.errors.estimated);
    // Same formulas in double precision; different SVD/inverse routines differ by ~1e-15.
    constexpr double kTolerance = 1e-6;
    EXPECT_NEAR(JsonNumber(json, "ate_rmse_m"), ours.errors.ate_rmse_m, kTolerance);
    EXPECT_NEAR(JsonNumber(json, "rpe_trans_rmse_m_per_delta"),
                ours.errors.rpe_trans_rmse_m_per_delta, kTolerance);
    EXPECT_NEAR(JsonNumber(json, "rpe_rot_rmse_deg_per_delta"),
                ours.errors.rpe_rot_rmse_deg_per_delta, kTolerance);
    EXPECT_NEAR(JsonNumber(json, "gt_path_length_m"), ours.errors.gt_path_length_m, kTolerance);
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace sightline::core
