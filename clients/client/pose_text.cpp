#include "clients/client/pose_text.hpp"

#include <cmath>
#include <cstdio>
#include <numbers>

#include "clients/client/time_text.hpp"
#include "proto/wire/convert.hpp"

namespace sightline::client {

double YawDeg(const Eigen::Isometry3d& T_world_sensor) {
  const Eigen::Vector3d view = core::ViewDirection(T_world_sensor);
  // A left turn by theta about up = -y takes +z to (-sin theta, 0, cos theta).
  const double yaw_deg = std::atan2(-view.x(), view.z()) * 180.0 / std::numbers::pi;
  return yaw_deg == -180.0 ? 180.0 : yaw_deg;
}

std::string WatchHeader() {
  char buffer[160];
  std::snprintf(buffer, sizeof buffer, "%8s %20s %9s %9s %9s %8s %8s %8s %10s %-10s %s", "seq",
                "time_s", "x_m", "y_m", "z_m", "yaw_deg", "inliers", "rms_mm", "min_eig",
                "degenerate", "tracked");
  return buffer;
}

std::string WatchLine(const v1::Pose& pose) {
  const Eigen::Isometry3d T_world_sensor = wire::FromPose(pose);
  const v1::PoseHealth& h = pose.health();
  char buffer[256];
  std::snprintf(buffer, sizeof buffer,
                "%8llu %20s %9.4f %9.4f %9.4f %8.2f %8u %8.3f %10.3g %-10s %s",
                static_cast<unsigned long long>(pose.seq()),
                SecondsText(pose.capture_time_ns()).c_str(), pose.tx(), pose.ty(), pose.tz(),
                YawDeg(T_world_sensor), h.inliers(), 1e3 * h.rms_residual_m(), h.min_eigen_ratio(),
                h.degenerate() ? "degenerate" : "-", h.tracked() ? "yes" : "no");
  return buffer;
}

std::string PoseAtText(const v1::PoseAtResponse& response) {
  const v1::Pose& pose = response.pose();
  const Eigen::Isometry3d T_world_sensor = wire::FromPose(pose);
  Eigen::Quaterniond q(T_world_sensor.linear());
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // the sign TUM files use
  char buffer[512];
  std::snprintf(buffer, sizeof buffer,
                "time_s: %s\n"
                "between_seqs: %llu %llu\n"
                "position_m: %.6f %.6f %.6f\n"
                "quaternion_xyzw: %.9f %.9f %.9f %.9f\n"
                "yaw_deg: %.3f\n",
                SecondsText(pose.capture_time_ns()).c_str(),
                static_cast<unsigned long long>(response.before_seq()),
                static_cast<unsigned long long>(response.after_seq()), pose.tx(), pose.ty(),
                pose.tz(), q.x(), q.y(), q.z(), q.w(), YawDeg(T_world_sensor));
  return buffer;
}

}  // namespace sightline::client
