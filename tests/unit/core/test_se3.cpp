#include <gtest/gtest.h>

#include "core/se3.hpp"

namespace sightline::core {
namespace {

TEST(Se3, ExpLogRoundTrip) {
  Vector6d xi;
  xi << 0.3, -0.2, 0.5, 0.4, -1.1, 0.7;
  const Vector6d back = LogSE3(ExpSE3(xi));
  EXPECT_LT((back - xi).norm(), 1e-12);  // closed forms: only rounding remains
}

TEST(Se3, SmallTwistIsFirstOrder) {
  Vector6d xi;
  xi << 1e-9, 2e-9, -1e-9, 3e-9, -2e-9, 1e-9;
  const Eigen::Isometry3d T = ExpSE3(xi);
  EXPECT_LT((T.translation() - xi.head<3>()).norm(), 1e-17);
  EXPECT_NEAR(RotationAngle(T.linear()), xi.tail<3>().norm(), 1e-15);
}

TEST(Se3, RotationAngleMatchesAxisAngle) {
  for (double a : {1e-7, 0.1, 1.0, 3.0}) {
    const Eigen::Matrix3d R = ExpSO3(Eigen::Vector3d(0.6, 0, 0.8) * a);
    EXPECT_NEAR(RotationAngle(R), a, 1e-12);
  }
}

TEST(Se3, PositionAndViewDirectionFollowEquations7And8) {
  const Eigen::Isometry3d T = MakePose({1, 2, 3}, {0, M_PI / 2, 0});
  // Rotating +z by 90 degrees about +y gives +x.
  EXPECT_LT((ViewDirection(T) - Eigen::Vector3d::UnitX()).norm(), 1e-12);
  EXPECT_LT((SensorPosition(T) - Eigen::Vector3d(1, 2, 3)).norm(), 1e-12);
}

}  // namespace
}  // namespace sightline::core
