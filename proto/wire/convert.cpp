#include "proto/wire/convert.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace sightline::wire {
namespace {

std::vector<double> ToVector(const google::protobuf::RepeatedField<double>& field) {
  return {field.begin(), field.end()};
}

void SetRepeated(const std::vector<double>& values, google::protobuf::RepeatedField<double>* out) {
  out->Clear();
  for (double v : values) out->Add(v);
}

std::string Spline(const google::protobuf::RepeatedField<double>& xs,
                   const google::protobuf::RepeatedField<double>& ys, const char* name,
                   core::CubicSpline* out) {
  if (xs.size() != ys.size()) return std::string(name) + ": knots and values differ in length";
  if (xs.size() < 2) return std::string(name) + ": needs at least 2 knots";
  for (int i = 0; i < xs.size(); ++i) {
    if (!std::isfinite(xs[i]) || !std::isfinite(ys[i]))
      return std::string(name) + ": values must be finite";
    if (i > 0 && !(xs[i] > xs[i - 1]))
      return std::string(name) + ": knots must be strictly increasing";
  }
  *out = core::CubicSpline(ToVector(xs), ToVector(ys));
  return "";
}

}  // namespace

v1::Camera ToProto(const core::CameraModel& camera) {
  v1::Camera out;
  out.set_width(static_cast<uint32_t>(camera.width));
  out.set_height(static_cast<uint32_t>(camera.height));
  out.set_fx(camera.fx);
  out.set_fy(camera.fy);
  out.set_cx(camera.cx);
  out.set_cy(camera.cy);
  out.set_range_kind(camera.range_kind == core::RangeKind::kRadial ? v1::RANGE_KIND_RADIAL
                                                                   : v1::RANGE_KIND_Z_DEPTH);
  return out;
}

v1::NoiseModel ToProto(const core::NoiseModel& noise) {
  v1::NoiseModel out;
  out.set_kind(noise.kind == core::NoiseKind::kIntensity ? v1::NOISE_KIND_INTENSITY
                                                         : v1::NOISE_KIND_DEPTH);
  SetRepeated(noise.sigma_of_intensity.xs(), out.mutable_sigma_intensity_knots());
  SetRepeated(noise.sigma_of_intensity.ys(), out.mutable_sigma_m());
  SetRepeated(noise.bias_of_intensity.xs(), out.mutable_bias_intensity_knots());
  SetRepeated(noise.bias_of_intensity.ys(), out.mutable_bias_m());
  out.set_min_intensity(noise.min_intensity);
  out.set_max_intensity(noise.max_intensity);
  out.set_depth_sigma_a_m(noise.depth_sigma_a_m);
  out.set_depth_sigma_b_per_m(noise.depth_sigma_b_per_m);
  out.set_depth_sigma_z0_m(noise.depth_sigma_z0_m);
  out.set_min_sigma_m(noise.min_sigma_m);
  return out;
}

std::string FromProto(const v1::Camera& in, core::CameraModel* out) {
  if (in.width() < 1 || in.width() > 4096 || in.height() < 1 || in.height() > 4096)
    return "camera: width and height must be 1..4096";
  if (!(in.fx() > 0) || !(in.fy() > 0) || !std::isfinite(in.fx()) || !std::isfinite(in.fy()))
    return "camera: fx and fy must be positive";
  if (!std::isfinite(in.cx()) || !std::isfinite(in.cy())) return "camera: cx and cy must be finite";
  if (in.range_kind() != v1::RANGE_KIND_RADIAL && in.range_kind() != v1::RANGE_KIND_Z_DEPTH)
    return "camera: range_kind must be RADIAL or Z_DEPTH";
  core::CameraModel camera;
  camera.width = static_cast<int>(in.width());
  camera.height = static_cast<int>(in.height());
  camera.fx = in.fx();
  camera.fy = in.fy();
  camera.cx = in.cx();
  camera.cy = in.cy();
  camera.range_kind = in.range_kind() == v1::RANGE_KIND_RADIAL ? core::RangeKind::kRadial
                                                               : core::RangeKind::kZDepth;
  if (std::string problem = core::CameraProblem(camera); !problem.empty()) return problem;
  *out = camera;
  return "";
}

std::string FromProto(const v1::NoiseModel& in, core::NoiseModel* out) {
  core::NoiseModel noise;
  if (in.kind() == v1::NOISE_KIND_INTENSITY) {
    noise.kind = core::NoiseKind::kIntensity;
    std::string error =
        Spline(in.sigma_intensity_knots(), in.sigma_m(), "noise.sigma", &noise.sigma_of_intensity);
    if (error.empty())
      error =
          Spline(in.bias_intensity_knots(), in.bias_m(), "noise.bias", &noise.bias_of_intensity);
    if (!error.empty()) return error;
  } else if (in.kind() == v1::NOISE_KIND_DEPTH) {
    noise.kind = core::NoiseKind::kDepth;
  } else {
    return "noise: kind must be INTENSITY or DEPTH";
  }
  noise.min_intensity = in.min_intensity();
  noise.max_intensity = in.max_intensity();
  noise.depth_sigma_a_m = in.depth_sigma_a_m();
  noise.depth_sigma_b_per_m = in.depth_sigma_b_per_m();
  noise.depth_sigma_z0_m = in.depth_sigma_z0_m();
  noise.min_sigma_m = in.min_sigma_m();
  const std::string error = noise.Validate();
  if (!error.empty()) return "noise: " + error;
  *out = std::move(noise);
  return "";
}

std::string ValidateSensor(const v1::SensorDescription& sensor) {
  if (sensor.name().size() > 256) return "sensor: name must be at most 256 characters";
  if (!sensor.has_camera()) return "sensor: camera is missing";
  if (!sensor.has_noise()) return "sensor: noise model is missing";
  core::CameraModel camera;
  core::NoiseModel noise;
  std::string error = FromProto(sensor.camera(), &camera);
  if (error.empty()) error = FromProto(sensor.noise(), &noise);
  return error;
}

v1::Pose ToPose(const core::TrackedFrame& frame, uint64_t epoch, uint64_t seq, double icp_ms,
                bool with_information) {
  v1::Pose pose;
  pose.set_epoch(epoch);
  pose.set_seq(seq);
  pose.set_capture_time_ns(frame.t_capture_ns);
  const Eigen::Vector3d t = frame.T_world_sensor.translation();
  const Eigen::Quaterniond q(frame.T_world_sensor.rotation());
  pose.set_tx(t.x());
  pose.set_ty(t.y());
  pose.set_tz(t.z());
  pose.set_qw(q.w());
  pose.set_qx(q.x());
  pose.set_qy(q.y());
  pose.set_qz(q.z());
  v1::PoseHealth* health = pose.mutable_health();
  health->set_tracked(frame.tracked);
  health->set_converged(frame.icp.converged);
  health->set_keyframe(frame.keyframe);
  health->set_iterations(static_cast<uint32_t>(frame.icp.iterations));
  health->set_inliers(static_cast<uint32_t>(frame.icp.inliers));
  health->set_rms_residual_m(frame.icp.rms_residual_m);
  health->set_min_eigen_ratio(frame.icp.degeneracy.min_eigen_ratio);
  health->set_degenerate(frame.icp.degeneracy.degenerate);
  health->set_icp_ms(icp_ms);
  health->set_lost(frame.lost);
  health->set_reanchored(frame.reanchored);
  health->set_samples(static_cast<uint32_t>(frame.icp.samples));
  if (with_information)
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 6; ++c) pose.add_information(frame.icp.information(r, c));
  return pose;
}

Eigen::Isometry3d FromPose(const v1::Pose& pose) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(pose.qw(), pose.qx(), pose.qy(), pose.qz())
                   .normalized()
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(pose.tx(), pose.ty(), pose.tz());
  return T;
}

std::string ValidateSessionName(const std::string& name) {
  if (name.empty() || name.size() > 64) return "session name must be 1..64 characters";
  if (name[0] == '.' || name[0] == '-') return "session name must not start with '.' or '-'";
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '_' || c == '-';
    if (!ok) return "session name may contain only letters, digits, '.', '_' and '-'";
  }
  return "";
}

}  // namespace sightline::wire
