#include "core/relocalization.hpp"

namespace sightline::core {

namespace {
Eigen::Isometry3d TurnAbout(int axis, double angle_rad) {
  Eigen::Isometry3d turn = Eigen::Isometry3d::Identity();
  turn.linear() = Eigen::AngleAxisd(angle_rad, Eigen::Vector3d::Unit(axis)).toRotationMatrix();
  return turn;
}
}  // namespace

std::vector<Eigen::Isometry3d> StartOffsets(double shift_m, double turn_rad) {
  std::vector<Eigen::Isometry3d> offsets;
  for (const double steps : {1.0, -1.0, 2.0, -2.0})
    for (int axis = 0; axis < 3; ++axis) {
      if (shift_m != 0) {
        Eigen::Isometry3d shift = Eigen::Isometry3d::Identity();
        shift.translation()[axis] = steps * shift_m;
        offsets.push_back(shift);
      }
      if (turn_rad != 0) offsets.push_back(TurnAbout(axis, steps * turn_rad));
    }
  return offsets;
}

bool WantsWideStarts(const TrackerConfig& config, const TrackerMotionState& state,
                     const IcpResult& result) {
  if (!config.wide_starts) return false;
  // A step from rest larger than the ICP's basin converges near the start, with fewer pairs but
  // healthy (measured: 22.5 cm sideways at 64x64, 57 % paired instead of 71 %). The last motion
  // is exactly the identity when no motion is known and only then (a measured motion, even of a
  // sensor standing still, never is); capture times do not enter, since frames without them
  // still carry a measured motion.
  const bool start_is_guess =
      !config.constant_velocity || state.T_last_motion.matrix() == Eigen::Matrix4d::Identity();
  const double inlier_ratio = InlierRatio(result);
  return start_is_guess || inlier_ratio < config.wide_start_below_inlier_ratio ||
         inlier_ratio < config.wide_start_below_inlier_drop * state.last_inlier_ratio;
}

}  // namespace sightline::core
