#pragma once
// Pose covariance from the information matrix the server reports with a pose.
#include <google/protobuf/repeated_field.h>

#include <optional>

#include "core/se3.hpp"

namespace sightline::client {

// The covariance of the registration's twist [v; w] (m, rad; core/se3.hpp's convention), the
// inverse of the 6x6 information matrix JᵀWJ. nullopt when it is not invertible: some
// eigenvalue of its symmetric part at or below 1e-12 of the largest, i.e. a direction the
// registration left unconstrained (a plane, a corridor), or a non-finite entry.
std::optional<core::Matrix6d> CovarianceFromInformation(const core::Matrix6d& information);

// The same from v1.Pose.information (36 values, row-major); nullopt when it has another size
// (the pose came without information) or is not invertible.
std::optional<core::Matrix6d> CovarianceFromInformation(
    const google::protobuf::RepeatedField<double>& information);

}  // namespace sightline::client
