#include <gtest/gtest.h>

#include <cmath>

#include "core/range_correction.hpp"

namespace sightline::core {
namespace {

// A DP200-like model: valid window [50, 400], bias from +2 cm (dark) to -1 cm (bright).
NoiseModel TestIntensityModel() {
  NoiseModel model;
  model.kind = NoiseKind::kIntensity;
  model.sigma_of_intensity = CubicSpline({50, 200, 400}, {0.010, 0.004, 0.008});
  model.bias_of_intensity = CubicSpline({50, 200, 400}, {0.020, 0.002, -0.010});
  model.min_intensity = 50;
  model.max_intensity = 400;
  return model;
}

// One row: dark, at the lower edge, mid, at the upper edge, saturated, invalid range, NaN
// intensity.
RangeImage TestRow() {
  RangeImage image(7, 1, /*with_intensity=*/true);
  const float ranges[7] = {1.0f, 1.1f, 1.2f, 1.3f, 1.4f, kInvalidRange, 1.6f};
  const float intensities[7] = {30, 50, 200, 400, 450, 200, std::nanf("")};
  for (int i = 0; i < 7; ++i) {
    image.range_m[i] = ranges[i];
    image.intensity[i] = intensities[i];
  }
  image.t_capture_ns = 123;
  return image;
}

TEST(RangeCorrection, InvalidatesOutsideWindowAndSubtractsBias) {
  const NoiseModel model = TestIntensityModel();
  ASSERT_EQ(model.Validate(), "");
  const RangeImage raw = TestRow();
  const RangeCorrectionResult result = CorrectRange(raw, model);
  EXPECT_EQ(result.too_dark, 2);   // I = 30 and I = NaN
  EXPECT_EQ(result.saturated, 1);  // I = 450
  EXPECT_EQ(result.corrected, 3);  // the window is inclusive: 50, 200, 400
  EXPECT_FALSE(result.intensity_missing);
  const RangeImage& out = result.image;
  EXPECT_TRUE(std::isnan(out.range_m[0]));
  EXPECT_TRUE(std::isnan(out.range_m[4]));
  EXPECT_TRUE(std::isnan(out.range_m[5]));  // invalid stays invalid, not counted
  EXPECT_TRUE(std::isnan(out.range_m[6]));
  // Knot values are exact; the only rounding is the float store of r - bias (< 1e-7 m at 1 m).
  EXPECT_NEAR(out.range_m[1], 1.1 - 0.020, 1e-6);
  EXPECT_NEAR(out.range_m[2], 1.2 - 0.002, 1e-6);
  EXPECT_NEAR(out.range_m[3], 1.3 + 0.010, 1e-6);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(out.intensity[i], raw.intensity[i]);  // kept for weights
  EXPECT_TRUE(std::isnan(out.intensity[6]));
  EXPECT_EQ(out.t_capture_ns, raw.t_capture_ns);
}

TEST(RangeCorrection, BetweenKnotsFollowsTheSpline) {
  const NoiseModel model = TestIntensityModel();
  RangeImage image(1, 1, /*with_intensity=*/true);
  image.range_m[0] = 0.6f;
  image.intensity[0] = 123.0f;
  const RangeCorrectionResult result = CorrectRange(image, model);
  EXPECT_NEAR(result.image.range_m[0], 0.6 - model.bias_of_intensity(123.0), 1e-6);  // float
}

TEST(RangeCorrection, DepthOnlyModelPassesThrough) {
  const RangeImage raw = TestRow();
  const RangeCorrectionResult result = CorrectRange(raw, KinectDepthNoise());
  EXPECT_EQ(result.too_dark + result.saturated + result.corrected, 0);
  for (size_t i = 0; i < raw.range_m.size(); ++i) {
    if (std::isnan(raw.range_m[i])) {
      EXPECT_TRUE(std::isnan(result.image.range_m[i]));
    } else {
      EXPECT_EQ(result.image.range_m[i], raw.range_m[i]);
    }
  }
}

TEST(RangeCorrection, IntensityModelWithoutIntensityIsFlaggedAndPassedThrough) {
  RangeImage raw(3, 1);
  raw.range_m = {1.0f, kInvalidRange, 2.0f};
  const RangeCorrectionResult result = CorrectRange(raw, TestIntensityModel());
  EXPECT_TRUE(result.intensity_missing);
  EXPECT_EQ(result.corrected, 0);
  EXPECT_EQ(result.image.range_m[0], 1.0f);
  EXPECT_TRUE(std::isnan(result.image.range_m[1]));
  EXPECT_EQ(result.image.range_m[2], 2.0f);
}

TEST(RangeCorrection, EmptyImageIsFine) {
  const RangeCorrectionResult result = CorrectRange(RangeImage{}, TestIntensityModel());
  EXPECT_EQ(result.image.width, 0);
  EXPECT_TRUE(result.intensity_missing);  // an empty image carries no intensity either
}

}  // namespace
}  // namespace sightline::core
