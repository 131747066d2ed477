#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "clients/client/covariance.hpp"

namespace sightline::client {
namespace {

// A symmetric positive definite 6x6 from a fixed, well-conditioned factor: information = AᵀA + I.
core::Matrix6d TestInformation() {
  core::Matrix6d A;
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) A(r, c) = std::sin(1.0 + 7 * r + 3 * c);
  return A.transpose() * A + core::Matrix6d::Identity();
}

TEST(Covariance, IsTheInverseOfAnInvertibleInformation) {
  const core::Matrix6d information = TestInformation();
  const std::optional<core::Matrix6d> covariance = CovarianceFromInformation(information);
  ASSERT_TRUE(covariance);
  // cond(information) is below ~100 here, so the product is I to ~1e-13.
  EXPECT_LT((*covariance * information - core::Matrix6d::Identity()).norm(), 1e-12);
  EXPECT_LT((*covariance - covariance->transpose()).norm(), 1e-14);
}

TEST(Covariance, DiagonalInformationGivesReciprocalVariances) {
  core::Vector6d d;
  d << 1e6, 4e4, 2.5e5, 100, 400, 25;  // typical: mm-level translation, mrad-level rotation
  const std::optional<core::Matrix6d> covariance =
      CovarianceFromInformation(core::Matrix6d(d.asDiagonal()));
  ASSERT_TRUE(covariance);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR((*covariance)(i, i), 1 / d(i), 1e-15 / d(i) * 10);
}

TEST(Covariance, SingularInformationHasNone) {
  // A single plane constrains only three directions (STYLE §7: a plane must report degeneracy).
  core::Matrix6d plane = core::Matrix6d::Zero();
  plane.diagonal() << 0, 0, 1e4, 10, 10, 0;
  EXPECT_FALSE(CovarianceFromInformation(plane));
  EXPECT_FALSE(CovarianceFromInformation(core::Matrix6d::Zero()));
  // Nearly singular: one direction 1e-14 of the strongest is treated as unconstrained.
  core::Matrix6d weak = core::Matrix6d::Identity();
  weak(3, 3) = 1e-14;
  EXPECT_FALSE(CovarianceFromInformation(weak));
  // Negative definite (never JᵀWJ, but a corrupt message may say anything).
  EXPECT_FALSE(CovarianceFromInformation(core::Matrix6d(-core::Matrix6d::Identity())));
}

TEST(Covariance, NonFiniteInformationHasNone) {
  core::Matrix6d information = TestInformation();
  information(2, 4) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(CovarianceFromInformation(information));
  information(2, 4) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(CovarianceFromInformation(information));
}

TEST(Covariance, FromProtoNeedsExactly36RowMajorValues) {
  google::protobuf::RepeatedField<double> values;
  EXPECT_FALSE(CovarianceFromInformation(values));  // a pose sent without information
  const core::Matrix6d information = TestInformation();
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) values.Add(information(r, c));
  const std::optional<core::Matrix6d> covariance = CovarianceFromInformation(values);
  ASSERT_TRUE(covariance);
  EXPECT_LT((*covariance * information - core::Matrix6d::Identity()).norm(), 1e-12);
  values.Add(1.0);
  EXPECT_FALSE(CovarianceFromInformation(values));
}

}  // namespace
}  // namespace sightline::client
