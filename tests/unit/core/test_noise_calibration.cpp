#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "core/noise_calibration.hpp"

namespace sightline::core {
namespace {

// The synthetic sensor's truth: sigma falls with intensity and rises again above 350 (paper §2.2's
// shape); the bias is a few mm to a cm, largest for dark pixels.
double TrueSigmaM(double intensity) {
  const double rise = intensity > 350 ? 2e-6 * (intensity - 350) * (intensity - 350) : 0.0;
  return 0.002 + 0.6 / intensity + rise;
}
double TrueBiasM(double intensity) {
  return 0.03 * std::exp(-intensity / 70) - 0.003 + 2e-5 * (intensity - 200);
}

constexpr double kSaturatedAbove = 400;  // the synthetic sensor reports NaN beyond these
constexpr double kTooDarkBelow = 20;

// Noise-free intensity of pixel (u, v) of a perpendicular plane at distance_m: cos^4 vignetting,
// four albedo stripes across u, inverse-square falloff (300 at the centre of a white plane at 60
// cm).
double TrueIntensity(const CameraModel& camera, int u, int v, double distance_m, bool textured) {
  if (!textured) return 200.0;
  const double cos2 = 1.0 / camera.RayZ1(u, v).squaredNorm();
  const double kAlbedo[4] = {1.0, 0.55, 0.8, 0.35};
  const double albedo = kAlbedo[std::min(3, u * 4 / camera.width)];
  return 300.0 * cos2 * cos2 * albedo * (0.6 / distance_m) * (0.6 / distance_m);
}

// `count` captures of the plane: range = true + bias(I) + sigma(I) N(0,1), intensity with 1 %
// noise, 2 % random dropouts, NaN outside the sensor's window.
std::vector<RangeImage> CapturePlane(const CameraModel& camera, double distance_m, int count,
                                     uint64_t seed, bool textured = true) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::bernoulli_distribution dropout(0.02);
  std::vector<RangeImage> captures;
  for (int k = 0; k < count; ++k) {
    RangeImage image(camera.width, camera.height, /*with_intensity=*/true);
    for (int v = 0; v < camera.height; ++v) {
      for (int u = 0; u < camera.width; ++u) {
        const int i = image.Index(u, v);
        const double intensity = TrueIntensity(camera, u, v, distance_m, textured);
        const double true_range_m = camera.range_kind == RangeKind::kRadial
                                        ? distance_m * camera.RayZ1(u, v).norm()
                                        : distance_m;
        image.intensity[i] = static_cast<float>(intensity * (1 + 0.01 * gauss(rng)));
        const double r = true_range_m + TrueBiasM(intensity) + TrueSigmaM(intensity) * gauss(rng);
        const bool outside = intensity > kSaturatedAbove || intensity < kTooDarkBelow;
        image.range_m[i] = outside || dropout(rng) ? kInvalidRange : static_cast<float>(r);
      }
    }
    captures.push_back(std::move(image));
  }
  return captures;
}

// The acceptance bounds of the brief: sigma within 10 % and bias within 2 mm at the bin centres.
// Expected errors are far smaller: >= 10 pixels x ~98 captures per bin give a pooled sigma to
// ~2 % (1/sqrt(2 dof)) and a bias to ~0.3 mm; within-bin curvature adds well under 1 %.
void ExpectMatchesTruth(const CalibrationResult& result) {
  ASSERT_EQ(result.error, "");
  EXPECT_EQ(result.model.Validate(), "");
  for (const CalibrationBin& bin : result.bins) {
    SCOPED_TRACE(testing::Message() << "bin at I = " << bin.intensity);
    const double sigma = result.model.Sigma(bin.intensity, /*range_m=*/0.6);
    EXPECT_NEAR(sigma / TrueSigmaM(bin.intensity), 1.0, 0.10);
    EXPECT_NEAR(result.model.Bias(bin.intensity), TrueBiasM(bin.intensity), 0.002);
  }
}

void PrintBins(const char* title, const CalibrationResult& result) {
  std::printf(
      "%s: %zu bins, %d pixels, window [%.1f, %.1f], LOO sigma rel rms %.3f max %.3f, "
      "bias rms %.2f mm\n",
      title, result.bins.size(), result.pixels_used, result.model.min_intensity,
      result.model.max_intensity, result.sigma_rel_rms, result.sigma_rel_max,
      result.bias_rms_m * 1e3);
  for (const CalibrationBin& b : result.bins)
    std::printf("  I %6.1f  n %4d  sigma %.2f mm (true %.2f)  bias %+.2f mm (true %+.2f)\n",
                b.intensity, b.pixels, b.sigma_m * 1e3, TrueSigmaM(b.intensity) * 1e3,
                b.bias_m * 1e3, TrueBiasM(b.intensity) * 1e3);
}

TEST(NoiseCalibration, SingleDistanceRecoversSigmaAndBiasForBothRangeKinds) {
  for (RangeKind kind : {RangeKind::kRadial, RangeKind::kZDepth}) {
    SCOPED_TRACE(kind == RangeKind::kRadial ? "radial" : "z-depth");
    CameraModel camera;
    camera.range_kind = kind;
    const std::vector<RangeImage> captures = CapturePlane(camera, 0.6, 100, /*seed=*/11);
    const CalibrationResult result = CalibrateNoiseModel(captures, 0.6, camera);
    if (kind == RangeKind::kRadial) PrintBins("single distance 0.6 m", result);
    ExpectMatchesTruth(result);
    EXPECT_GE(result.bins.size(), 8u);  // 16 bins over [45, 300]; thin tails may be dropped
    // Every pixel is in the window at 60 cm; 2 % dropout keeps ~98 of 100 captures >= 90.
    EXPECT_EQ(result.pixels_used, camera.PixelCount());
    // The window is only what was observed: inside the true intensities of this plane (~45 to
    // ~298), nowhere near the sensor's real limits of 20 and 400.
    EXPECT_GT(result.model.min_intensity, 40);
    EXPECT_LT(result.model.max_intensity, 300);
    EXPECT_GT(result.model.max_intensity - result.model.min_intensity, 150);
    // Leave-one-out misfit of a smooth truth: spline interpolation plus ~2 % bin noise.
    EXPECT_LT(result.sigma_rel_rms, 0.05);
    EXPECT_LT(result.sigma_rel_max, 0.15);
    EXPECT_LT(result.bias_rms_m, 0.001);
    // ...and not zero: a misfit measured at the knots themselves would be rounding (~1e-16).
    EXPECT_GT(result.sigma_rel_rms, 1e-4);
  }
}

TEST(NoiseCalibration, FixedBinWidthAlsoWorks) {
  const CameraModel camera;
  const std::vector<RangeImage> captures = CapturePlane(camera, 0.6, 50, /*seed=*/12);
  CalibrationConfig config;
  config.bin_width = 20;
  const CalibrationResult result = CalibrateNoiseModel(captures, 0.6, camera, config);
  ExpectMatchesTruth(result);
  for (size_t k = 1; k < result.bins.size(); ++k)
    EXPECT_GT(result.bins[k].intensity, result.bins[k - 1].intensity);
}

TEST(NoiseCalibration, MergingDistancesWidensTheWindow) {
  const CameraModel camera;
  const std::vector<RangeImage> near = CapturePlane(camera, 0.45, 40, /*seed=*/21);
  const std::vector<RangeImage> mid = CapturePlane(camera, 0.60, 40, /*seed=*/22);
  const std::vector<RangeImage> far = CapturePlane(camera, 0.90, 40, /*seed=*/23);
  const std::vector<PlaneCaptureSet> sets = {{0.45, near}, {0.60, mid}, {0.90, far}};
  CalibrationConfig config;
  config.bin_width = 25;
  const CalibrationResult merged = CalibrateNoiseModel(sets, camera, config);
  PrintBins("merged 0.45 / 0.60 / 0.90 m", merged);
  ExpectMatchesTruth(merged);
  const CalibrationResult single = CalibrateNoiseModel(mid, 0.60, camera, config);
  ASSERT_EQ(single.error, "");
  // Far plane reaches down to ~20, the near one up to the saturation limit 400.
  EXPECT_LT(merged.model.min_intensity, single.model.min_intensity - 15);
  EXPECT_GT(merged.model.max_intensity, single.model.max_intensity + 60);
  EXPECT_LE(merged.model.max_intensity, kSaturatedAbove);
  EXPECT_GE(merged.model.min_intensity, kTooDarkBelow);
}

TEST(NoiseCalibration, ErrorsSayWhy) {
  const CameraModel camera;
  const std::vector<RangeImage> captures = CapturePlane(camera, 0.6, 3, /*seed=*/31);

  EXPECT_NE(CalibrateNoiseModel(std::span(captures).first(1), 0.6, camera).error.find(">= 2"),
            std::string::npos);
  EXPECT_NE(CalibrateNoiseModel(std::span<const RangeImage>(), 0.6, camera).error, "");

  std::vector<RangeImage> mismatched = captures;
  mismatched[1] = RangeImage(32, 32, /*with_intensity=*/true);
  EXPECT_NE(CalibrateNoiseModel(mismatched, 0.6, camera).error.find("match"), std::string::npos);

  std::vector<RangeImage> depth_only = captures;
  depth_only[2].intensity.clear();
  EXPECT_NE(CalibrateNoiseModel(depth_only, 0.6, camera).error.find("intensity"),
            std::string::npos);

  EXPECT_NE(CalibrateNoiseModel(captures, 0.0, camera).error.find("distance"), std::string::npos);
  EXPECT_NE(CalibrateNoiseModel(captures, std::nan(""), camera).error, "");

  // A uniform white plane with no vignetting shows one intensity: one bin, no spline.
  const std::vector<RangeImage> flat = CapturePlane(camera, 0.6, 10, /*seed=*/32,
                                                    /*textured=*/false);
  const CalibrationResult too_few = CalibrateNoiseModel(flat, 0.6, camera);
  EXPECT_NE(too_few.error.find("bins"), std::string::npos) << too_few.error;

  std::vector<RangeImage> all_invalid = captures;
  for (RangeImage& image : all_invalid)
    std::fill(image.range_m.begin(), image.range_m.end(), kInvalidRange);
  EXPECT_NE(CalibrateNoiseModel(all_invalid, 0.6, camera).error, "");

  EXPECT_NE(CalibrateNoiseModel(std::span<const PlaneCaptureSet>(), camera).error, "");
}

}  // namespace
}  // namespace sightline::core
