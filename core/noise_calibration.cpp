#include "core/noise_calibration.hpp"

#include <algorithm>
#include <cmath>

namespace sightline::core {
namespace {

// More bins than this means bin_width is a typo for the intensity scale at hand.
constexpr long kMaxBins = 100000;

struct PixelStat {
  double intensity;  // mean over the captures where the pixel is valid
  double error_m;    // mean measured minus true range, m
  double variance;   // unbiased temporal variance of range, m^2
  int dof;           // valid captures - 1
};

std::string ValidateInputs(std::span<const PlaneCaptureSet> sets, const CameraModel& camera,
                           const CalibrationConfig& config) {
  if (!camera.IsValid()) return "camera model is invalid";
  if (!(config.min_valid_fraction >= 0 && config.min_valid_fraction <= 1))
    return "min_valid_fraction must be in [0, 1]";
  if (!(config.bin_width >= 0) ||
      (config.bin_width == 0 && (config.num_bins < 1 || !(config.min_bin_width >= 0))))
    return "need bin_width > 0, or num_bins >= 1 with min_bin_width >= 0";
  if (config.min_bins < 2) return "min_bins must be >= 2 (a spline needs two knots)";
  if (sets.empty()) return "no capture sets";
  for (const PlaneCaptureSet& set : sets) {
    if (!(set.distance_m > 0) || !std::isfinite(set.distance_m))
      return "plane distance must be positive and finite";
    if (set.captures.size() < 2)
      return "need >= 2 captures per distance for a temporal std (got " +
             std::to_string(set.captures.size()) + ")";
    for (const RangeImage& image : set.captures) {
      if (image.width != camera.width || image.height != camera.height ||
          image.range_m.size() != static_cast<std::size_t>(camera.PixelCount()))
        return "capture size " + std::to_string(image.width) + "x" + std::to_string(image.height) +
               " does not match the camera " + std::to_string(camera.width) + "x" +
               std::to_string(camera.height);
      if (image.intensity.size() != image.range_m.size())
        return "captures must carry intensity (noise is calibrated against it)";
    }
  }
  return {};
}

// Appends the per-pixel statistics of one plane distance to `stats`.
void AccumulatePixels(const PlaneCaptureSet& set, const CameraModel& camera,
                      const CalibrationConfig& config, std::vector<PixelStat>& stats) {
  const int pixel_count = camera.PixelCount();
  std::vector<double> true_range_m(pixel_count);
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u)
      true_range_m[v * camera.width + u] = camera.range_kind == RangeKind::kRadial
                                               ? set.distance_m * camera.RayZ1(u, v).norm()
                                               : set.distance_m;
  // Sums of d = r - true range (not of r): the shift keeps sum(d^2) - n mean^2 well conditioned.
  std::vector<int> count(pixel_count, 0);
  std::vector<double> sum_d(pixel_count, 0), sum_d2(pixel_count, 0), sum_i(pixel_count, 0);
  for (const RangeImage& image : set.captures) {
    for (int p = 0; p < pixel_count; ++p) {
      const float r = image.range_m[p];
      const float in = image.intensity[p];
      if (!std::isfinite(r) || !std::isfinite(in)) continue;
      const double d = r - true_range_m[p];
      ++count[p];
      sum_d[p] += d;
      sum_d2[p] += d * d;
      sum_i[p] += in;
    }
  }
  const int n_captures = static_cast<int>(set.captures.size());
  const int min_count =
      std::max(2, static_cast<int>(std::ceil(config.min_valid_fraction * n_captures - 1e-9)));
  for (int p = 0; p < pixel_count; ++p) {
    const int n = count[p];
    if (n < min_count) continue;
    const double mean_d = sum_d[p] / n;
    const double variance = std::max(0.0, (sum_d2[p] - n * mean_d * mean_d) / (n - 1));
    stats.push_back({sum_i[p] / n, mean_d, variance, n - 1});
  }
}

// Leave-one-out misfit of the interior knots: the spline through all bins but k, at bin k.
void ReportFitError(const std::vector<CalibrationBin>& bins, CalibrationResult& result) {
  const std::size_t n = bins.size();
  double sum_rel2 = 0, sum_bias2 = 0;
  int interior = 0;
  std::vector<double> xs, sigmas, biases;
  for (std::size_t k = 1; k + 1 < n; ++k) {
    xs.clear();
    sigmas.clear();
    biases.clear();
    for (std::size_t j = 0; j < n; ++j) {
      if (j == k) continue;
      xs.push_back(bins[j].intensity);
      sigmas.push_back(bins[j].sigma_m);
      biases.push_back(bins[j].bias_m);
    }
    const double x = bins[k].intensity;
    const double rel = (CubicSpline(xs, sigmas)(x) - bins[k].sigma_m) / bins[k].sigma_m;
    const double bias_misfit = CubicSpline(xs, biases)(x) - bins[k].bias_m;
    sum_rel2 += rel * rel;
    sum_bias2 += bias_misfit * bias_misfit;
    result.sigma_rel_max = std::max(result.sigma_rel_max, std::abs(rel));
    ++interior;
  }
  if (interior > 0) {
    result.sigma_rel_rms = std::sqrt(sum_rel2 / interior);
    result.bias_rms_m = std::sqrt(sum_bias2 / interior);
  }
}

}  // namespace

CalibrationResult CalibrateNoiseModel(std::span<const RangeImage> captures, double plane_distance_m,
                                      const CameraModel& camera, const CalibrationConfig& config) {
  const PlaneCaptureSet set{plane_distance_m, captures};
  return CalibrateNoiseModel(std::span<const PlaneCaptureSet>(&set, 1), camera, config);
}

CalibrationResult CalibrateNoiseModel(std::span<const PlaneCaptureSet> sets,
                                      const CameraModel& camera, const CalibrationConfig& config) {
  CalibrationResult result;
  result.error = ValidateInputs(sets, camera, config);
  if (!result.error.empty()) return result;

  std::vector<PixelStat> stats;
  for (const PlaneCaptureSet& set : sets) AccumulatePixels(set, camera, config, stats);
  result.pixels_used = static_cast<int>(stats.size());
  if (stats.empty()) {
    result.error = "no pixel was valid in enough captures";
    return result;
  }

  // Bin by mean intensity.
  double i_min = stats.front().intensity, i_max = i_min;
  for (const PixelStat& s : stats) {
    i_min = std::min(i_min, s.intensity);
    i_max = std::max(i_max, s.intensity);
  }
  long n_bins;
  double first_edge, width;
  if (config.bin_width > 0) {
    width = config.bin_width;
    first_edge = std::floor(i_min / width) * width;  // aligned, so merged runs share bin edges
    n_bins = static_cast<long>(std::floor(i_max / width) - std::floor(i_min / width)) + 1;
  } else {
    width = std::max((i_max - i_min) / config.num_bins, config.min_bin_width);
    first_edge = i_min;
    n_bins =
        width > 0 ? std::max(1L, static_cast<long>(std::ceil((i_max - i_min) / width - 1e-9))) : 1L;
  }
  if (n_bins > kMaxBins) {
    result.error = "bin_width gives more than 100000 bins over the observed intensities";
    return result;
  }
  struct BinSums {
    int pixels = 0;
    double intensity = 0, error_m = 0, variance_dof = 0, dof = 0;
  };
  std::vector<BinSums> sums(static_cast<std::size_t>(n_bins));
  for (const PixelStat& s : stats) {
    const long b = width > 0 ? std::clamp(static_cast<long>((s.intensity - first_edge) / width), 0L,
                                          n_bins - 1)
                             : 0L;  // all pixels at one intensity: one bin
    BinSums& bin = sums[b];
    ++bin.pixels;
    bin.intensity += s.intensity;
    bin.error_m += s.error_m;
    bin.variance_dof += s.variance * s.dof;  // pooled variance: each pixel weighted by its dof
    bin.dof += s.dof;
  }
  for (const BinSums& bin : sums) {
    if (bin.pixels < config.min_pixels_per_bin || bin.dof <= 0) continue;
    result.bins.push_back({bin.intensity / bin.pixels, bin.pixels,
                           std::sqrt(bin.variance_dof / bin.dof), bin.error_m / bin.pixels});
  }
  if (static_cast<int>(result.bins.size()) < config.min_bins) {
    result.error = "only " + std::to_string(result.bins.size()) +
                   " intensity bins with >= " + std::to_string(config.min_pixels_per_bin) +
                   " pixels (need " + std::to_string(config.min_bins) +
                   "): the captures span too narrow an intensity range";
    return result;
  }

  std::vector<double> xs, sigmas, biases;
  NoiseModel& model = result.model;
  model.kind = NoiseKind::kIntensity;
  for (const CalibrationBin& bin : result.bins) {
    xs.push_back(bin.intensity);
    sigmas.push_back(std::max(bin.sigma_m, model.min_sigma_m));  // keeps Validate() happy
    biases.push_back(bin.bias_m);
  }
  model.sigma_of_intensity = CubicSpline(xs, sigmas);
  model.bias_of_intensity = CubicSpline(xs, biases);
  // Only what was observed: beyond the outermost bins the sensor was never seen to measure.
  model.min_intensity = xs.front();
  model.max_intensity = xs.back();
  ReportFitError(result.bins, result);
  return result;
}

}  // namespace sightline::core
