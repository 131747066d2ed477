// The degeneracy analysis of a point-to-plane system: points on one plane z = 1 constrain the
// depth and the two tilts and leave the slides along the plane and the turn about its normal
// free. The constrained solve and the projection act only in the constrained directions.
#include <gtest/gtest.h>

#include "core/degeneracy.hpp"

namespace sightline::core {
namespace {

// The point-to-plane normal equations J^T J of points on z = 1 with normal (0, 0, 1): each row
// of J is [n^T, (p x n)^T] in [v; w] order.
Matrix6d PlaneSystem() {
  Matrix6d H = Matrix6d::Zero();
  const Eigen::Vector3d n(0, 0, 1);
  for (double x = -1; x <= 1; x += 0.25)
    for (double y = -1; y <= 1; y += 0.25) {
      const Eigen::Vector3d p(x, y, 1);
      Vector6d J;
      J << n, p.cross(n);
      H += J * J.transpose();
    }
  return H;
}

TEST(Degeneracy, APlaneLeavesItsSlidesAndItsTurnFree) {
  const Degeneracy d = AnalyzeDegeneracy(PlaneSystem(), 1.0, 1e-3);
  EXPECT_TRUE(d.degenerate);
  EXPECT_EQ(d.degenerate_directions, 3);  // tx, ty and the turn about z
  EXPECT_LT(d.min_eigen_ratio, 1e-12);
}

TEST(Degeneracy, TheProjectionKeepsOnlyTheConstrainedPartOfAStep) {
  const Degeneracy d = AnalyzeDegeneracy(PlaneSystem(), 1.0, 1e-3);
  Vector6d step;
  step << 0.08, -0.03, 0.02, 0.01, -0.02, 0.3;  // slides, depth, tilts, turn about z
  const Vector6d kept = ProjectConstrained(step, d);
  Vector6d expected;
  expected << 0, 0, 0.02, 0.01, -0.02, 0;
  EXPECT_LT((kept - expected).norm(), 1e-12) << kept.transpose();
  // Projecting twice changes nothing, and a constrained step is kept whole.
  EXPECT_LT((ProjectConstrained(kept, d) - kept).norm(), 1e-12);
  // Nothing constrained: nothing kept.
  const Degeneracy none = AnalyzeDegeneracy(Matrix6d::Zero(), 1.0, 1e-3);
  EXPECT_EQ(ProjectConstrained(step, none), Vector6d::Zero());
}

TEST(Degeneracy, TheConstrainedSolveLeavesFreeDirectionsAtZero) {
  const Matrix6d H = PlaneSystem();
  Vector6d x_true;
  x_true << 0.05, 0.04, 0.02, 0.01, -0.02, 0.1;
  const Vector6d g = -H * x_true;  // H x = -g at x_true
  const Vector6d x = SolveConstrained(H, g, AnalyzeDegeneracy(H, 1.0, 1e-3));
  EXPECT_NEAR(x(0), 0, 1e-12);
  EXPECT_NEAR(x(1), 0, 1e-12);
  EXPECT_NEAR(x(5), 0, 1e-12);
  EXPECT_NEAR(x(2), 0.02, 1e-12);
  EXPECT_NEAR(x(3), 0.01, 1e-12);
  EXPECT_NEAR(x(4), -0.02, 1e-12);
}

}  // namespace
}  // namespace sightline::core
