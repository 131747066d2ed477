// The frame preparation kernels (Downsample2x, EstimateNormals, PrepareSurface's triangles) are
// written for speed; these tests hold them to the plain per-pixel definitions, written out here
// the obvious way, on frames with noise, holes, depth jumps and image borders: bit-identical, and
// normals to rounding. Normals estimated only at a sample grid are bit-identical to the full
// estimate there, and CompleteNormals gives the full estimate.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <optional>
#include <random>

#include "core/normals.hpp"
#include "core/range_image.hpp"
#include "core/sim/dp200_noise_model.hpp"
#include "core/surface_frame.hpp"
#include "test_cameras.hpp"

namespace sightline::core {
namespace {

using test::SmallCamera;

// A slanted wall with a box in front (a depth jump), range noise, 8 % holes, and intensities.
RangeImage TestFrame(int width, int height, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0.0f, 0.004f);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  RangeImage image(width, height, true);
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u) {
      const int k = image.Index(u, v);
      const bool box = u > width / 3 && u < width / 2 && v > height / 4 && v < 3 * height / 4;
      const float range = box ? 0.8f : 1.5f + 0.6f * static_cast<float>(u) / width;
      image.range_m[k] = unit(rng) < 0.08f ? kInvalidRange : range + noise(rng);
      image.intensity[k] = 100.0f + 300.0f * unit(rng);
    }
  return image;
}

bool SameFloat(float a, float b) {
  return std::memcmp(&a, &b, sizeof a) == 0 || (a != a && b != b);
}

// Downsample2x by its definition: the mean of the 2x2 block's pixels within max_jump of the
// nearest, when at least 3 of the 4 are.
RangeImage ReferenceDownsample(const RangeImage& image, float max_jump_m) {
  RangeImage out(image.width / 2, image.height / 2, image.HasIntensity());
  for (int v = 0; v < out.height; ++v)
    for (int u = 0; u < out.width; ++u) {
      std::vector<std::pair<float, float>> valid;
      for (int dv = 0; dv < 2; ++dv)
        for (int du = 0; du < 2; ++du) {
          const int idx = image.Index(2 * u + du, 2 * v + dv);
          if (std::isfinite(image.range_m[idx]))
            valid.emplace_back(image.range_m[idx], image.intensity[idx]);
        }
      if (valid.empty()) continue;
      float nearest = valid[0].first;
      for (const auto& [r, i] : valid) nearest = std::min(nearest, r);
      float sum_r = 0, sum_i = 0;
      int kept = 0;
      for (const auto& [r, i] : valid)
        if (r - nearest <= max_jump_m) sum_r += r, sum_i += i, ++kept;
      if (kept < 3) continue;
      out.range_m[out.Index(u, v)] = sum_r / kept;
      out.intensity[out.Index(u, v)] = sum_i / kept;
    }
  return out;
}

// EstimateNormals by its definition: per axis the widest baseline whose neighbours are on the
// surface, central where both are, one-sided where one is.
std::vector<Eigen::Vector3f> ReferenceNormals(const VertexMap& vertices,
                                              const std::vector<float>& range,
                                              const ContinuityTest& continuous, int radius) {
  const int w = vertices.width, h = vertices.height;
  const auto& p = vertices.points;
  std::vector<Eigen::Vector3f> normals(p.size(), Eigen::Vector3f::Constant(kInvalidRange));
  auto tangent = [&](int k, int step, int pixels, bool has_prev,
                     bool has_next) -> std::optional<Eigen::Vector3f> {
    const bool prev = has_prev && continuous.Continuous(range[k], range[k - step], pixels);
    const bool next = has_next && continuous.Continuous(range[k], range[k + step], pixels);
    if (prev && next) return p[k + step] - p[k - step];
    if (next) return p[k + step] - p[k];
    if (prev) return p[k] - p[k - step];
    return std::nullopt;
  };
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const int k = v * w + u;
      if (!std::isfinite(range[k])) continue;
      std::optional<Eigen::Vector3f> du, dv;
      for (int r = radius; r >= 1 && !du; --r) du = tangent(k, r, r, u >= r, u + r < w);
      for (int r = radius; r >= 1 && !dv; --r) dv = tangent(k, r * w, r, v >= r, v + r < h);
      if (!du || !dv) continue;
      Eigen::Vector3f n = du->cross(*dv);
      const float norm = n.norm();
      if (!(norm > 0)) continue;
      n /= norm;
      normals[k] = n.dot(p[k]) > 0 ? -n : n;
    }
  return normals;
}

TEST(SurfacePreparation, DownsampleEqualsItsDefinition) {
  // 70 px: 35 output pixels, so a row ends in a partial group of four.
  for (const auto& [w, h] : {std::pair{64, 64}, {65, 47}, {70, 47}, {320, 240}}) {
    const RangeImage image = TestFrame(w, h, 7u + w);
    const RangeImage got = Downsample2x(image, 0.03f);
    const RangeImage want = ReferenceDownsample(image, 0.03f);
    ASSERT_EQ(got.width, want.width);
    ASSERT_EQ(got.height, want.height);
    int valid = 0, mismatches = 0;
    for (size_t k = 0; k < got.range_m.size(); ++k) {
      valid += std::isfinite(want.range_m[k]) ? 1 : 0;
      if (!SameFloat(got.range_m[k], want.range_m[k]) ||
          !SameFloat(got.intensity[k], want.intensity[k]))
        ++mismatches;
    }
    EXPECT_EQ(mismatches, 0) << w << "x" << h;
    // The frame exercises both outcomes: blocks kept and blocks dropped (holes, the box's edge).
    EXPECT_GT(valid, static_cast<int>(got.range_m.size() / 2));
    EXPECT_LT(valid, static_cast<int>(got.range_m.size()));
  }
}

TEST(SurfacePreparation, NormalsEqualTheirDefinition) {
  for (const auto& [w, h, radius] : {std::tuple{64, 64, 2}, {65, 47, 3}, {320, 240, 10}}) {
    const CameraModel camera = SmallCamera(w, h);
    const RangeImage image = TestFrame(w, h, 11u + w);
    const VertexMap vertices = ComputeVertexMap(image, camera);
    const ContinuityTest continuous(camera, ContinuityConfig{});
    const auto got = EstimateNormals(vertices, image.range_m, continuous, radius);
    const auto want = ReferenceNormals(vertices, image.range_m, continuous, radius);
    ASSERT_EQ(got.size(), want.size());
    int mismatches = 0, valid = 0;
    for (size_t k = 0; k < got.size(); ++k) {
      valid += want[k].allFinite() ? 1 : 0;
      // The same pixels have a normal, and the same one to rounding: a few differ from this
      // file's Eigen expressions in the last bit or two.
      const bool same = want[k].allFinite()
                            ? got[k].allFinite() && (got[k] - want[k]).norm() < 1e-6f
                            : !got[k].allFinite();
      mismatches += same ? 0 : 1;
    }
    EXPECT_EQ(mismatches, 0) << w << "x" << h << " radius " << radius;
    EXPECT_GT(valid, static_cast<int>(got.size() * 3 / 4));
  }
}

TEST(SurfacePreparation, NormalsOfANarrowerBaselineAreRedoneWhenTheFrameBecomesAScene) {
  // The tracker may prepare a frame to be aligned with a narrower normal baseline than a scene's
  // (TrackerConfig::aligned_normal_radius_px); as a scene it must have exactly the normals of the
  // surface's own baseline, also where every pixel already has one (stride 1: 64x64).
  for (const auto& [w, h, stride] : {std::tuple{64, 64, 1}, {320, 240, 4}}) {
    const CameraModel camera = SmallCamera(w, h);
    const RangeImage image = TestFrame(w, h, 5u + w);
    const NoiseModel noise = sim::Dp200NoiseModel();
    const SurfaceFrame scene = PrepareSurface(image, camera, noise);
    SurfaceConfig narrow;
    narrow.normal_radius_px = 1;
    SurfaceFrame aligned = PrepareSurface(image, camera, noise, narrow, stride);
    EXPECT_EQ(aligned.normal_radius_px, 1);
    EXPECT_EQ(scene.normal_radius_px, NormalRadiusPx(SurfaceConfig{}, w));
    ASSERT_GT(scene.normal_radius_px, 1);
    int differing = 0;
    for (size_t k = 0; k < scene.normals.size(); k += static_cast<size_t>(stride))
      differing += aligned.normals[k].allFinite() && scene.normals[k].allFinite() &&
                           (aligned.normals[k] - scene.normals[k]).norm() > 1e-6f
                       ? 1
                       : 0;
    EXPECT_GT(differing, 0) << "the two baselines should give different normals";
    CompleteNormals(aligned);
    EXPECT_EQ(aligned.normal_stride, 1);
    EXPECT_EQ(aligned.normal_radius_px, scene.normal_radius_px);
    differing = 0;
    for (size_t k = 0; k < scene.normals.size(); ++k)
      for (int c = 0; c < 3; ++c)
        differing += SameFloat(scene.normals[k][c], aligned.normals[k][c]) ? 0 : 1;
    EXPECT_EQ(differing, 0) << w << "x" << h << " after CompleteNormals";
  }
}

TEST(SurfacePreparation, StridedNormalsAreTheFullOnesWhereSampledAndCompleteToThem) {
  // A frame that is only registered gets normals at the ICP's sample grid; they must be the very
  // ones a full estimate gives (the tracker's poses must not change), and CompleteNormals must
  // then give the full estimate exactly.
  for (const auto& [w, h, stride] : {std::tuple{64, 64, 2}, {65, 47, 3}, {320, 240, 4}}) {
    const CameraModel camera = SmallCamera(w, h);
    const RangeImage image = TestFrame(w, h, 21u + w);
    const NoiseModel noise = sim::Dp200NoiseModel();
    const SurfaceFrame full = PrepareSurface(image, camera, noise);
    SurfaceFrame strided = PrepareSurface(image, camera, noise, SurfaceConfig{}, stride);
    EXPECT_EQ(strided.normal_stride, stride);
    int sampled = 0, differing = 0, extra = 0;
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) {
        const size_t k = static_cast<size_t>(v) * w + u;
        if (u % stride == 0 && v % stride == 0) {
          sampled += full.normals[k].allFinite() ? 1 : 0;
          for (int c = 0; c < 3; ++c)
            differing += SameFloat(full.normals[k][c], strided.normals[k][c]) ? 0 : 1;
        } else {
          extra += strided.normals[k].allFinite() ? 1 : 0;
        }
      }
    EXPECT_GT(sampled, w * h / (stride * stride) / 2) << w << "x" << h;
    EXPECT_EQ(differing, 0) << w << "x" << h << " stride " << stride;
    EXPECT_EQ(extra, 0) << "normals off the sample grid";
    CompleteNormals(strided);
    EXPECT_EQ(strided.normal_stride, 1);
    ASSERT_EQ(strided.normals.size(), full.normals.size());
    ASSERT_EQ(strided.points.size(), full.points.size());
    differing = 0;
    for (size_t k = 0; k < full.normals.size(); ++k)
      for (int c = 0; c < 3; ++c)
        differing += SameFloat(full.normals[k][c], strided.normals[k][c]) &&
                             SameFloat(full.points[k][c], strided.points[k][c])
                         ? 0
                         : 1;
    EXPECT_EQ(differing, 0) << w << "x" << h << " after CompleteNormals";
  }
}

TEST(SurfacePreparation, NormalsOfImagesNarrowerThanTheirRadius) {
  // A radius wider than the image leaves no interior for the 4-pixel path: every pixel goes the
  // general way, within the image (the sanitizer builds would catch a read past a row).
  for (const auto& [w, h, radius] : {std::tuple{1, 40, 2}, {5, 40, 10}, {9, 9, 4}}) {
    const CameraModel camera = SmallCamera(w, h);
    const RangeImage image = TestFrame(w, h, 31u + w);
    const VertexMap vertices = ComputeVertexMap(image, camera);
    const ContinuityTest continuous(camera, ContinuityConfig{});
    const auto full = EstimateNormals(vertices, image.range_m, continuous, radius);
    const auto want = ReferenceNormals(vertices, image.range_m, continuous, radius);
    const auto strided = EstimateNormals(vertices, image.range_m, continuous, radius, 3);
    ASSERT_EQ(full.size(), want.size());
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) {
        const size_t k = static_cast<size_t>(v) * w + u;
        EXPECT_EQ(full[k].allFinite(), want[k].allFinite()) << w << "x" << h << " at " << u;
        if (u % 3 == 0 && v % 3 == 0) {
          for (int c = 0; c < 3; ++c) EXPECT_TRUE(SameFloat(full[k][c], strided[k][c]));
        }
      }
  }
}

TEST(SurfacePreparation, TrianglesJoinOnlyContinuousValidPixels) {
  for (const auto& [w, h] : {std::pair{64, 64}, {65, 47}, {320, 240}}) {
    const CameraModel camera = SmallCamera(w, h);
    const RangeImage image = TestFrame(w, h, 13u + w);
    const SurfaceFrame frame = PrepareSurface(image, camera, sim::Dp200NoiseModel());
    const ContinuityTest continuous(camera, SurfaceConfig{}.continuity);
    ASSERT_EQ(frame.triangles.size(), static_cast<size_t>((w - 1) * (h - 1)));
    auto ok = [&](int a, int b) {
      return continuous.Continuous(image.range_m[a], image.range_m[b]);
    };
    int mismatches = 0, count_a = 0, count_b = 0;
    for (int j = 0; j + 1 < h; ++j)
      for (int i = 0; i + 1 < w; ++i) {
        const int p00 = j * w + i, p10 = p00 + 1, p01 = p00 + w, p11 = p01 + 1;
        const bool a = ok(p00, p11) && ok(p00, p10) && ok(p10, p11);
        const bool b = ok(p00, p11) && ok(p00, p01) && ok(p01, p11);
        const uint8_t want = (a ? kTriangleA : 0) | (b ? kTriangleB : 0);
        mismatches += frame.triangles[frame.QuadIndex(i, j)] == want ? 0 : 1;
        count_a += a, count_b += b;
      }
    EXPECT_EQ(mismatches, 0) << w << "x" << h;
    const int quads = (w - 1) * (h - 1);
    EXPECT_GT(count_a, quads / 2);
    EXPECT_LT(count_a, quads);
    EXPECT_GT(count_b, quads / 2);
    EXPECT_LT(count_b, quads);
  }
}

}  // namespace
}  // namespace sightline::core
