#pragma once
// A trajectory: sensor poses in the world frame, stamped with capture time.
#include <vector>

#include "core/se3.hpp"

namespace sightline::core {

struct StampedPose {
  double t_s = 0;  // capture time, seconds
  Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();
};

using Trajectory = std::vector<StampedPose>;

}  // namespace sightline::core
