#include "core/map_raster.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace sightline::core {
namespace {

void Blend(RgbImage& image, int u, int v, const Eigen::Vector3i& color, double alpha) {
  if (u < 0 || v < 0 || u >= image.width || v >= image.height) return;
  uint8_t* p = image.At(u, v);
  for (int c = 0; c < 3; ++c)
    p[c] = static_cast<uint8_t>(std::lround((1 - alpha) * p[c] + alpha * color[c]));
}

void Dot(RgbImage& image, double u, double v, double radius, const Eigen::Vector3i& color) {
  const int r = static_cast<int>(std::ceil(radius));
  for (int dv = -r; dv <= r; ++dv)
    for (int du = -r; du <= r; ++du)
      if (du * du + dv * dv <= radius * radius)
        Blend(image, static_cast<int>(std::lround(u)) + du, static_cast<int>(std::lround(v)) + dv,
              color, 1.0);
}

// A thick line: dots every half pixel (simple, and plenty fast for trajectories).
void Line(RgbImage& image, Eigen::Vector2d a, Eigen::Vector2d b, double radius,
          const Eigen::Vector3i& color) {
  const double length = (b - a).norm();
  const int steps = std::max(1, static_cast<int>(std::ceil(2 * length)));
  for (int i = 0; i <= steps; ++i) {
    const Eigen::Vector2d p = a + (b - a) * (static_cast<double>(i) / steps);
    Dot(image, p.x(), p.y(), radius, color);
  }
}

}  // namespace

RgbImage PlotTopDown(const TriangleMesh& mesh, const std::vector<PlotLine>& lines, int width_px) {
  // Extent in the ground plane (x, z) of everything drawn.
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  const auto extend = [&](double x, double z) {
    lo = lo.cwiseMin(Eigen::Vector2d(x, z));
    hi = hi.cwiseMax(Eigen::Vector2d(x, z));
  };
  for (const Eigen::Vector3f& v : mesh.vertices)
    if (v.allFinite()) extend(v.x(), v.z());
  for (const PlotLine& line : lines)
    for (const StampedPose& p : line.poses)
      extend(p.T_world_sensor.translation().x(), p.T_world_sensor.translation().z());
  if (!(lo.array() <= hi.array()).all()) {
    lo = Eigen::Vector2d(-1, -1);
    hi = Eigen::Vector2d(1, 1);
  }
  const Eigen::Vector2d span = (hi - lo).cwiseMax(Eigen::Vector2d(0.5, 0.5));
  const double margin_px = 24;
  const double scale = (width_px - 2 * margin_px) / span.x();  // px per metre, both axes
  const int height_px =
      std::clamp(static_cast<int>(std::lround(span.y() * scale + 2 * margin_px)), 64, 4 * width_px);
  const double scale_used = std::min(scale, (height_px - 2 * margin_px) / span.y());
  // World x to the right, world z (forward) up.
  const auto to_pixel = [&](double x, double z) {
    return Eigen::Vector2d(margin_px + (x - lo.x()) * scale_used,
                           height_px - margin_px - (z - lo.y()) * scale_used);
  };

  RgbImage image(width_px, height_px, 255);
  std::vector<int> density(static_cast<size_t>(width_px) * height_px, 0);
  for (const Eigen::Vector3f& v : mesh.vertices) {
    if (!v.allFinite()) continue;
    const Eigen::Vector2d p = to_pixel(v.x(), v.z());
    const int u = static_cast<int>(p.x()), w = static_cast<int>(p.y());
    if (u >= 0 && w >= 0 && u < width_px && w < height_px)
      ++density[static_cast<size_t>(w) * width_px + u];
  }
  for (int w = 0; w < height_px; ++w)
    for (int u = 0; u < width_px; ++u) {
      const int n = density[static_cast<size_t>(w) * width_px + u];
      if (n == 0) continue;
      const uint8_t gray = static_cast<uint8_t>(std::max(40.0, 200.0 - 40.0 * std::log2(1.0 + n)));
      uint8_t* px = image.At(u, w);
      px[0] = px[1] = px[2] = gray;
    }
  for (const PlotLine& line : lines) {
    for (size_t i = 1; i < line.poses.size(); ++i) {
      const Eigen::Vector3d a = line.poses[i - 1].T_world_sensor.translation();
      const Eigen::Vector3d b = line.poses[i].T_world_sensor.translation();
      Line(image, to_pixel(a.x(), a.z()), to_pixel(b.x(), b.z()), line.radius_px, line.color);
    }
    if (!line.poses.empty()) {
      const Eigen::Vector3d s = line.poses.front().T_world_sensor.translation();
      const Eigen::Vector2d p = to_pixel(s.x(), s.z());
      Dot(image, p.x(), p.y(), 3 * line.radius_px, line.color);
    }
  }
  // 1 m scale bar.
  const Eigen::Vector2d bar(margin_px, height_px - margin_px / 2);
  Line(image, bar, bar + Eigen::Vector2d(scale_used, 0), 1.0, Eigen::Vector3i(0, 0, 0));
  return image;
}

RgbImage RenderMesh(const TriangleMesh& mesh, int width_px, int height_px) {
  RgbImage image(width_px, height_px, 250);
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3f& v : mesh.vertices)
    if (v.allFinite()) box.extend(v.cast<double>());
  if (box.isEmpty() || mesh.triangles.empty()) return image;
  const Eigen::Vector3d center = box.center();
  const double radius = std::max(0.5, 0.5 * box.diagonal().norm());
  // Eye above (world up is -y) and behind (-z) the centre, looking at it.
  const Eigen::Vector3d eye = center + radius * Eigen::Vector3d(-0.35, -1.1, -1.3);
  const Eigen::Vector3d forward = (center - eye).normalized();
  const Eigen::Vector3d right = forward.cross(Eigen::Vector3d(0, -1, 0)).normalized();
  const Eigen::Vector3d down = forward.cross(right);  // image v grows downwards
  const double focal = 0.5 * width_px / std::tan(0.5 * 55.0 * M_PI / 180.0);
  const Eigen::Vector3d light = Eigen::Vector3d(0.3, -1.0, 0.4).normalized();

  std::vector<float> depth(static_cast<size_t>(width_px) * height_px,
                           std::numeric_limits<float>::infinity());
  std::vector<Eigen::Vector3d> projected(mesh.vertices.size());
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3d d = mesh.vertices[i].cast<double>() - eye;
    const double z = d.dot(forward);
    projected[i] = Eigen::Vector3d(0.5 * width_px + focal * d.dot(right) / z,
                                   0.5 * height_px + focal * d.dot(down) / z, z);
  }
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Eigen::Vector3d& a = projected[t.x()];
    const Eigen::Vector3d& b = projected[t.y()];
    const Eigen::Vector3d& c = projected[t.z()];
    if (!(a.z() > 0.05 && b.z() > 0.05 && c.z() > 0.05) || !a.allFinite() || !b.allFinite() ||
        !c.allFinite())
      continue;
    const Eigen::Vector3d wa = mesh.vertices[t.x()].cast<double>();
    Eigen::Vector3d normal =
        (mesh.vertices[t.y()].cast<double>() - wa).cross(mesh.vertices[t.z()].cast<double>() - wa);
    if (normal.norm() == 0) continue;
    normal.normalize();
    const double shade = 0.25 + 0.75 * std::abs(normal.dot(light));
    // Tint by height: floor warm, ceiling cool (world up is -y).
    const double h =
        std::clamp((box.max().y() - (wa.y())) / std::max(1e-6, box.sizes().y()), 0.0, 1.0);
    const Eigen::Vector3d tint(0.85 - 0.3 * h, 0.8, 0.65 + 0.3 * h);
    const Eigen::Vector3i color = (255 * shade * tint).cast<int>().cwiseMin(255);
    const int u0 = std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}))));
    const int u1 =
        std::min(width_px - 1, static_cast<int>(std::ceil(std::max({a.x(), b.x(), c.x()}))));
    const int v0 = std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}))));
    const int v1 =
        std::min(height_px - 1, static_cast<int>(std::ceil(std::max({a.y(), b.y(), c.y()}))));
    const double area = (b.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (b.y() - a.y());
    if (std::abs(area) < 1e-12) continue;
    for (int v = v0; v <= v1; ++v)
      for (int u = u0; u <= u1; ++u) {
        const double px = u + 0.5, py = v + 0.5;
        const double w0 = ((b.x() - px) * (c.y() - py) - (c.x() - px) * (b.y() - py)) / area;
        const double w1 = ((c.x() - px) * (a.y() - py) - (a.x() - px) * (c.y() - py)) / area;
        const double w2 = 1 - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        const float z = static_cast<float>(w0 * a.z() + w1 * b.z() + w2 * c.z());
        float& zbuf = depth[static_cast<size_t>(v) * width_px + u];
        if (z >= zbuf) continue;
        zbuf = z;
        uint8_t* p = image.At(u, v);
        for (int k = 0; k < 3; ++k) p[k] = static_cast<uint8_t>(color[k]);
      }
  }
  return image;
}

}  // namespace sightline::core
