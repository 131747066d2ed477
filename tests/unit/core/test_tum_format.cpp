#include <gtest/gtest.h>

#include <sstream>

#include "core/tum_format.hpp"

namespace sightline::core {
namespace {

TEST(TumFormat, ParsesCommentsBlankLinesCommasAndSortsByTime) {
  std::istringstream in(
      "# timestamp tx ty tz qx qy qz qw\n"
      "\n"
      "2.0 1 2 3 0 0 0 1\n"
      "   # indented comment\r\n"
      "1.5,4,5,6,0,0,0.7071067811865476,0.7071067811865476\r\n"
      "3.0 7 8 9 0 0 0 2 extra fields ignored\n");
  const TumReadResult read = ReadTum(in);
  ASSERT_TRUE(read.ok()) << read.error;
  ASSERT_EQ(read.trajectory.size(), 3u);
  EXPECT_EQ(read.trajectory[0].t_s, 1.5);
  EXPECT_EQ(read.trajectory[1].t_s, 2.0);
  EXPECT_EQ(read.trajectory[2].t_s, 3.0);
  EXPECT_EQ(read.trajectory[0].T_world_sensor.translation(), Eigen::Vector3d(4, 5, 6));
  // 90 degrees about z: x -> y. Inputs are 16-digit decimals: rounding only.
  EXPECT_LT((read.trajectory[0].T_world_sensor.linear() * Eigen::Vector3d::UnitX() -
             Eigen::Vector3d::UnitY())
                .norm(),
            1e-15);
  // A non-unit quaternion (qw = 2) is normalised to the identity.
  EXPECT_LT((read.trajectory[2].T_world_sensor.linear() - Eigen::Matrix3d::Identity()).norm(),
            1e-15);
}

TEST(TumFormat, WriteThenReadRoundTrips) {
  Trajectory trajectory;
  for (int i = 0; i < 20; ++i) {
    StampedPose pose;
    pose.t_s = 1305031102.175304 + 0.0333 * i;  // TUM-style epoch stamps
    pose.T_world_sensor =
        MakePose({0.1 * i, -2.0 + 0.01 * i, 1.5}, {0.3, -0.02 * i, 1.0 + 0.1 * i});
    trajectory.push_back(pose);
  }
  std::stringstream text;
  WriteTum(text, trajectory);
  const TumReadResult read = ReadTum(text);
  ASSERT_TRUE(read.ok()) << read.error;
  ASSERT_EQ(read.trajectory.size(), trajectory.size());
  for (size_t i = 0; i < trajectory.size(); ++i) {
    // %.9f of a 1e9 s stamp: the double itself only holds ~2.4e-7 s, so 1e-6 s bounds both.
    EXPECT_NEAR(read.trajectory[i].t_s, trajectory[i].t_s, 1e-6);
    // 15 significant digits of values below 10: 1e-14 absolute, with margin.
    EXPECT_LT((read.trajectory[i].T_world_sensor.translation() -
               trajectory[i].T_world_sensor.translation())
                  .norm(),
              1e-13);
    EXPECT_LT(RotationAngle(read.trajectory[i].T_world_sensor.linear().transpose() *
                            trajectory[i].T_world_sensor.linear()),
              1e-13);
  }
}

TEST(TumFormat, WriteUsesNineDecimalsForTime) {
  StampedPose pose;
  pose.t_s = 0.123456789;
  std::ostringstream text;
  WriteTum(text, {pose});
  EXPECT_NE(text.str().find("\n0.123456789 "), std::string::npos) << text.str();
}

TEST(TumFormat, BadLinesAreErrorsWithLineNumbers) {
  struct Case {
    const char* text;
    const char* expected;  // substring of the error
  };
  const Case cases[] = {
      {"# c\n1 2 3 4 5 6 7 8\n1 2 3\n", "line 3: expected 8 numbers"},
      {"1 2 3 4 5 6 7 8\n\n2 2 3 x 5 6 7 8\n", "line 3: not a number: 'x'"},
      {"1 2 3 4 0 0 0 0\n", "line 1: zero quaternion"},
      {"1 2 3 4 nan 0 0 1\n", "line 1: non-finite"},
      {"# only comments\n\n", "no poses"},
      {"", "no poses"},
  };
  for (const Case& c : cases) {
    std::istringstream in(c.text);
    const TumReadResult read = ReadTum(in);
    EXPECT_FALSE(read.ok()) << c.text;
    EXPECT_NE(read.error.find(c.expected), std::string::npos)
        << "text: " << c.text << "\nerror: " << read.error;
    EXPECT_TRUE(read.trajectory.empty());
  }
}

}  // namespace
}  // namespace sightline::core
