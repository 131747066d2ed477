#pragma once
// Poses as lines for people: `sightline watch` rows and `sightline pose` output.
#include <string>

#include "core/se3.hpp"
#include "sightline/v1/maps.pb.h"
#include "sightline/v1/types.pb.h"

namespace sightline::client {

// Heading of the optical axis about the world's vertical, in degrees (-180, 180]: 0 along the
// first frame's view direction (the world frame is the first sensor frame: x right, y down,
// z forward), positive turning left, i.e. counter-clockwise seen from above (-y).
double YawDeg(const Eigen::Isometry3d& T_world_sensor);

// The column names of WatchLine, aligned with it.
std::string WatchHeader();
// seq, capture time (s), position x y z (m), yaw (deg), inliers, rms residual (mm),
// min eigenvalue ratio (the degeneracy measure) with "degenerate" or "-", tracked yes/no.
std::string WatchLine(const v1::Pose& pose);

// `sightline pose` output: time and bracketing seqs, position, quaternion, yaw; lines end
// with '\n'.
std::string PoseAtText(const v1::PoseAtResponse& response);

}  // namespace sightline::client
