#include "clients/client/trajectory_formats.hpp"

#include <cstdio>
#include <ostream>

#include "clients/client/covariance.hpp"
#include "clients/client/time_text.hpp"
#include "proto/wire/convert.hpp"

namespace sightline::client {
namespace {

constexpr const char* kAxes[6] = {"tx", "ty", "tz", "rx", "ry", "rz"};

std::string Number(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.15g", v);
  return buffer;
}

// Joins numbers with `separator`.
std::string Join(std::initializer_list<double> values, char separator) {
  std::string out;
  for (double v : values) {
    if (!out.empty()) out += separator;
    out += Number(v);
  }
  return out;
}

}  // namespace

std::optional<TrajectoryFormat> ParseTrajectoryFormat(std::string_view text) {
  if (text == "tum") return TrajectoryFormat::kTum;
  if (text == "kitti") return TrajectoryFormat::kKitti;
  if (text == "csv") return TrajectoryFormat::kCsv;
  return std::nullopt;
}

std::string TumLine(const v1::Pose& pose) {
  const Eigen::Isometry3d T_world_sensor = wire::FromPose(pose);
  Eigen::Quaterniond q(T_world_sensor.linear());
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // the same rotation, the sign core::WriteTum uses
  const Eigen::Vector3d& t = T_world_sensor.translation();
  return SecondsText(pose.capture_time_ns()) + " " +
         Join({t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()}, ' ');
}

std::string KittiLine(const v1::Pose& pose) {
  const Eigen::Isometry3d T_world_sensor = wire::FromPose(pose);
  const Eigen::Matrix3d& R = T_world_sensor.linear();
  const Eigen::Vector3d& t = T_world_sensor.translation();
  return Join({R(0, 0), R(0, 1), R(0, 2), t.x(), R(1, 0), R(1, 1), R(1, 2), t.y(), R(2, 0), R(2, 1),
               R(2, 2), t.z()},
              ' ');
}

std::string CsvHeader() {
  std::string header =
      "seq,epoch,capture_time_ns,t_s,tx,ty,tz,qx,qy,qz,qw,tracked,converged,keyframe,"
      "iterations,inliers,rms_residual_m,min_eigen_ratio,degenerate,icp_ms";
  for (int r = 0; r < 6; ++r)
    for (int c = r; c < 6; ++c) {
      // Appends, not "literal" + string: GCC 12 warns falsely (-Wrestrict) on the latter.
      header += ",cov_";
      header += kAxes[r];
      header += '_';
      header += kAxes[c];
    }
  return header;
}

std::string CsvLine(const v1::Pose& pose) {
  const v1::PoseHealth& h = pose.health();
  const std::string cells[] = {
      std::to_string(pose.seq()),
      std::to_string(pose.epoch()),
      std::to_string(pose.capture_time_ns()),
      SecondsText(pose.capture_time_ns()),
      Join({pose.tx(), pose.ty(), pose.tz(), pose.qx(), pose.qy(), pose.qz(), pose.qw()}, ','),
      h.tracked() ? "1" : "0",
      h.converged() ? "1" : "0",
      h.keyframe() ? "1" : "0",
      std::to_string(h.iterations()),
      std::to_string(h.inliers()),
      Number(h.rms_residual_m()),
      Number(h.min_eigen_ratio()),
      h.degenerate() ? "1" : "0",
      Number(h.icp_ms()),
  };
  std::string line;
  for (const std::string& cell : cells) {
    if (!line.empty()) line += ',';
    line += cell;
  }
  const std::optional<core::Matrix6d> covariance = CovarianceFromInformation(pose.information());
  for (int r = 0; r < 6; ++r)
    for (int c = r; c < 6; ++c) {
      line += ',';
      if (covariance) line += Number((*covariance)(r, c));
    }
  return line;
}

bool WriteTrajectory(std::ostream& out, const v1::Trajectory& trajectory, TrajectoryFormat format) {
  if (format == TrajectoryFormat::kTum) out << "# timestamp tx ty tz qx qy qz qw\n";
  if (format == TrajectoryFormat::kCsv) out << CsvHeader() << '\n';
  for (const v1::Pose& pose : trajectory.poses()) {
    switch (format) {
      case TrajectoryFormat::kTum:
        out << TumLine(pose) << '\n';
        break;
      case TrajectoryFormat::kKitti:
        out << KittiLine(pose) << '\n';
        break;
      case TrajectoryFormat::kCsv:
        out << CsvLine(pose) << '\n';
        break;
    }
  }
  return out.good();
}

}  // namespace sightline::client
