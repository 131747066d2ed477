#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>

#include "core/se3.hpp"
#include "core/sim/depth_camera_simulator.hpp"
#include "core/sim/dp200_noise_model.hpp"
#include "core/sim/dp200_simulator.hpp"
#include "core/sim/scene.hpp"
#include "core/sim/scenes.hpp"
#include "core/sim/sim_trajectories.hpp"

namespace sightline::core::sim {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;
// Ranges are stored as float: ~1.2e-7 relative rounding, so 1e-6 m covers ranges up to ~8 m.
constexpr double kFloatRangeTolM = 1e-6;

Dp200Config NoiseFree() {
  Dp200Config config;
  config.with_noise = false;
  return config;
}

// An odd-sized camera whose centre pixel looks exactly along +z.
CameraModel CentredCamera() {
  CameraModel camera;
  camera.width = camera.height = 65;
  camera.cx = camera.cy = 32;
  return camera;
}

void ExpectVectorNear(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double tol) {
  EXPECT_LT((a - b).norm(), tol) << "got " << a.transpose() << ", want " << b.transpose();
}

// ---------------------------------------------------------------------------------------------
// Scene primitives against hand-computed hits. Closed forms, so only double rounding: 1e-12.

TEST(SimScene, RectangleHitFacesTheViewerAndRespectsExtents) {
  Scene scene;
  scene.AddRectangle({0, 0, 2}, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), 1.0, 0.5, 0.6);
  const Eigen::Vector3d target(0.3, 0.2, 2.0);
  const std::optional<Hit> hit = scene.Intersect(Eigen::Vector3d::Zero(), target.normalized(), 10);
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t_m, target.norm(), 1e-12);
  ExpectVectorNear(hit->normal_world, -Eigen::Vector3d::UnitZ(), 1e-12);
  EXPECT_EQ(hit->albedo, 0.6);
  // From behind: same plane, normal flipped toward that viewer.
  const std::optional<Hit> back =
      scene.Intersect({0, 0, 5}, -Eigen::Vector3d::UnitZ(), /*max_t_m=*/10);
  ASSERT_TRUE(back);
  EXPECT_NEAR(back->t_m, 3.0, 1e-12);
  ExpectVectorNear(back->normal_world, Eigen::Vector3d::UnitZ(), 1e-12);
  // Outside the half extents (y = 0.6 > 0.5) and beyond max_t: no hit.
  EXPECT_FALSE(scene.Intersect({0, 0.6, 0}, Eigen::Vector3d::UnitZ(), 10));
  EXPECT_FALSE(scene.Intersect(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(), 1.9));
  // Parallel to the plane: no hit.
  EXPECT_FALSE(scene.Intersect(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX(), 10));
}

TEST(SimScene, AlignedBoxHitsTheEntryFace) {
  Scene scene;
  scene.AddAlignedBox({1, -0.5, 3}, {2, 0.5, 4}, 0.5);
  const Eigen::Vector3d target(1.5, 0, 3);  // centre of the z = 3 face
  std::optional<Hit> hit = scene.Intersect(Eigen::Vector3d::Zero(), target.normalized(), 10);
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t_m, target.norm(), 1e-12);
  ExpectVectorNear(hit->normal_world, -Eigen::Vector3d::UnitZ(), 1e-12);
  hit = scene.Intersect({0, 0, 3.5}, Eigen::Vector3d::UnitX(), 10);  // x = 1 face
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t_m, 1.0, 1e-12);
  ExpectVectorNear(hit->normal_world, -Eigen::Vector3d::UnitX(), 1e-12);
  // Solid seen from outside: a ray starting inside does not hit it.
  EXPECT_FALSE(scene.Intersect({1.5, 0, 3.5}, Eigen::Vector3d::UnitZ(), 10));
  // Passing beside it.
  EXPECT_FALSE(scene.Intersect({0, 0, 0}, Eigen::Vector3d::UnitZ(), 10));
}

TEST(SimScene, RotatedBoxHitsTheSlantedFace) {
  // Unit cube at (0, 0, 3) turned 45 deg about y: an edge points at the origin. The ray
  // x = 0.1 enters through the face with outward normal (1, 0, -1)/sqrt2, whose plane
  // (x - (z - 3))/sqrt2 = 0.5 gives z = 3.1 - 0.5 sqrt2.
  Scene scene;
  scene.AddBox(MakePose({0, 0, 3}, {0, 45 * kDegToRad, 0}), {0.5, 0.5, 0.5}, 0.5);
  const std::optional<Hit> hit = scene.Intersect({0.1, 0, 0}, Eigen::Vector3d::UnitZ(), 10);
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t_m, 3.1 - 0.5 * std::sqrt(2.0), 1e-12);
  ExpectVectorNear(hit->normal_world, Eigen::Vector3d(1, 0, -1).normalized(), 1e-12);
}

TEST(SimScene, CylinderHitsSideAndCap) {
  Scene scene;
  scene.AddCylinder(/*center_x_m=*/0, /*center_z_m=*/3, /*radius_m=*/0.5, /*y_min_m=*/-1,
                    /*y_max_m=*/0.4, 0.4);
  // Head-on: the near side at z = 2.5.
  std::optional<Hit> hit = scene.Intersect(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(), 10);
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t_m, 2.5, 1e-12);
  ExpectVectorNear(hit->normal_world, -Eigen::Vector3d::UnitZ(), 1e-12);
  // Offset 0.3: z = 3 - sqrt(0.5^2 - 0.3^2) = 2.6, normal (0.3, 0, -0.4)/0.5.
  hit = scene.Intersect({0.3, 0, 0}, Eigen::Vector3d::UnitZ(), 10);
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t_m, 2.6, 1e-12);
  ExpectVectorNear(hit->normal_world, Eigen::Vector3d(0.6, 0, -0.8), 1e-12);
  // From above (y down): the top cap y = -1, normal -y.
  hit = scene.Intersect({0.1, -2, 3}, Eigen::Vector3d::UnitY(), 10);
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t_m, 1.0, 1e-12);
  ExpectVectorNear(hit->normal_world, -Eigen::Vector3d::UnitY(), 1e-12);
  // Above the top, horizontally: misses; from inside: no hit (solid seen from outside).
  EXPECT_FALSE(scene.Intersect({0, -1.5, 0}, Eigen::Vector3d::UnitZ(), 10));
  EXPECT_FALSE(scene.Intersect({0, 0, 3}, Eigen::Vector3d::UnitX(), 10));
}

TEST(SimScene, ReturnsTheNearestOfSeveralPrimitives) {
  Scene scene;
  scene.AddRectangle({0, 0, 5}, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), 10, 10, 0.9);
  scene.AddCylinder(0, 4, 0.25, -1, 1, 0.3);
  scene.AddAlignedBox({-0.5, -0.5, 2}, {0.5, 0.5, 2.5}, 0.5);
  const std::optional<Hit> hit =
      scene.Intersect(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(), 10);
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t_m, 2.0, 1e-12);
  EXPECT_EQ(hit->albedo, 0.5);
  EXPECT_EQ(scene.PrimitiveCount(), 3);
}

// ---------------------------------------------------------------------------------------------
// Ready-made scenes.

TEST(SimScenes, RoomFollowsTheFrameConventions) {
  const Scene room = FurnishedRoom();
  // y is down: the floor is kSensorHeightM below the sensor, the ceiling 2.1 m above.
  std::optional<Hit> hit = room.Intersect(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY(), 10);
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t_m, 0.40, 1e-12);
  ExpectVectorNear(hit->normal_world, -Eigen::Vector3d::UnitY(), 1e-12);
  hit = room.Intersect(Eigen::Vector3d::Zero(), -Eigen::Vector3d::UnitY(), 10);
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t_m, kRoomHeightM - kSensorHeightM, 1e-12);
  // Behind the start pose: the back wall 1.5 m away, nothing between.
  hit = room.Intersect(Eigen::Vector3d::Zero(), -Eigen::Vector3d::UnitZ(), 10);
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t_m, 1.5, 1e-12);
}

TEST(SimScenes, SeedJittersTheRoomReproducibly) {
  const CameraModel camera;
  const Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();
  const RangeImage a = RenderIdeal(FurnishedRoom(7), camera, T_world_sensor);
  const RangeImage b = RenderIdeal(FurnishedRoom(7), camera, T_world_sensor);
  const RangeImage c = RenderIdeal(FurnishedRoom(8), camera, T_world_sensor);
  EXPECT_EQ(a.intensity, b.intensity);
  EXPECT_NE(a.intensity, c.intensity);
  int differing = 0;
  for (int i = 0; i < camera.PixelCount(); ++i)
    differing += std::abs(a.range_m[i] - c.range_m[i]) > 1e-4f;
  // Only furniture moves (+-3 cm): most of the view (walls, floor) is untouched.
  EXPECT_LT(differing, camera.PixelCount() / 2);
}

TEST(SimScenes, CorridorIsNarrowAndLong) {
  const Scene corridor = Corridor();
  // At z = 0 there is no door: the walls are 0.9 m to either side.
  std::optional<Hit> hit =
      corridor.Intersect(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX(), 10);
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t_m, 0.9, 1e-12);
  hit = corridor.Intersect(Eigen::Vector3d::Zero(), -Eigen::Vector3d::UnitX(), 10);
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t_m, 0.9, 1e-12);
  // Straight down the centre line nothing stands in the way of the far end at z = 19.
  hit = corridor.Intersect(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(), 100);
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t_m, 19.0, 1e-12);
  // At a door (left wall, z = 3) the recess is 0.15 m deep.
  hit = corridor.Intersect({0, 0, 3.0}, -Eigen::Vector3d::UnitX(), 10);
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t_m, 1.05, 1e-12);
}

TEST(SimScenes, ByNameKnowsTheThreeScenes) {
  for (const char* name : {"room", "corridor", "wall"}) EXPECT_TRUE(SceneByName(name)) << name;
  EXPECT_FALSE(SceneByName("kitchen"));
  const std::optional<Scene> wall = SceneByName("wall");
  ASSERT_TRUE(wall);
  const std::optional<Hit> hit =
      wall->Intersect(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(), 10);
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t_m, 1.0, 1e-12);
  EXPECT_EQ(hit->albedo, 0.7);
}

// ---------------------------------------------------------------------------------------------
// Noise model shape (paper Figs. 5-6).

TEST(SimNoiseModel, Dp200ShapeFollowsThePaper) {
  const NoiseModel model = Dp200NoiseModel();
  EXPECT_EQ(model.kind, NoiseKind::kIntensity);
  EXPECT_TRUE(model.Validate().empty()) << model.Validate();
  EXPECT_EQ(model.min_intensity, 15);
  EXPECT_EQ(model.max_intensity, 400);
  // Knot values, up to spline evaluation rounding.
  EXPECT_NEAR(model.Sigma(10, 1.0), 0.040, 1e-12);
  EXPECT_NEAR(model.Sigma(350, 1.0), 0.004, 1e-12);
  EXPECT_NEAR(model.Sigma(400, 1.0), 0.020, 1e-12);
  // Sigma falls gradually from dark to its minimum (within 30 of I = 350, ~0.4 cm), then rises.
  double min_sigma = 1, argmin = 0;
  for (double i = 10; i <= 330; i += 1) {
    EXPECT_LT(model.Sigma(i + 1, 1.0), model.Sigma(i, 1.0)) << "I = " << i;
  }
  for (double i = 10; i <= 450; i += 1) {
    if (model.Sigma(i, 1.0) < min_sigma) min_sigma = model.Sigma(i, 1.0), argmin = i;
  }
  EXPECT_NEAR(argmin, 350, 30);
  EXPECT_NEAR(min_sigma, 0.004, 0.0005);
  // Bias under 2 cm over 50..250, rising by 0..3 cm over 250..400, sharp below 50.
  for (double i = 50; i <= 250; i += 1) EXPECT_LT(std::abs(model.Bias(i)), 0.02) << i;
  const double rise = model.Bias(400) - model.Bias(250);
  EXPECT_GT(rise, 0);
  EXPECT_LT(rise, 0.03);
  EXPECT_GT(model.Bias(15) - model.Bias(50), 0.03);
}

// ---------------------------------------------------------------------------------------------
// DP200 capture.

TEST(SimDp200, FlatWallRadialRangeIsOneOverCosine) {
  const Scene wall = FlatWall(1.0);
  Dp200Simulator simulator(NoiseFree());
  const CameraModel& camera = simulator.config().camera;
  const RangeImage captured = simulator.Capture(wall, Eigen::Isometry3d::Identity());
  const RangeImage ideal = RenderIdeal(wall, camera, Eigen::Isometry3d::Identity());
  ASSERT_EQ(captured.width, 64);
  ASSERT_EQ(captured.height, 64);
  ASSERT_TRUE(captured.HasIntensity());
  EXPECT_EQ(captured.ValidCount(), camera.PixelCount());  // 0.7 at 1..1.3 m: inside the window
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const double cos_angle = camera.UnitRay(u, v).z();
      EXPECT_NEAR(captured.Range(u, v), 1.0 / cos_angle, kFloatRangeTolM);
      EXPECT_NEAR(ideal.Range(u, v), 1.0 / cos_angle, kFloatRangeTolM);
    }
  }
}

TEST(SimDp200, FlatWallZDepthIsTheDistance) {
  Dp200Config config = NoiseFree();
  config.camera.range_kind = RangeKind::kZDepth;
  Dp200Simulator simulator(config);
  const RangeImage captured = simulator.Capture(FlatWall(1.0), Eigen::Isometry3d::Identity());
  ASSERT_EQ(captured.ValidCount(), config.camera.PixelCount());
  for (float r : captured.range_m) EXPECT_NEAR(r, 1.0, kFloatRangeTolM);
  const RangeImage ideal = RenderIdeal(FlatWall(2.5), config.camera, Eigen::Isometry3d::Identity());
  for (float r : ideal.range_m) EXPECT_NEAR(r, 2.5, kFloatRangeTolM);
}

TEST(SimDp200, IntensityIsCalibratedAndFallsAsInverseSquare) {
  const CameraModel camera = CentredCamera();
  const int centre = 32 * camera.width + 32;
  const RangeImage at_1m = RenderIdeal(FlatWall(1.0, 0.7), camera, Eigen::Isometry3d::Identity());
  const RangeImage at_2m = RenderIdeal(FlatWall(2.0, 0.7), camera, Eigen::Isometry3d::Identity());
  // The calibration point: albedo 0.7 perpendicular at 1 m reads 250 (float rounding only).
  EXPECT_NEAR(at_1m.intensity[centre], kReferenceIntensity, 1e-4);
  // Same pixel, same incidence, twice the range: a quarter of the light, for every pixel.
  for (int i = 0; i < camera.PixelCount(); ++i)
    EXPECT_NEAR(at_2m.intensity[i] / at_1m.intensity[i], 0.25, 1e-6);  // float ratio rounding
  // Intensity is linear in exposure and albedo.
  Dp200Config bright;
  bright.exposure = 2.0;
  const RangeImage exposed =
      RenderIdeal(FlatWall(1.0, 0.35), camera, Eigen::Isometry3d::Identity(), bright);
  EXPECT_NEAR(exposed.intensity[centre], kReferenceIntensity, 1e-4);
}

TEST(SimDp200, IntensityFollowsIncidenceCosine) {
  // Turning the sensor by yaw about y in front of the wall: the centre ray meets the wall at
  // range 1/cos(yaw) and incidence yaw, so I r^2 / (gain albedo) = cos(yaw).
  const CameraModel camera = CentredCamera();
  const int centre = 32 * camera.width + 32;
  const Dp200Config sensor;
  for (double yaw_deg : {0.0, 30.0, 60.0, 75.0}) {
    const double yaw = yaw_deg * kDegToRad;
    const RangeImage image =
        RenderIdeal(FlatWall(1.0, 0.7), camera, MakePose({0, 0, 0}, {0, yaw, 0}), sensor);
    const double r = image.range_m[centre];
    EXPECT_NEAR(r, 1.0 / std::cos(yaw), 1e-5);  // float range of up to 3.9 m
    EXPECT_NEAR(image.intensity[centre] * r * r / (sensor.intensity_gain * 0.7), std::cos(yaw),
                1e-5)
        << "yaw " << yaw_deg;  // float intensity and range rounding
  }
}

TEST(SimDp200, SaturatedAndDarkPixelsAreInvalid) {
  Dp200Simulator simulator(Dp200Config{});
  // Albedo 0.7 at 0.5 m: I = 1000 > 400, saturated everywhere; intensity clamps to 400.
  const RangeImage near = simulator.Capture(FlatWall(0.5, 0.7), Eigen::Isometry3d::Identity());
  EXPECT_EQ(near.ValidCount(), 0);
  for (float i : near.intensity) EXPECT_EQ(i, 400.0f);
  // Albedo 0.3 at 3.5 m: I <= 8.7 < 15, too dark everywhere; the intensity is still reported.
  const RangeImage dark = simulator.Capture(FlatWall(3.5, 0.3), Eigen::Isometry3d::Identity());
  EXPECT_EQ(dark.ValidCount(), 0);
  for (float i : dark.intensity) {
    EXPECT_GT(i, 0.0f);
    EXPECT_LT(i, 15.0f);
  }
  // Nothing hit at all (looking away from the wall): NaN with zero intensity.
  const RangeImage away =
      simulator.Capture(FlatWall(1.0), MakePose({0, 0, 0}, {0, std::numbers::pi, 0}));
  EXPECT_EQ(away.ValidCount(), 0);
  for (float i : away.intensity) EXPECT_EQ(i, 0.0f);
  // Doubling exposure pushes the 1 m wall (I = 160..250) partly over saturation (320..500).
  Dp200Config long_exposure;
  long_exposure.exposure = 2.0;
  Dp200Simulator exposed(long_exposure);
  const RangeImage partly = exposed.Capture(FlatWall(1.0), Eigen::Isometry3d::Identity());
  EXPECT_GT(partly.ValidCount(), 0);
  EXPECT_LT(partly.ValidCount(), long_exposure.camera.PixelCount());
  for (size_t i = 0; i < partly.range_m.size(); ++i)
    EXPECT_EQ(std::isfinite(partly.range_m[i]), partly.intensity[i] < 400.0f);
  // The ideal render has no validity window: the saturated wall is there.
  const RangeImage ideal =
      RenderIdeal(FlatWall(0.5, 0.7), long_exposure.camera, Eigen::Isometry3d::Identity());
  EXPECT_EQ(ideal.ValidCount(), long_exposure.camera.PixelCount());
}

TEST(SimDp200, SeededNoiseIsReproducible) {
  const Scene room = FurnishedRoom();
  Dp200Config config;
  config.seed = 11;
  Dp200Simulator a(config), b(config);
  config.seed = 12;
  Dp200Simulator c(config);
  const Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();
  const RangeImage a1 = a.Capture(room, T_world_sensor), a2 = a.Capture(room, T_world_sensor);
  const RangeImage b1 = b.Capture(room, T_world_sensor), b2 = b.Capture(room, T_world_sensor);
  const RangeImage c1 = c.Capture(room, T_world_sensor);
  // Bit-identical including NaN positions: compare the raw bytes.
  ASSERT_EQ(a1.range_m.size(), b1.range_m.size());
  EXPECT_EQ(std::memcmp(a1.range_m.data(), b1.range_m.data(), a1.range_m.size() * 4), 0);
  EXPECT_EQ(std::memcmp(a2.range_m.data(), b2.range_m.data(), a2.range_m.size() * 4), 0);
  int same_seed_other_frame = 0, other_seed = 0, valid = 0;
  for (size_t i = 0; i < a1.range_m.size(); ++i) {
    if (!std::isfinite(a1.range_m[i])) continue;
    ++valid;
    same_seed_other_frame += a1.range_m[i] != a2.range_m[i];
    other_seed += a1.range_m[i] != c1.range_m[i];
  }
  ASSERT_GT(valid, 1000);
  // Continuous noise: equal floats only by rare coincidence.
  EXPECT_GT(same_seed_other_frame, 0.99 * valid);
  EXPECT_GT(other_seed, 0.99 * valid);
}

// Per-pixel mean and std over `captures` captures of a static wall, against sigma(I) and bias(I).
void CheckWallStatistics(double distance_m, bool with_bias) {
  constexpr int kCaptures = 200;
  Dp200Config config;
  config.with_bias = with_bias;
  config.seed = 3;
  Dp200Simulator simulator(config);
  const Scene wall = FlatWall(distance_m, 0.7);
  const int n = config.camera.PixelCount();
  std::vector<double> sum(n, 0.0), sum_sq(n, 0.0);
  std::vector<float> intensity;
  for (int k = 0; k < kCaptures; ++k) {
    const RangeImage image = simulator.Capture(wall, Eigen::Isometry3d::Identity());
    ASSERT_EQ(image.ValidCount(), n);
    intensity = image.intensity;
    for (int i = 0; i < n; ++i) {
      sum[i] += image.range_m[i];
      sum_sq[i] += double(image.range_m[i]) * image.range_m[i];
    }
  }
  const RangeImage truth = RenderIdeal(wall, config.camera, Eigen::Isometry3d::Identity());
  const NoiseModel& noise = config.noise;
  double ratio_sum = 0;
  int within_10_percent = 0;
  for (int i = 0; i < n; ++i) {
    const double mean = sum[i] / kCaptures;
    const double std = std::sqrt((sum_sq[i] - kCaptures * mean * mean) / (kCaptures - 1));
    const double sigma = noise.Sigma(intensity[i], truth.range_m[i]);
    const double ratio = std / sigma;
    ratio_sum += ratio;
    within_10_percent += std::abs(ratio - 1) < 0.10;
    // The mean is the true range plus bias(I): 5 standard errors of the mean (sigma/sqrt(200)).
    const double bias = with_bias ? noise.Bias(intensity[i]) : 0.0;
    ASSERT_NEAR(mean - truth.range_m[i], bias, 5 * sigma / std::sqrt(kCaptures)) << "pixel " << i;
  }
  // A sample std of 200 normals has a relative standard error of 1/sqrt(2 * 199) = 5%: about
  // 95% of pixels fall within 10% (2 standard errors), and the average over 4096 pixels is
  // within 0.1% (we allow 2%).
  EXPECT_NEAR(ratio_sum / n, 1.0, 0.02);
  EXPECT_GT(within_10_percent, 0.90 * n);
}

TEST(SimDp200, NoiseStdMatchesSigmaOnBrightWall) { CheckWallStatistics(1.0, /*with_bias=*/true); }
TEST(SimDp200, NoiseStdMatchesSigmaOnDimWall) { CheckWallStatistics(2.0, /*with_bias=*/true); }
TEST(SimDp200, WithoutBiasTheMeanIsTheTruth) { CheckWallStatistics(1.5, /*with_bias=*/false); }

TEST(SimDp200, RangeWrapsAtTheUnambiguousRange) {
  Dp200Config config = NoiseFree();
  EXPECT_NEAR(config.UnambiguousRangeM(), 7.4948, 1e-4);  // c / (2 * 20 MHz)
  config.exposure = 8;  // a white wall at 8..9.9 m then returns I = 25..45: inside the window
  Dp200Simulator simulator(config);
  const RangeImage image = simulator.Capture(FlatWall(8.0, 1.0), Eigen::Isometry3d::Identity());
  ASSERT_EQ(image.ValidCount(), config.camera.PixelCount());
  for (int v = 0; v < config.camera.height; ++v) {
    for (int u = 0; u < config.camera.width; ++u) {
      const double true_m = 8.0 / config.camera.UnitRay(u, v).z();
      EXPECT_NEAR(image.Range(u, v), true_m - config.UnambiguousRangeM(), kFloatRangeTolM);
    }
  }
  // A higher modulation frequency wraps sooner: c / (2 * 40 MHz) = 3.747 m; 1 m stays put.
  config.modulation_frequency_hz = 40e6;
  config.exposure = 1;
  Dp200Simulator fast(config);
  const RangeImage near = fast.Capture(FlatWall(1.0), Eigen::Isometry3d::Identity());
  EXPECT_NEAR(near.Range(0, 0), 1.0 / config.camera.UnitRay(0, 0).z(), kFloatRangeTolM);
}

// The largest supported size renders (its speed is measured in bench/, never asserted here).
TEST(SimDp200, LargestCaptureRenders) {
  Dp200Config config;
  config.camera.width = 640;
  config.camera.height = 480;
  config.camera.fx = config.camera.fy = 615;
  config.camera.cx = 319.5;
  config.camera.cy = 239.5;
  Dp200Simulator simulator(config);
  const Scene room = FurnishedRoom();
  const RangeImage image = simulator.Capture(room, Eigen::Isometry3d::Identity());
  EXPECT_EQ(image.width, 640);
  EXPECT_EQ(image.height, 480);
  EXPECT_GT(image.ValidCount(), 0.8 * 640 * 480);
}

// ---------------------------------------------------------------------------------------------
// Trajectories.

void ExpectRates(const Trajectory& trajectory, int frames, double rate_hz) {
  ASSERT_EQ(static_cast<int>(trajectory.size()), frames);
  for (int k = 0; k < frames; ++k) EXPECT_NEAR(trajectory[k].t_s, k / rate_hz, 1e-12);
}

TEST(SimDepthCamera, ExactDepthIsAlongTheAxisAndOnlyWithinTheWorkingRange) {
  DepthCameraConfig config;
  config.with_noise = false;
  DepthCameraSimulator camera(config);
  const Eigen::Isometry3d at_origin = Eigen::Isometry3d::Identity();
  // A wall square to the axis has one z-depth everywhere (a radial range would grow outwards).
  const RangeImage wall = camera.Capture(FlatWall(1.5), at_origin);
  EXPECT_FALSE(wall.HasIntensity());
  EXPECT_EQ(wall.ValidCount(), config.camera.PixelCount());
  for (float z : wall.range_m) ASSERT_NEAR(z, 1.5, kFloatRangeTolM);
  EXPECT_EQ(camera.Capture(FlatWall(0.45), at_origin).ValidCount(), 0);  // too close
  EXPECT_EQ(camera.Capture(FlatWall(4.6), at_origin).ValidCount(), 0);   // too far
  EXPECT_EQ(camera.Capture(FlatWall(4.4), at_origin).ValidCount(), config.camera.PixelCount());
}

TEST(SimDepthCamera, NoisyDepthHasTheKinectSigmaAndLiesOnTheDisparityGrid) {
  DepthCameraSimulator camera(DepthCameraConfig{});
  const DepthCameraConfig& config = camera.config();
  const double z = 2.0;
  const RangeImage wall = camera.Capture(FlatWall(z), Eigen::Isometry3d::Identity());
  ASSERT_EQ(wall.ValidCount(), config.camera.PixelCount());
  double sum = 0, sum_sq = 0;
  for (float d : wall.range_m) {
    ASSERT_NEAR(camera.OnDisparityGrid(d), d, 1e-5) << "off the disparity grid: " << d;
    sum += d;
    sum_sq += (d - z) * (d - z);
  }
  const double n = config.camera.PixelCount();
  // Rounding to steps q adds q^2 / 12 to the variance (q = z^2 step / (f b): 12.7 mm at 2 m).
  const double q = z * z * config.disparity_step_px / (config.camera.fx * config.baseline_m);
  const double sigma = config.noise.Sigma(0, z);  // 6.1 mm
  EXPECT_NEAR(sum / n, z, 5e-4);
  EXPECT_NEAR(std::sqrt(sum_sq / n), std::sqrt(sigma * sigma + q * q / 12), 0.1 * sigma);
  // Without the rounding the spread is the noise model's alone.
  DepthCameraConfig unrounded = config;
  unrounded.disparity_step_px = 0;
  DepthCameraSimulator smooth(unrounded);
  const RangeImage smooth_wall = smooth.Capture(FlatWall(z), Eigen::Isometry3d::Identity());
  double smooth_sq = 0;
  for (float d : smooth_wall.range_m) smooth_sq += (d - z) * (d - z);
  EXPECT_NEAR(std::sqrt(smooth_sq / n), sigma, 0.03 * sigma);
}

TEST(SimTrajectories, SimpleTrajectoriesHaveTheirFramesRatesAndSteps) {
  const Trajectory stationary = *TrajectoryByName("stationary");
  ExpectRates(stationary, 50, 3.0);
  for (const StampedPose& pose : stationary)
    EXPECT_TRUE(pose.T_world_sensor.isApprox(Eigen::Isometry3d::Identity(), 0));
  const Trajectory lateral = *TrajectoryByName("lateral");
  ExpectRates(lateral, 30, 1 / 0.15);
  const Trajectory forward = *TrajectoryByName("forward");
  ExpectRates(forward, 30, 1 / 0.15);
  for (int k = 0; k < 30; ++k) {
    ExpectVectorNear(lateral[k].T_world_sensor.translation(), {0.02 * k, 0, 0}, 1e-12);
    ExpectVectorNear(forward[k].T_world_sensor.translation(), {0, 0, 0.05 * k}, 1e-12);
    EXPECT_TRUE(lateral[k].T_world_sensor.linear().isIdentity(0));
    EXPECT_TRUE(forward[k].T_world_sensor.linear().isIdentity(0));
  }
  EXPECT_FALSE(TrajectoryByName("spiral"));
}

TEST(SimTrajectories, RobotRunIsPlanarAndAboutTwoMetres) {
  const Trajectory run = *TrajectoryByName("robot-run");
  ExpectRates(run, 150, 3.0);
  EXPECT_TRUE(run.front().T_world_sensor.isApprox(Eigen::Isometry3d::Identity(), 0));
  double path_m = 0, turned_rad = 0;
  int stopped = 0, driving = 0, turning = 0;
  for (size_t k = 0; k < run.size(); ++k) {
    const Eigen::Isometry3d& T = run[k].T_world_sensor;
    // Planar: rotation about world y only (y maps to itself), translation in x-z only.
    ExpectVectorNear(T.linear() * Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitY(), 1e-12);
    EXPECT_EQ(T.translation().y(), 0.0);
    if (k == 0) continue;
    const Eigen::Isometry3d T_prev_cur = run[k - 1].T_world_sensor.inverse() * T;
    const double step_m = T_prev_cur.translation().norm();
    const double turn_rad = RotationAngle(T_prev_cur.linear());
    EXPECT_LE(step_m, 0.05 + 1e-12);             // 15 cm/s at 3 Hz
    EXPECT_LE(turn_rad, 3 * kDegToRad + 1e-12);  // 3 deg per frame while turning
    EXPECT_FALSE(step_m > 1e-12 && turn_rad > 1e-12) << "drives and turns at frame " << k;
    // Drives along its own line of sight (+z of the sensor).
    if (step_m > 1e-12) ExpectVectorNear(T_prev_cur.translation() / step_m, {0, 0, 1}, 1e-9);
    path_m += step_m;
    turned_rad += turn_rad;
    stopped += step_m < 1e-12 && turn_rad < 1e-12;
    driving += step_m > 1e-12;
    turning += turn_rad > 1e-12;
  }
  EXPECT_GE(path_m, 1.8);
  EXPECT_LE(path_m, 2.2);
  EXPECT_GT(turned_rad, 90 * kDegToRad);
  EXPECT_GT(stopped, 10);
  EXPECT_GT(driving, 30);
  EXPECT_GT(turning, 30);
}

TEST(SimTrajectories, RobotRunSeesEnoughOfTheRoom) {
  const Scene room = FurnishedRoom();
  Dp200Simulator simulator(Dp200Config{});
  const CameraModel& camera = simulator.config().camera;
  const Trajectory run = RobotRunTrajectory();
  int well_constrained = 0;
  for (size_t k = 0; k < run.size(); ++k) {
    const Eigen::Isometry3d& T_world_sensor = run[k].T_world_sensor;
    const RangeImage image = simulator.Capture(room, T_world_sensor);
    EXPECT_GT(image.ValidCount(), 0.8 * camera.PixelCount()) << "frame " << k;
    // >= 0.8 m clearance to everything in view (the floor's nearest pixel is 0.88 m away).
    const RangeImage ideal = RenderIdeal(room, camera, T_world_sensor);
    float min_range = 1e9f;
    for (float r : ideal.range_m)
      if (std::isfinite(r)) min_range = std::min(min_range, r);
    EXPECT_GE(min_range, 0.8f) << "frame " << k;
    // Constraint on translation: the normals of valid pixels must span all three directions
    // (no wall+floor-only views). The smallest eigenvalue of mean(n n^T) is 0 for a view that
    // leaves a direction free; 0.02 means the weakest direction carries 2% of the normal energy.
    Eigen::Matrix3d normal_scatter = Eigen::Matrix3d::Zero();
    int valid = 0;
    for (int v = 0; v < camera.height; ++v) {
      for (int u = 0; u < camera.width; ++u) {
        if (!image.IsValid(u, v)) continue;
        const Eigen::Vector3d dir_world = T_world_sensor.linear() * camera.UnitRay(u, v);
        const std::optional<Hit> hit =
            room.Intersect(T_world_sensor.translation(), dir_world, kMaxRayLengthM);
        normal_scatter += hit->normal_world * hit->normal_world.transpose();
        ++valid;
      }
    }
    const double weakest =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(normal_scatter / valid).eigenvalues()(0);
    well_constrained += weakest > 0.02;
  }
  // "Most of the time": the paper's run became unstable during turns; ours must not be
  // degenerate by construction in more than 5% of frames.
  EXPECT_GE(well_constrained, 0.95 * run.size());
}

}  // namespace
}  // namespace sightline::core::sim
