// The agent's filter pipeline on simulated DP200 frames: the validity window invalidates what
// the noise model cannot measure, the bias correction removes the calibrated mean error, and the
// median removes an isolated spike. Ground truth: the simulator's ideal render of the same pose.
#include <gtest/gtest.h>

#include <cmath>

#include "core/frame_filter.hpp"
#include "core/sim/dp200_noise_model.hpp"
#include "core/sim/dp200_simulator.hpp"
#include "core/sim/scenes.hpp"

namespace sightline::core {
namespace {

core::sim::Dp200Config SimConfig() {
  core::sim::Dp200Config config;
  config.exposure = 3.0;  // the agent's simulator's (robot_agent/sim_source.hpp)
  config.seed = 3;
  return config;
}

// Mean of (a - b) over pixels valid in both, and how many there were.
std::pair<double, int> MeanDifference(const core::RangeImage& a, const core::RangeImage& b) {
  double sum = 0;
  int n = 0;
  for (size_t i = 0; i < a.range_m.size(); ++i)
    if (std::isfinite(a.range_m[i]) && std::isfinite(b.range_m[i])) {
      sum += a.range_m[i] - b.range_m[i];
      ++n;
    }
  return {n > 0 ? sum / n : 0.0, n};
}

TEST(FrameFilter, WindowInvalidatesTooDarkAndSaturatedPixels) {
  const core::sim::Dp200Config config = SimConfig();
  core::sim::Dp200Simulator simulator(config);
  core::RangeImage raw =
      simulator.Capture(core::sim::FurnishedRoom(), Eigen::Isometry3d::Identity());
  ASSERT_TRUE(raw.HasIntensity());
  // Pick valid pixels and push their intensity out of the window [15, 400] on either side.
  std::vector<int> dark, bright;
  for (int i = 0; i < static_cast<int>(raw.range_m.size()) && dark.size() + bright.size() < 20;
       ++i) {
    if (!std::isfinite(raw.range_m[i])) continue;
    if (i % 2) {
      raw.intensity[i] = static_cast<float>(config.noise.min_intensity - 5);
      dark.push_back(i);
    } else {
      raw.intensity[i] = static_cast<float>(config.noise.max_intensity + 50);
      bright.push_back(i);
    }
  }
  const int valid_before = raw.ValidCount();
  FrameFilter filter({}, config.noise);
  const FrameFilterResult result = filter.Apply(raw);
  EXPECT_EQ(result.too_dark, static_cast<int>(dark.size()));
  EXPECT_EQ(result.saturated, static_cast<int>(bright.size()));
  for (int i : dark) EXPECT_TRUE(std::isnan(result.image.range_m[i])) << i;
  for (int i : bright) EXPECT_TRUE(std::isnan(result.image.range_m[i])) << i;
  EXPECT_EQ(result.image.ValidCount(), valid_before - 20);
  EXPECT_EQ(result.corrected, valid_before - 20);

  FrameFilterConfig no_window;
  no_window.validity_window = false;
  FrameFilter keep(no_window, config.noise);
  const FrameFilterResult kept = keep.Apply(raw);
  EXPECT_EQ(kept.image.ValidCount(), valid_before) << "--no-window keeps them";
  EXPECT_EQ(kept.too_dark + kept.saturated, 0);
}

TEST(FrameFilter, BiasCorrectionRemovesTheMeanError) {
  const core::sim::Dp200Config config = SimConfig();
  core::sim::Dp200Simulator simulator(config);
  const core::sim::Scene room = core::sim::FurnishedRoom();
  const Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();
  const core::RangeImage truth =
      core::sim::RenderIdeal(room, config.camera, T_world_sensor, config);
  const core::RangeImage raw = simulator.Capture(room, T_world_sensor);

  FrameFilter filter({}, config.noise);
  const core::RangeImage corrected = filter.Apply(raw).image;
  FrameFilterConfig no_bias;
  no_bias.bias_correction = false;
  FrameFilter uncorrected_filter(no_bias, config.noise);
  const core::RangeImage uncorrected = uncorrected_filter.Apply(raw).image;

  const auto [before_m, n_before] = MeanDifference(uncorrected, truth);
  const auto [after_m, n_after] = MeanDifference(corrected, truth);
  ASSERT_GT(n_after, 1000);
  EXPECT_EQ(n_before, n_after);
  // The model's bias is +0.5..2.8 cm over the intensities a room gives; the mean of ~2000
  // pixels with sigma <= 4 cm has a standard error below 1 mm, so 3 mm bounds what is left.
  EXPECT_GT(before_m, 0.005);
  EXPECT_LT(std::abs(after_m), 0.003);
  // Phase wrapping is not in play in a 4 x 5 m room: every range is a plain r - bias(I).
  for (size_t i = 0; i < raw.range_m.size(); ++i) {
    if (!std::isfinite(corrected.range_m[i])) continue;
    EXPECT_NEAR(corrected.range_m[i], raw.range_m[i] - config.noise.Bias(raw.intensity[i]), 1e-6);
  }
}

TEST(FrameFilter, MedianRemovesAnIsolatedSpike) {
  const core::sim::Dp200Config config = SimConfig();
  const core::RangeImage truth =
      core::sim::RenderIdeal(core::sim::FlatWall(/*distance_m=*/1.0), config.camera,
                             Eigen::Isometry3d::Identity(), config);
  core::RangeImage raw = truth;
  const int spike = raw.Index(32, 32);
  raw.range_m[spike] += 0.5f;
  FrameFilterConfig median;
  median.validity_window = false;
  median.bias_correction = false;
  median.median = core::ParseMedianConfig("3x3x1");
  ASSERT_EQ(median.Validate(), "");
  FrameFilter filter(median, config.noise);
  const core::RangeImage filtered = filter.Apply(raw).image;
  // A flat wall 1 m away: the 3x3 neighbours differ from the centre by < 1 mm.
  EXPECT_NEAR(filtered.range_m[spike], truth.range_m[spike], 1e-3);
  median.median.reset();
  FrameFilter without(median, config.noise);
  EXPECT_NEAR(without.Apply(raw).image.range_m[spike], truth.range_m[spike] + 0.5, 1e-6);
}

TEST(FrameFilter, BiasBeyondTheRangeLeavesNoReturn) {
  const core::NoiseModel noise = core::sim::Dp200NoiseModel();
  core::RangeImage raw(3, 1, /*with_intensity=*/true);
  const float intensity = 20;  // in the window, where the bias is several centimetres
  const float bias_m = static_cast<float>(noise.Bias(intensity));
  ASSERT_GT(bias_m, 0.01f);
  raw.range_m = {bias_m / 2, bias_m * 0.99f, 1.0f};
  raw.intensity = {intensity, intensity, intensity};
  FrameFilter filter({}, noise);
  const FrameFilterResult result = filter.Apply(raw);
  EXPECT_TRUE(std::isnan(result.image.range_m[0])) << "r - bias < 0";
  EXPECT_TRUE(std::isnan(result.image.range_m[1])) << "r just below the bias";
  EXPECT_NEAR(result.image.range_m[2], 1.0f - bias_m, 1e-6);
  EXPECT_EQ(result.non_positive, 2);
}

TEST(FrameFilter, DepthOnlyModelPassesFramesThrough) {
  core::RangeImage raw(4, 3);
  raw.range_m = {1, 2, NAN, 4, 5, 6, 7, 8, 9, 10, 11, 12};
  FrameFilter filter({}, core::KinectDepthNoise());
  const FrameFilterResult result = filter.Apply(raw);
  EXPECT_EQ(result.image.ValidCount(), 11);
  EXPECT_EQ(result.corrected, 0);
  for (size_t i = 0; i < raw.range_m.size(); ++i)
    if (i != 2) {
      EXPECT_EQ(result.image.range_m[i], raw.range_m[i]);
    }
}

}  // namespace
}  // namespace sightline::core
