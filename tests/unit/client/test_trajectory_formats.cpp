#include <gtest/gtest.h>

#include <sstream>
#include <string>
#include <vector>

#include "clients/client/trajectory_formats.hpp"
#include "core/se3.hpp"
#include "core/tum_format.hpp"

namespace sightline::client {
namespace {

// Splits on `separator`, keeping empty cells.
std::vector<std::string> Split(const std::string& line, char separator) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, separator)) cells.push_back(cell);
  if (!line.empty() && line.back() == separator) cells.push_back("");
  return cells;
}

// A pose with a rotation of 0.3 rad about (1, 2, 3) and the quaternion stored with qw < 0
// (the same rotation), so the TUM sign rule is exercised.
v1::Pose TestPose() {
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
  v1::Pose pose;
  pose.set_seq(7);
  pose.set_epoch(2);
  pose.set_capture_time_ns(1765660000123456789);
  pose.set_tx(0.5);
  pose.set_ty(-1.25);
  pose.set_tz(2);
  pose.set_qw(-q.w());
  pose.set_qx(-q.x());
  pose.set_qy(-q.y());
  pose.set_qz(-q.z());
  pose.mutable_health()->set_tracked(true);
  pose.mutable_health()->set_inliers(1234);
  pose.mutable_health()->set_rms_residual_m(0.004);
  return pose;
}

TEST(TrajectoryFormats, ParsesFormatNames) {
  EXPECT_EQ(ParseTrajectoryFormat("tum"), TrajectoryFormat::kTum);
  EXPECT_EQ(ParseTrajectoryFormat("kitti"), TrajectoryFormat::kKitti);
  EXPECT_EQ(ParseTrajectoryFormat("csv"), TrajectoryFormat::kCsv);
  EXPECT_FALSE(ParseTrajectoryFormat("TUM"));
  EXPECT_FALSE(ParseTrajectoryFormat(""));
}

TEST(TrajectoryFormats, TumLineHasExactTimeAndCanonicalQuaternion) {
  const v1::Pose pose = TestPose();
  const std::vector<std::string> cells = Split(TumLine(pose), ' ');
  ASSERT_EQ(cells.size(), 8u);
  EXPECT_EQ(cells[0], "1765660000.123456789");  // exact: a double would round the last digits
  EXPECT_EQ(cells[1], "0.5");
  EXPECT_EQ(cells[2], "-1.25");
  EXPECT_EQ(cells[3], "2");
  EXPECT_GT(std::stod(cells[7]), 0);                    // qw flipped to >= 0
  EXPECT_NEAR(std::stod(cells[4]), -pose.qx(), 1e-14);  // and the vector part with it
}

TEST(TrajectoryFormats, TumQuaternionHasNonNegativeWNearAHalfTurn) {
  // Beyond ~2.1 rad the rotation matrix's trace is negative, and a quaternion recovered from
  // the matrix may come out with either sign; the line must still have qw >= 0.
  for (double angle : {2.5, 3.0, 3.14})
    for (const Eigen::Vector3d& axis : {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, -1, 0),
                                        Eigen::Vector3d(1, -2, 0.5).normalized()}) {
      const Eigen::Quaterniond q(Eigen::AngleAxisd(angle, axis));
      for (double sign : {1.0, -1.0}) {
        v1::Pose pose = TestPose();
        pose.set_qw(sign * q.w());
        pose.set_qx(sign * q.x());
        pose.set_qy(sign * q.y());
        pose.set_qz(sign * q.z());
        const std::vector<std::string> cells = Split(TumLine(pose), ' ');
        ASSERT_EQ(cells.size(), 8u);
        EXPECT_GE(std::stod(cells[7]), 0) << "angle " << angle << " axis " << axis.transpose();
        // The vector part is the axis times sin(angle / 2) with qw >= 0.
        EXPECT_NEAR(std::stod(cells[4]), q.x(), 1e-12);
      }
    }
}

TEST(TrajectoryFormats, TumFileReadsBackWithCoreReader) {
  v1::Trajectory trajectory;
  for (int i = 0; i < 5; ++i) {
    v1::Pose pose = TestPose();
    pose.set_capture_time_ns(1'000'000'000LL * (100 + i) + 250'000'000);
    pose.set_tx(0.1 * i);
    *trajectory.add_poses() = pose;
  }
  std::stringstream text;
  ASSERT_TRUE(WriteTrajectory(text, trajectory, TrajectoryFormat::kTum));
  const core::TumReadResult read = core::ReadTum(text);
  ASSERT_TRUE(read.ok()) << read.error;
  ASSERT_EQ(read.trajectory.size(), 5u);
  const Eigen::Quaterniond q(TestPose().qw(), TestPose().qx(), TestPose().qy(), TestPose().qz());
  for (int i = 0; i < 5; ++i) {
    const core::StampedPose& p = read.trajectory[i];
    EXPECT_DOUBLE_EQ(p.t_s, 100.25 + i);  // 100.25 .. 104.25 are exact in binary
    // 15 significant digits: rounding below 1e-14 m / rad.
    EXPECT_NEAR((p.T_world_sensor.translation() - Eigen::Vector3d(0.1 * i, -1.25, 2)).norm(), 0,
                1e-14);
    EXPECT_NEAR(core::RotationAngle(p.T_world_sensor.linear().transpose() * q.toRotationMatrix()),
                0, 1e-12);
  }
}

TEST(TrajectoryFormats, KittiLineIsTheRowMajor3x4Matrix) {
  const v1::Pose pose = TestPose();
  const std::vector<std::string> cells = Split(KittiLine(pose), ' ');
  ASSERT_EQ(cells.size(), 12u);
  const Eigen::Matrix3d R =
      Eigen::Quaterniond(pose.qw(), pose.qx(), pose.qy(), pose.qz()).toRotationMatrix();
  const Eigen::Vector3d t(pose.tx(), pose.ty(), pose.tz());
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(std::stod(cells[4 * r + c]), R(r, c), 1e-14);
    EXPECT_EQ(std::stod(cells[4 * r + 3]), t(r));
  }
}

TEST(TrajectoryFormats, CsvHeaderAndLineAgreeAndCovarianceIsEmptyWithoutInformation) {
  const std::vector<std::string> header = Split(CsvHeader(), ',');
  ASSERT_EQ(header.size(), 20u + 21u);  // 20 pose and health columns, 21 covariance entries
  EXPECT_EQ(header[0], "seq");
  EXPECT_EQ(header[20], "cov_tx_tx");
  EXPECT_EQ(header[21], "cov_tx_ty");
  EXPECT_EQ(header[26], "cov_ty_ty");
  EXPECT_EQ(header.back(), "cov_rz_rz");
  const std::vector<std::string> cells = Split(CsvLine(TestPose()), ',');
  ASSERT_EQ(cells.size(), header.size());
  EXPECT_EQ(cells[0], "7");
  EXPECT_EQ(cells[1], "2");
  EXPECT_EQ(cells[2], "1765660000123456789");
  EXPECT_EQ(cells[3], "1765660000.123456789");
  EXPECT_EQ(cells[11], "1");     // tracked
  EXPECT_EQ(cells[15], "1234");  // inliers
  EXPECT_EQ(cells[16], "0.004");
  for (size_t i = 20; i < cells.size(); ++i) EXPECT_EQ(cells[i], "") << header[i];
}

TEST(TrajectoryFormats, CsvCovarianceIsTheUpperTriangleOfTheInverse) {
  // information = diag(d) + a coupling between tx and rz; its inverse by hand (2x2 block):
  // [[4, 1], [1, 2]]^-1 = [[2, -1], [-1, 4]] / 7.
  core::Matrix6d information = core::Matrix6d::Zero();
  information.diagonal() << 4, 100, 25, 10, 1, 2;
  information(0, 5) = information(5, 0) = 1;
  v1::Pose pose = TestPose();
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) pose.add_information(information(r, c));
  const std::vector<std::string> header = Split(CsvHeader(), ',');
  const std::vector<std::string> cells = Split(CsvLine(pose), ',');
  ASSERT_EQ(cells.size(), header.size());
  auto cell = [&](const std::string& name) {
    for (size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return std::stod(cells[i]);
    ADD_FAILURE() << "no column " << name;
    return 0.0;
  };
  // Eigen-decomposition rounding: a few ulps of values near 1.
  EXPECT_NEAR(cell("cov_tx_tx"), 2.0 / 7, 1e-14);
  EXPECT_NEAR(cell("cov_tx_rz"), -1.0 / 7, 1e-14);
  EXPECT_NEAR(cell("cov_rz_rz"), 4.0 / 7, 1e-14);
  EXPECT_NEAR(cell("cov_ty_ty"), 0.01, 1e-15);
  EXPECT_NEAR(cell("cov_tz_tz"), 0.04, 1e-15);
  EXPECT_NEAR(cell("cov_rx_rx"), 0.1, 1e-15);
  EXPECT_NEAR(cell("cov_ry_ry"), 1.0, 1e-14);
  EXPECT_NEAR(cell("cov_tx_ty"), 0, 1e-15);
}

TEST(TrajectoryFormats, WritesOneLinePerPoseAfterTheHeader) {
  v1::Trajectory trajectory;
  for (int i = 0; i < 3; ++i) *trajectory.add_poses() = TestPose();
  const std::pair<TrajectoryFormat, int> expected[] = {
      {TrajectoryFormat::kTum, 4}, {TrajectoryFormat::kKitti, 3}, {TrajectoryFormat::kCsv, 4}};
  for (const auto& [format, lines] : expected) {
    std::stringstream text;
    ASSERT_TRUE(WriteTrajectory(text, trajectory, format));
    const std::string s = text.str();
    EXPECT_EQ(std::count(s.begin(), s.end(), '\n'), lines);
  }
}

}  // namespace
}  // namespace sightline::client
