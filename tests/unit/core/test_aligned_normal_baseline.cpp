// The baseline of a new frame's normals from its own pixel-to-pixel noise
// (core/aligned_normal_baseline.hpp, TrackerConfig::aligned_normal_radius_px).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "core/aligned_normal_baseline.hpp"
#include "core/range_correction.hpp"
#include "core/sim/dp200_simulator.hpp"
#include "core/sim/scenes.hpp"
#include "core/surface_frame.hpp"
#include "core/tracker.hpp"

namespace sightline::core {
namespace {

// A simulated DP200 view of the furnished room at `width` x `height` (the DP200's field of view).
RangeImage RoomView(int width, int height, bool with_noise, CameraModel* camera) {
  sim::Dp200Config sensor;
  sensor.camera.width = width;
  sensor.camera.height = height;
  sensor.camera.fx = sensor.camera.fy = 61.5 * width / 64.0;
  sensor.camera.cx = (width - 1) / 2.0;
  sensor.camera.cy = (height - 1) / 2.0;
  sensor.exposure = 3;
  sensor.with_noise = with_noise;
  sensor.seed = 11;
  *camera = sensor.camera;
  sim::Dp200Simulator dp200(sensor);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(-1.1, 0, 0);
  return CorrectRange(dp200.Capture(sim::FurnishedRoom(/*seed=*/7), pose), sensor.noise).image;
}

// The median over valid pixels of the noise model's sigma over the pixel pitch.
double ModelNoisePerPitch(const RangeImage& image, const CameraModel& camera) {
  const SurfaceFrame surface = PrepareSurface(image, camera, sim::Dp200NoiseModel());
  std::vector<double> ratios;
  for (size_t k = 0; k < surface.sigma_m.size(); ++k)
    if (std::isfinite(surface.range_m[k]) && std::isfinite(surface.sigma_m[k]))
      ratios.push_back(surface.sigma_m[k] * camera.fx / surface.range_m[k]);
  std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
  return ratios[ratios.size() / 2];
}

TEST(AlignedNormalBaseline, TheFramesOwnNoiseIsTheSimulatorsAndSetsTheRadius) {
  // The simulator's noise is independent per pixel with the noise model's sigma, so the
  // estimate from second differences must find it; its ratio to the pitch grows with the
  // resolution, and so does the radius the rule picks (about the width / 32 scenes use).
  for (const auto& [w, h, lo, hi] :
       {std::tuple{64, 48, 1, 3}, {160, 120, 4, 6}, {320, 240, 8, 10}}) {
    CameraModel camera;
    const RangeImage noisy = RoomView(w, h, /*with_noise=*/true, &camera);
    const double estimated = PixelNoisePerPitch(noisy.range_m, camera);
    const double model = ModelNoisePerPitch(noisy, camera);
    const int radius = NarrowestNormalRadiusPx(estimated, 0.1, NormalRadiusPx(SurfaceConfig{}, w));
    std::printf("%dx%d: noise / pitch %.3f estimated, %.3f by the noise model; radius %d px\n", w,
                h, estimated, model, radius);
    EXPECT_NEAR(estimated / model, 1.0, 0.3) << w << "x" << h;
    EXPECT_GE(radius, lo) << w << "x" << h;
    EXPECT_LE(radius, hi) << w << "x" << h;
    // Exact ranges: only the room's shape is left in the second differences.
    const RangeImage exact = RoomView(w, h, /*with_noise=*/false, &camera);
    EXPECT_LT(PixelNoisePerPitch(exact.range_m, camera), 0.2 * estimated) << w << "x" << h;
    EXPECT_EQ(NarrowestNormalRadiusPx(PixelNoisePerPitch(exact.range_m, camera), 0.1, 10), 1);
  }
}

TEST(AlignedNormalBaseline, TheRuleIsBoundedAndTheSettingsAreHonoured) {
  EXPECT_EQ(NarrowestNormalRadiusPx(0, 0.1, 10), 1);
  EXPECT_EQ(NarrowestNormalRadiusPx(0.14, 0.1, 10), 1);  // 0.71 * 0.14 / 1 = 0.099 rad
  EXPECT_EQ(NarrowestNormalRadiusPx(0.15, 0.1, 10), 2);
  EXPECT_EQ(NarrowestNormalRadiusPx(50, 0.1, 10), 10);  // never wider than the scenes'
  EXPECT_EQ(NarrowestNormalRadiusPx(NAN, 0.1, 10), 10);
  EXPECT_EQ(NarrowestNormalRadiusPx(0.5, 0, 7), 7);
  EXPECT_EQ(PixelNoisePerPitch(std::vector<float>(64 * 64, NAN), CameraModel{}), 0);
  EXPECT_EQ(PixelNoisePerPitch({}, CameraModel{}), 0);

  CameraModel camera;
  const RangeImage frame = RoomView(320, 240, true, &camera);
  const SurfaceConfig surface;
  EXPECT_EQ(AlignedNormalRadiusPx(0, 0.1, surface, frame.range_m, camera), 10);
  EXPECT_EQ(AlignedNormalRadiusPx(3, 0.1, surface, frame.range_m, camera), 3);
  EXPECT_EQ(AlignedNormalRadiusPx(kAlignedNormalsFromNoise, 0.1, surface, frame.range_m, camera),
            NarrowestNormalRadiusPx(PixelNoisePerPitch(frame.range_m, camera), 0.1, 10));
  EXPECT_EQ(DefaultTrackerConfig().aligned_normal_radius_px, kAlignedNormalsFromNoise);
  EXPECT_EQ(PaperTrackerConfig().aligned_normal_radius_px, 0);
}

}  // namespace
}  // namespace sightline::core
