#pragma once
// Pinhole camera with the kind of range it reports. The sensor frame is x right, y down,
// z forward (optical axis); pixel (u, v) has its centre at integer coordinates.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <string>
#include <vector>

namespace sightline::core {

enum class RangeKind {
  kRadial,  // distance along the line of sight from the optical centre (phase ToF, the DP200)
  kZDepth,  // distance along the optical axis (Kinect-style datasets)
};

struct CameraModel {
  int width = 64;
  int height = 64;
  double fx = 61.5;  // focal lengths in pixels (64 px over about 55 degrees)
  double fy = 61.5;
  double cx = 31.5;  // principal point in pixels
  double cy = 31.5;
  RangeKind range_kind = RangeKind::kRadial;

  int PixelCount() const { return width * height; }

  // Direction through pixel (u, v) with z = 1 (not unit length).
  Eigen::Vector3d RayZ1(double u, double v) const { return {(u - cx) / fx, (v - cy) / fy, 1.0}; }
  // Unit line-of-sight direction through pixel (u, v).
  Eigen::Vector3d UnitRay(double u, double v) const { return RayZ1(u, v).normalized(); }

  // Sensor-frame point of pixel (u, v) with the given range (in this camera's range kind), m.
  Eigen::Vector3d Backproject(double u, double v, double range_m) const {
    return range_kind == RangeKind::kRadial ? UnitRay(u, v) * range_m : RayZ1(u, v) * range_m;
  }
  // Range (in this camera's kind) of a sensor-frame point.
  double RangeOf(const Eigen::Vector3d& p_sensor) const {
    return range_kind == RangeKind::kRadial ? p_sensor.norm() : p_sensor.z();
  }
  // Continuous pixel coordinates of a point with z > 0.
  Eigen::Vector2d Project(const Eigen::Vector3d& p_sensor) const {
    return {fx * p_sensor.x() / p_sensor.z() + cx, fy * p_sensor.y() / p_sensor.z() + cy};
  }
  bool IsValid() const { return width > 0 && height > 0 && fx > 0 && fy > 0; }

  // The same camera at 1/2 the resolution (pyramid level): pixel centres stay consistent.
  CameraModel Halved() const {
    CameraModel c = *this;
    c.width = width / 2;
    c.height = height / 2;
    c.fx = fx / 2;
    c.fy = fy / 2;
    c.cx = (cx + 0.5) / 2 - 0.5;
    c.cy = (cy + 0.5) / 2 - 0.5;
    return c;
  }
};

// The sizes a camera may have: what the wire format and sensor files accept (px per side).
inline constexpr int kMaxCameraSidePx = 4096;

// Why `camera` cannot be tracked, or "" when it can. Besides a size of 1..kMaxCameraSidePx px:
// focal lengths that give each axis a field of view of 1-170 deg (beyond, projected pixel
// coordinates leave float's exact range and the association reads outside the image), and the
// principal point on the image (off it, the matrix is for another resolution).
inline std::string CameraProblem(const CameraModel& camera) {
  const CameraModel& c = camera;
  if (c.width < 1 || c.width > kMaxCameraSidePx || c.height < 1 || c.height > kMaxCameraSidePx)
    return "camera: width and height must be 1.." + std::to_string(kMaxCameraSidePx) + " px";
  if (!std::isfinite(c.fx) || !std::isfinite(c.fy) || !std::isfinite(c.cx) || !std::isfinite(c.cy))
    return "camera: fx, fy, cx and cy must be finite numbers";
  // Field of view 2 atan(side / 2f) within 1..170 deg <=> f within side * [0.0437, 57.3].
  auto fov_ok = [](double f, int side) {
    return f >= side / (2 * std::tan(85 * M_PI / 180)) &&
           f <= side / (2 * std::tan(0.5 * M_PI / 180));
  };
  if (!fov_ok(c.fx, c.width) || !fov_ok(c.fy, c.height))
    return "camera: fx and fy must give a field of view of 1-170 deg (fx " + std::to_string(c.fx) +
           " for " + std::to_string(c.width) + " px, fy " + std::to_string(c.fy) + " for " +
           std::to_string(c.height) + " px)";
  if (!(c.cx >= 0 && c.cx <= c.width && c.cy >= 0 && c.cy <= c.height))
    return "camera: the principal point (cx " + std::to_string(c.cx) + ", cy " +
           std::to_string(c.cy) + ") must lie on the " + std::to_string(c.width) + "x" +
           std::to_string(c.height) + " image";
  return "";
}

// The TUM RGB-D benchmark's default Kinect depth camera: 640x480, f = 525 px, z-depth.
inline CameraModel TumKinectCamera() {
  CameraModel camera;
  camera.width = 640;
  camera.height = 480;
  camera.fx = camera.fy = 525.0;
  camera.cx = 319.5;
  camera.cy = 239.5;
  camera.range_kind = RangeKind::kZDepth;
  return camera;
}

// Every pixel's unit line of sight, row-major (a simulator's per-pixel rays, built once).
inline std::vector<Eigen::Vector3d> UnitRays(const CameraModel& camera) {
  std::vector<Eigen::Vector3d> rays;
  rays.reserve(camera.PixelCount());
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u) rays.push_back(camera.UnitRay(u, v));
  return rays;
}

}  // namespace sightline::core
