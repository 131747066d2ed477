// The TSDF map behind frame-to-model tracking: fusing noisy frames of a known surface averages
// the noise away, the map renders the surface from poses it was never seen from and through a
// frame's scattered holes, nothing is allocated away from surfaces or from frames and poses
// without data, ranges beyond the maximum are ignored, the oldest blocks go beyond the block
// budget, an empty map or a pose that is not finite or beyond the map's extent renders
// nothing, and two threads render the same image. Both range kinds.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "core/range_image.hpp"
#include "core/tsdf_volume.hpp"
#include "test_cameras.hpp"

namespace sightline::core {
namespace {

// The plane z = z0 + slope * x (world = sensor frame at the identity) seen from T_world_sensor:
// the range of pixel (u, v), or NaN when the ray misses it.
double PlaneRange(const CameraModel& camera, const Eigen::Isometry3d& T_world_sensor, int u, int v,
                  double z0, double slope) {
  const Eigen::Vector3d ray =
      camera.range_kind == RangeKind::kRadial ? camera.UnitRay(u, v) : camera.RayZ1(u, v);
  const Eigen::Vector3d o = T_world_sensor.translation();
  const Eigen::Vector3d d = T_world_sensor.linear() * ray;
  // (o + s d).z = z0 + slope (o + s d).x
  const double denominator = d.z() - slope * d.x();
  const double s = (z0 + slope * o.x() - o.z()) / denominator;
  return s > 0 ? s : std::nan("");
}

RangeImage NoisyPlane(const CameraModel& camera, const Eigen::Isometry3d& T_world_sensor,
                      double sigma_m, std::mt19937& rng) {
  std::normal_distribution<double> noise(0.0, sigma_m);
  RangeImage image(camera.width, camera.height);
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u)
      image.range_m[image.Index(u, v)] =
          static_cast<float>(PlaneRange(camera, T_world_sensor, u, v, 1.5, 0.3) + noise(rng));
  return image;
}

struct RenderError {
  double rms_m = 0;
  double valid_fraction = 0;
};

RenderError CompareWithPlane(const std::vector<float>& rendered, const CameraModel& camera,
                             const Eigen::Isometry3d& T_world_sensor) {
  double sum = 0;
  int valid = 0;
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u) {
      const float r = rendered[static_cast<size_t>(v) * camera.width + u];
      if (!std::isfinite(r)) continue;
      const double e = r - PlaneRange(camera, T_world_sensor, u, v, 1.5, 0.3);
      sum += e * e;
      ++valid;
    }
  return {valid ? std::sqrt(sum / valid) : std::nan(""),
          static_cast<double>(valid) / camera.PixelCount()};
}

class TsdfVolumeTest : public ::testing::TestWithParam<RangeKind> {
 protected:
  CameraModel Camera() const {
    CameraModel camera = test::SmallCamera(80, 60);
    camera.range_kind = GetParam();
    return camera;
  }
};

TEST_P(TsdfVolumeTest, FusedNoisyFramesRenderTheSurfaceWithLessNoise) {
  const CameraModel camera = Camera();
  const double sigma_m = 0.006;
  std::mt19937 rng(3);
  TsdfVolume volume{TsdfConfig{}};
  const Eigen::Isometry3d at = Eigen::Isometry3d::Identity();
  RangeImage last;
  for (int k = 0; k < 16; ++k) {
    last = NoisyPlane(camera, at, sigma_m, rng);
    volume.Integrate(last.range_m, camera, at);
  }
  const RenderError error = CompareWithPlane(volume.Render(camera, at, last.range_m), camera, at);
  std::printf("16 frames at sigma %.1f mm: rendered RMS %.2f mm, %.0f %% of pixels\n",
              1000 * sigma_m, 1000 * error.rms_m, 100 * error.valid_fraction);
  // The mean of 16 frames has sigma / 4 = 1.5 mm; trilinear interpolation on 1.5 cm voxels
  // adds some of its own.
  EXPECT_LT(error.rms_m, 0.5 * sigma_m);
  // At the image border the 8 voxels around a sample include some outside the frustum, never
  // observed: the outermost pixel ring (5 % of 80x60) renders nothing.
  EXPECT_GT(error.valid_fraction, 0.9);
}

// The plane fused from three views 10 cm apart sideways, with 3 mm of noise.
TsdfVolume PlaneFromThreeViews(const CameraModel& camera, std::mt19937& rng) {
  TsdfVolume volume{TsdfConfig{}};
  for (const double x : {-0.1, 0.0, 0.1}) {
    Eigen::Isometry3d at = Eigen::Isometry3d::Identity();
    at.translation().x() = x;
    volume.Integrate(NoisyPlane(camera, at, 0.003, rng).range_m, camera, at);
  }
  return volume;
}

TEST_P(TsdfVolumeTest, RendersTheSurfaceFromAPoseItWasNotSeenFrom) {
  const CameraModel camera = Camera();
  std::mt19937 rng(4);
  const TsdfVolume volume = PlaneFromThreeViews(camera, rng);
  // 5 cm sideways, 10 cm closer and turned 3 degrees, with no hint: every ray marches.
  Eigen::Isometry3d novel = Eigen::Isometry3d::Identity();
  novel.translation() = Eigen::Vector3d(0.05, 0.0, 0.1);
  novel.linear() = Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const RenderError error = CompareWithPlane(volume.Render(camera, novel, {}), camera, novel);
  std::printf("novel pose: rendered RMS %.2f mm, %.0f %% of pixels\n", 1000 * error.rms_m,
              100 * error.valid_fraction);
  EXPECT_LT(error.rms_m, 0.003);
  EXPECT_GT(error.valid_fraction, 0.9);
}

// Two threads (Tracker::FuseInBackground) split the rows; every ray is the same, hinted or not.
TEST_P(TsdfVolumeTest, RendersTheSameImageOnTwoThreads) {
  const CameraModel camera = Camera();
  std::mt19937 rng(5);
  const TsdfVolume volume = PlaneFromThreeViews(camera, rng);
  Eigen::Isometry3d novel = Eigen::Isometry3d::Identity();
  novel.translation() = Eigen::Vector3d(0.05, 0.0, 0.1);
  RangeImage hints = NoisyPlane(camera, novel, 0.003, rng);
  for (size_t k = 0; k < hints.range_m.size(); k += 3) hints.range_m[k] = kInvalidRange;
  for (const std::vector<float>& hint : {std::vector<float>{}, hints.range_m}) {
    const std::vector<float> one = volume.Render(camera, novel, hint, 1);
    const std::vector<float> two = volume.Render(camera, novel, hint, 2);
    ASSERT_EQ(one.size(), two.size());
    int rendered = 0;
    for (size_t k = 0; k < one.size(); ++k) {
      rendered += std::isfinite(one[k]) ? 1 : 0;
      ASSERT_TRUE(one[k] == two[k] || (std::isnan(one[k]) && std::isnan(two[k]))) << "pixel " << k;
    }
    EXPECT_GT(rendered, static_cast<int>(0.9 * one.size()));  // not two empty images
  }
}

TEST_P(TsdfVolumeTest, AFrameWithScatteredHolesStillRenders) {
  // 22 % of the pixels invalid at random (a noisy 640x480 frame halved for tracking looks so):
  // voxels whose nearest pixel is a hole stay unobserved, and the render interpolates over the
  // observed ones. Requiring all 8 observed rendered 43 % of such a frame's valid pixels.
  const CameraModel camera = Camera();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  RangeImage frame = NoisyPlane(camera, Eigen::Isometry3d::Identity(), 0.003, rng);
  int valid = 0;
  for (float& r : frame.range_m) {
    if (unit(rng) < 0.22) r = kInvalidRange;
    valid += r > 0 ? 1 : 0;
  }
  TsdfVolume volume{TsdfConfig{}};
  volume.Integrate(frame.range_m, camera, Eigen::Isometry3d::Identity());
  const std::vector<float> rendered =
      volume.Render(camera, Eigen::Isometry3d::Identity(), frame.range_m);
  int rendered_where_valid = 0;
  for (size_t k = 0; k < rendered.size(); ++k)
    rendered_where_valid += frame.range_m[k] > 0 && std::isfinite(rendered[k]) ? 1 : 0;
  const RenderError error = CompareWithPlane(rendered, camera, Eigen::Isometry3d::Identity());
  std::printf("22 %% holes: rendered %.0f %% of the valid pixels, RMS %.2f mm\n",
              100.0 * rendered_where_valid / valid, 1000 * error.rms_m);
  EXPECT_GT(rendered_where_valid, 0.9 * valid);
  EXPECT_LT(error.rms_m, 0.004);
}

TEST_P(TsdfVolumeTest, AllocatesBlocksOnlyNearTheSurface) {
  const CameraModel camera = Camera();
  std::mt19937 rng(5);
  TsdfVolume volume{TsdfConfig{}};
  volume.Integrate(NoisyPlane(camera, Eigen::Isometry3d::Identity(), 0.003, rng).range_m, camera,
                   Eigen::Isometry3d::Identity());
  // The plane seen is about 1.9 m x 1.4 m; a 12 cm block band two blocks deep over it is ~400
  // blocks; a dense volume over the view would be thousands.
  std::printf("blocks after one frame: %zu (%.1f MB)\n", volume.block_count(),
              volume.memory_bytes() / 1e6);
  EXPECT_GT(volume.block_count(), 100u);
  EXPECT_LT(volume.block_count(), 800u);
}

TEST_P(TsdfVolumeTest, FramesWithNothingToFuseAreIgnored) {
  // An all-invalid frame, and a valid one from a pose that is not finite: nothing is allocated.
  const CameraModel camera = Camera();
  TsdfVolume volume{TsdfConfig{}};
  volume.Integrate(RangeImage(camera.width, camera.height).range_m, camera,
                   Eigen::Isometry3d::Identity());
  std::mt19937 rng(8);
  Eigen::Isometry3d lost = Eigen::Isometry3d::Identity();
  lost.translation().x() = std::nan("");
  volume.Integrate(NoisyPlane(camera, Eigen::Isometry3d::Identity(), 0.003, rng).range_m, camera,
                   lost);
  EXPECT_EQ(volume.block_count(), 0u);
}

TEST_P(TsdfVolumeTest, AnEmptyMapRendersNothing) {
  const CameraModel camera = Camera();
  const TsdfVolume volume{TsdfConfig{}};
  std::mt19937 rng(6);
  const RangeImage hint = NoisyPlane(camera, Eigen::Isometry3d::Identity(), 0.003, rng);
  for (const std::vector<float>& rendered :
       {volume.Render(camera, Eigen::Isometry3d::Identity(), hint.range_m),
        volume.Render(camera, Eigen::Isometry3d::Identity(), {})})
    for (const float r : rendered) ASSERT_TRUE(std::isnan(r));
}

TEST_P(TsdfVolumeTest, APoseThatIsNotFiniteRendersNothing) {
  const CameraModel camera = Camera();
  std::mt19937 rng(9);
  const RangeImage frame = NoisyPlane(camera, Eigen::Isometry3d::Identity(), 0.003, rng);
  TsdfVolume volume{TsdfConfig{}};
  volume.Integrate(frame.range_m, camera, Eigen::Isometry3d::Identity());
  Eigen::Isometry3d lost = Eigen::Isometry3d::Identity();
  lost.linear()(0, 0) = std::nan("");
  for (const float r : volume.Render(camera, lost, frame.range_m)) ASSERT_TRUE(std::isnan(r));
}

TEST_P(TsdfVolumeTest, RangesBeyondTheMaximumAreNeitherFusedNorSearched) {
  // A frame whose pixels are all 1e30 m (a corrupt frame): nothing is fused, and as a render's
  // hints they would have a ray march for ever; a pose beyond the map's extent renders nothing.
  const CameraModel camera = Camera();
  RangeImage absurd(camera.width, camera.height);
  std::fill(absurd.range_m.begin(), absurd.range_m.end(), 1e30f);
  TsdfVolume volume{TsdfConfig{}};
  volume.Integrate(absurd.range_m, camera, Eigen::Isometry3d::Identity());
  EXPECT_EQ(volume.block_count(), 0u);
  std::mt19937 rng(10);
  const RangeImage frame = NoisyPlane(camera, Eigen::Isometry3d::Identity(), 0.003, rng);
  volume.Integrate(frame.range_m, camera, Eigen::Isometry3d::Identity());
  const RenderError hinted_by_absurd =
      CompareWithPlane(volume.Render(camera, Eigen::Isometry3d::Identity(), absurd.range_m), camera,
                       Eigen::Isometry3d::Identity());
  EXPECT_GT(hinted_by_absurd.valid_fraction, 0.9);  // searched as if there were no hints
  EXPECT_LT(hinted_by_absurd.rms_m, 0.003);
  Eigen::Isometry3d far_away = Eigen::Isometry3d::Identity();
  far_away.translation().x() = 1e12;
  for (const float r : volume.Render(camera, far_away, frame.range_m)) ASSERT_TRUE(std::isnan(r));
}

TEST_P(TsdfVolumeTest, TheOldestBlocksAreDroppedBeyondTheBudget) {
  // The sensor slides 4.7 m along the surface at a constant distance (each frame touches ~400
  // blocks); the map keeps at most max_blocks, the newest: the surface at the last pose still
  // renders as well as ever, the one at the first is gone.
  const CameraModel camera = Camera();
  std::mt19937 rng(12);
  TsdfConfig config;
  config.max_blocks = 600;
  TsdfVolume volume{config};
  std::vector<Eigen::Isometry3d> poses;
  for (int step = 0; step < 10; ++step) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() << 0.5 * step, 0, 0.15 * step;  // along the plane z = 1.5 + 0.3 x
    poses.push_back(T);
    volume.Integrate(NoisyPlane(camera, T, 0.003, rng).range_m, camera, T);
    ASSERT_LE(volume.block_count(), config.max_blocks) << "after frame " << step;
  }
  EXPECT_GT(volume.block_count(), config.max_blocks / 2);
  const RenderError last =
      CompareWithPlane(volume.Render(camera, poses.back(), {}), camera, poses.back());
  EXPECT_GT(last.valid_fraction, 0.9);
  EXPECT_LT(last.rms_m, 0.003);
  const RenderError first =
      CompareWithPlane(volume.Render(camera, poses.front(), {}), camera, poses.front());
  EXPECT_LT(first.valid_fraction, 0.1) << "the first view's blocks should have been dropped";
}

INSTANTIATE_TEST_SUITE_P(RangeKinds, TsdfVolumeTest,
                         ::testing::Values(RangeKind::kRadial, RangeKind::kZDepth),
                         [](const ::testing::TestParamInfo<RangeKind>& info) {
                           return info.param == RangeKind::kRadial ? "Radial" : "ZDepth";
                         });

}  // namespace
}  // namespace sightline::core
