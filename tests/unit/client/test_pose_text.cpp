#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <sstream>
#include <vector>

#include "clients/client/pose_text.hpp"

namespace sightline::client {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

// T_world_sensor turned by yaw_deg about up (-y, the world is the first sensor frame), then
// pitched by pitch_deg about its own x axis.
Eigen::Isometry3d Turned(double yaw_deg, double pitch_deg = 0) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw_deg * kDeg, -Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(pitch_deg * kDeg, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  return T;
}

std::vector<std::string> Words(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> words;
  for (std::string w; in >> w;) words.push_back(w);
  return words;
}

TEST(YawDeg, IsZeroAtTheFirstFrameAndPositiveTurningLeft) {
  EXPECT_NEAR(YawDeg(Eigen::Isometry3d::Identity()), 0, 1e-12);
  // A left turn takes the view (+z) toward -x (x is right).
  EXPECT_NEAR(YawDeg(Turned(30)), 30, 1e-12);
  EXPECT_NEAR(YawDeg(Turned(-45)), -45, 1e-12);
  EXPECT_NEAR(YawDeg(Turned(179)), 179, 1e-12);
  EXPECT_NEAR(YawDeg(Turned(180)), 180, 1e-9);               // (-180, 180]
  EXPECT_NEAR(Turned(30).linear().col(2).x(), -0.5, 1e-12);  // the sign, spelled out
}

TEST(YawDeg, IgnoresPitch) {
  EXPECT_NEAR(YawDeg(Turned(20, /*pitch_deg=*/25)), 20, 1e-12);
  EXPECT_NEAR(YawDeg(Turned(-60, /*pitch_deg=*/-40)), -60, 1e-12);
}

v1::Pose TestPose() {
  v1::Pose pose;
  pose.set_seq(42);
  pose.set_capture_time_ns(1765660000250000000);
  pose.set_tx(1.5);
  pose.set_ty(-0.25);
  pose.set_tz(2.125);
  const Eigen::Quaterniond q(Turned(90).linear());
  pose.set_qw(q.w());
  pose.set_qx(q.x());
  pose.set_qy(q.y());
  pose.set_qz(q.z());
  v1::PoseHealth& h = *pose.mutable_health();
  h.set_tracked(true);
  h.set_inliers(3012);
  h.set_rms_residual_m(0.0041);
  h.set_min_eigen_ratio(0.031);
  return pose;
}

TEST(WatchLine, HasOneColumnPerHeaderName) {
  const std::vector<std::string> header = Words(WatchHeader());
  const std::vector<std::string> cells = Words(WatchLine(TestPose()));
  ASSERT_EQ(cells.size(), header.size());
  const std::vector<std::string> expected = {"42",     "1765660000.250000000",
                                             "1.5000", "-0.2500",
                                             "2.1250", "90.00",
                                             "3012",   "4.100",
                                             "0.031",  "-",
                                             "yes"};
  EXPECT_EQ(cells, expected);
  // Aligned: every column but the last ends where its name ends, so the last starts together.
  EXPECT_EQ(WatchLine(TestPose()).rfind(' '), WatchHeader().rfind(' '));
}

TEST(WatchLine, ShowsDegenerateAndUntracked) {
  v1::Pose pose = TestPose();
  pose.mutable_health()->set_degenerate(true);
  pose.mutable_health()->set_tracked(false);
  const std::vector<std::string> cells = Words(WatchLine(pose));
  EXPECT_EQ(cells[cells.size() - 2], "degenerate");
  EXPECT_EQ(cells.back(), "no");
}

TEST(PoseAtText, NamesTimeSeqsPositionQuaternionAndYaw) {
  v1::PoseAtResponse response;
  *response.mutable_pose() = TestPose();
  response.set_before_seq(41);
  response.set_after_seq(42);
  const std::string text = PoseAtText(response);
  EXPECT_NE(text.find("time_s: 1765660000.250000000\n"), std::string::npos) << text;
  EXPECT_NE(text.find("between_seqs: 41 42\n"), std::string::npos) << text;
  EXPECT_NE(text.find("position_m: 1.500000 -0.250000 2.125000\n"), std::string::npos) << text;
  // 90 deg about -y: (x, y, z, w) = (0, -sin 45, 0, cos 45).
  EXPECT_NE(text.find("quaternion_xyzw: 0.000000000 -0.707106781 0.000000000 0.707106781\n"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("yaw_deg: 90.000\n"), std::string::npos) << text;
}

}  // namespace
}  // namespace sightline::client
