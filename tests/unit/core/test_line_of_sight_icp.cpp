// Line-of-sight ICP pieces that need no simulator: the error term's Jacobian, the association
// against a brute-force ray-triangle oracle, meshing orientation, and bad-data behaviour.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "core/line_of_sight_icp.hpp"
#include "core/point_to_plane.hpp"
#include "core/range_meshing.hpp"
#include "test_cameras.hpp"

namespace sightline::core {
namespace {

using test::SmallCamera;

// A smooth bumpy surface with a depth step, so some quads are not surface.
RangeImage BumpyImage(const CameraModel& camera, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> phase(0, 6.28);
  const double a = phase(rng), b = phase(rng);
  RangeImage image(camera.width, camera.height);
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u) {
      double r = 1.5 + 0.05 * std::sin(0.4 * u + a) + 0.04 * std::cos(0.3 * v + b);
      if (u > camera.width * 2 / 3) r += 1.5;  // a depth discontinuity (beyond 80 deg slope)
      image.range_m[image.Index(u, v)] = static_cast<float>(r);
    }
  image.range_m[image.Index(3, 4)] = kInvalidRange;  // a hole
  return image;
}

// Moller-Trumbore: distance along the unit ray to the triangle, if hit.
std::optional<double> RayTriangle(const Eigen::Vector3d& dir, const Eigen::Vector3d& a,
                                  const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d e1 = b - a, e2 = c - a, p = dir.cross(e2);
  const double det = e1.dot(p);
  if (std::abs(det) < 1e-12) return std::nullopt;
  const Eigen::Vector3d s = -a;  // ray origin is the sensor centre
  const double bu = s.dot(p) / det;
  const Eigen::Vector3d q = s.cross(e1);
  const double bv = dir.dot(q) / det;
  if (bu < 0 || bv < 0 || bu + bv > 1) return std::nullopt;
  const double t = e2.dot(q) / det;
  return t > 0 ? std::optional<double>(t) : std::nullopt;
}

// Exhaustive search over every surface triangle of the frame.
std::optional<Eigen::Vector3d> BruteForceHit(const SurfaceFrame& scene, const Eigen::Vector3d& x) {
  const int w = scene.width();
  const Eigen::Vector3d dir = x.normalized();
  std::optional<double> best;
  for (int j = 0; j + 1 < scene.height(); ++j)
    for (int i = 0; i + 1 < w; ++i) {
      const int p00 = j * w + i, p10 = p00 + 1, p01 = p00 + w, p11 = p01 + 1;
      const uint8_t bits = scene.triangles[scene.QuadIndex(i, j)];
      auto P = [&](int k) { return scene.points[k].cast<double>().eval(); };
      for (int tri = 0; tri < 2; ++tri) {
        if (!(bits & (tri == 0 ? kTriangleA : kTriangleB))) continue;
        const auto t = tri == 0 ? RayTriangle(dir, P(p00), P(p10), P(p11))
                                : RayTriangle(dir, P(p00), P(p11), P(p01));
        if (t && (!best || *t < *best)) best = t;
      }
    }
  if (!best) return std::nullopt;
  return dir * *best;
}

TEST(PointToPlane, JacobianMatchesCentralDifferences) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0, 1);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Isometry3d T =
        MakePose({g(rng), g(rng), g(rng)}, {0.3 * g(rng), 0.3 * g(rng), 0.3 * g(rng)});
    const Eigen::Vector3d x_model(g(rng), g(rng), 2 + g(rng));
    const Eigen::Vector3d n_model = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    const Eigen::Vector3d y(g(rng), g(rng), 2 + g(rng));
    const PointToPlaneTerm<double> term =
        LinearizePointToPlane<double>(T * x_model, T.linear() * n_model, y);
    EXPECT_NEAR(term.residual_m, PointToPlaneResidual(T, x_model, n_model, y), 1e-12);
    const double h = 1e-6;
    for (int k = 0; k < 6; ++k) {
      Vector6d d = Vector6d::Zero();
      d(k) = h;
      const double numeric = (PointToPlaneResidual(ExpSE3(d) * T, x_model, n_model, y) -
                              PointToPlaneResidual(ExpSE3(-d) * T, x_model, n_model, y)) /
                             (2 * h);
      // Central differences: O(h^2) truncation plus ~1e-16/h rounding, so 1e-8 is ample.
      EXPECT_NEAR(term.jacobian(k), numeric, 1e-8) << "component " << k;
    }
  }
}

TEST(LineOfSight, AssociationMatchesBruteForceRayTriangleOracle) {
  const CameraModel camera = SmallCamera(20, 16);
  const SurfaceFrame scene = PrepareSurface(BumpyImage(camera, 5), camera, KinectDepthNoise());
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> pixel_u(-2, camera.width + 1),
      pixel_v(-2, camera.height + 1), range(0.5, 3.0);
  int hits = 0, misses = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const Eigen::Vector3d x = camera.Backproject(pixel_u(rng), pixel_v(rng), range(rng));
    const auto fast = IntersectLineOfSight(scene, x.cast<float>());
    const auto oracle = BruteForceHit(scene, x);
    if (fast) {
      ASSERT_TRUE(oracle.has_value()) << "fast path found a hit the oracle did not";
      // Float vertex maps: intersections agree to float rounding at ~2 m.
      EXPECT_LT((fast->y_scene.cast<double>() - *oracle).norm(), 2e-5);
      ++hits;
    } else if (oracle) {
      // Only grazing rays may be dropped by the fast path (documented rejection).
      ++misses;
    }
  }
  EXPECT_GT(hits, 1000);
  EXPECT_EQ(misses, 0);
}

TEST(LineOfSight, DepthDiscontinuityIsNotSurface) {
  const CameraModel camera = SmallCamera(20, 16);
  const SurfaceFrame scene = PrepareSurface(BumpyImage(camera, 5), camera, KinectDepthNoise());
  const int step_u = camera.width * 2 / 3;  // quads between u = step and step + 1 span the jump
  for (int j = 0; j + 1 < camera.height; ++j)
    EXPECT_EQ(scene.triangles[scene.QuadIndex(step_u, j)], 0) << "row " << j;
  // The hole at (3, 4) removes the triangles of the four quads around it.
  EXPECT_EQ(scene.triangles[scene.QuadIndex(3, 4)], 0);
  EXPECT_EQ(scene.triangles[scene.QuadIndex(2, 3)] & kTriangleA, 0);
}

TEST(LineOfSightIcp, AllInvalidImageIsNotConverged) {
  const CameraModel camera = SmallCamera(32, 24);
  const SurfaceFrame scene = PrepareSurface(BumpyImage(camera, 1), camera, KinectDepthNoise());
  const SurfaceFrame empty = PrepareSurface(RangeImage(32, 24), camera, KinectDepthNoise());
  for (const auto& [model, target] : {std::pair{&empty, &scene}, std::pair{&scene, &empty}}) {
    const IcpResult r = AlignLineOfSight(*model, *target, Eigen::Isometry3d::Identity(), {});
    EXPECT_FALSE(r.converged);
    EXPECT_EQ(r.inliers, 0);
    EXPECT_TRUE(r.T_scene_model.isApprox(Eigen::Isometry3d::Identity()));
  }
}

TEST(LineOfSightIcp, TheIncidenceShareOfSigmaWeighsObliquePixelsMore) {
  // A plane seen obliquely (its normal 30-82 deg off the lines of sight), aligned to itself: the
  // information along the normal is sum 1/sigma^2 over the pairs. With min_incidence_cos < 1
  // each pixel's sigma is its range sigma times max(|cos|, floor), so the information grows by
  // the mean of 1/max(|cos|, floor)^2, weighted by 1/sigma^2.
  const CameraModel camera = SmallCamera(40, 30);
  const Eigen::Vector3d n = Eigen::Vector3d(std::sin(0.96), 0, -std::cos(0.96));  // 55 deg tilt
  RangeImage image(camera.width, camera.height);
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u) {
      const Eigen::Vector3d ray = camera.UnitRay(u, v);
      // The plane n . p = -1.2 m: the ray meets it at t = -1.2 / (n . ray).
      const double t = -1.2 / n.dot(ray);
      image.range_m[image.Index(u, v)] =
          static_cast<float>(camera.range_kind == RangeKind::kRadial ? t : t * ray.z());
    }
  const SurfaceFrame frame = PrepareSurface(image, camera, NoiseModel{});
  IcpConfig config;
  config.weighting = Weighting::kInverseVariance;
  const IcpResult plain = AlignLineOfSight(frame, frame, Eigen::Isometry3d::Identity(), config);
  config.min_incidence_cos = 0.3;
  const IcpResult oblique = AlignLineOfSight(frame, frame, Eigen::Isometry3d::Identity(), config);
  ASSERT_TRUE(plain.converged && oblique.converged);
  ASSERT_EQ(plain.inliers, oblique.inliers);
  double sum_w = 0, sum_w_scaled = 0;
  for (size_t k = 0; k < frame.points.size(); ++k) {
    if (!frame.normals[k].allFinite()) continue;
    const double c = std::max(
        std::abs(static_cast<double>(frame.normals[k].dot(frame.points[k].normalized()))), 0.3);
    const double w = 1.0 / (static_cast<double>(frame.sigma_m[k]) * frame.sigma_m[k]);
    sum_w += w;
    sum_w_scaled += w / (c * c);
  }
  const double along_n_plain = n.transpose() * plain.information.topLeftCorner<3, 3>() * n;
  const double along_n_oblique = n.transpose() * oblique.information.topLeftCorner<3, 3>() * n;
  std::printf("information along the normal grew %.3fx, expected %.3fx\n",
              along_n_oblique / along_n_plain, sum_w_scaled / sum_w);
  EXPECT_GT(sum_w_scaled / sum_w, 1.5);
  EXPECT_NEAR(along_n_oblique / along_n_plain, sum_w_scaled / sum_w, 0.05 * sum_w_scaled / sum_w);
}

TEST(RangeMeshing, TrianglesFaceTheSensorAndSkipDiscontinuities) {
  const CameraModel camera = SmallCamera(20, 16);
  const SurfaceFrame frame = PrepareSurface(BumpyImage(camera, 2), camera, KinectDepthNoise());
  const TriangleMesh mesh = MeshSurface(frame);
  int surface_triangles = 0;
  for (uint8_t bits : frame.triangles) surface_triangles += (bits & 1) + ((bits >> 1) & 1);
  ASSERT_EQ(static_cast<int>(mesh.triangles.size()), surface_triangles);
  ASSERT_TRUE(mesh.HasNormals());
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f a = mesh.vertices[t(0)], b = mesh.vertices[t(1)], c = mesh.vertices[t(2)];
    EXPECT_GT((b - a).cross(c - a).dot(-a), 0) << "triangle faces away from the sensor";
    // No triangle bridges the 1.5 m step.
    const float span =
        std::max({a.norm(), b.norm(), c.norm()}) - std::min({a.norm(), b.norm(), c.norm()});
    EXPECT_LT(span, 0.3f);
  }
  const Eigen::Isometry3d T = MakePose({1, 2, 3}, {0, 0.5, 0});
  const TriangleMesh world = MeshSurfaceInWorld(frame, T);
  EXPECT_LT((world.vertices[7] - (T * mesh.vertices[7].cast<double>()).cast<float>()).norm(), 1e-5);
}

}  // namespace
}  // namespace sightline::core
