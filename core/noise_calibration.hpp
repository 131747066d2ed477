#pragma once
// Noise-model calibration (paper §2.2): N captures of a plane perpendicular to the optical axis at
// a known distance D. Per pixel: temporal mean / std of the range and mean intensity; pixels are
// binned by mean intensity; per bin, bias = mean(mean range - true range) and sigma = the pooled
// unbiased std; sigma(I) and bias(I) are cubic splines through the bins. Captures at several
// distances can be merged to cover a wider intensity range than one distance shows.
#include <span>
#include <string>
#include <vector>

#include "core/camera_model.hpp"
#include "core/noise_model.hpp"
#include "core/range_image.hpp"

namespace sightline::core {

struct CalibrationConfig {
  double min_valid_fraction = 0.9;  // pixel used only if valid in >= this fraction of its
                                    // captures (and in >= 2, for a std): pixels that flicker at
                                    // the window edges would bias the statistics
  double bin_width = 0;             // intensity units; bins aligned to multiples of it. 0: use
                                    // num_bins over the observed mean-intensity range
  int num_bins = 16;                // when bin_width == 0
  double min_bin_width = 10;        // intensity units (DP200 scale), when bin_width == 0: a
                                    // narrower bin would resolve only the intensity noise of a
                                    // plane that shows one brightness
  int min_pixels_per_bin = 10;      // a bin with fewer used pixels is dropped
  int min_bins = 3;                 // fewer usable bins: calibration fails
};

// One plane distance and its captures (views: the caller keeps the images alive).
struct PlaneCaptureSet {
  double distance_m = 0;                 // plane to optical centre along the axis, m
  std::span<const RangeImage> captures;  // all with intensity, camera-sized
};

// One intensity bin's pooled statistics; the knots of the fitted splines.
struct CalibrationBin {
  double intensity = 0;  // mean of its pixels' mean intensities (the spline knot abscissa)
  int pixels = 0;
  double sigma_m = 0;  // pooled unbiased temporal std of range
  double bias_m = 0;   // mean of (pixel mean range - true range)
};

struct CalibrationResult {
  NoiseModel model;  // kIntensity; window = [lowest, highest] bin intensity observed
  std::vector<CalibrationBin> bins;  // increasing intensity
  int pixels_used = 0;               // pixels (over all sets) that passed min_valid_fraction
  // Fit error at the bins. A spline through every bin reproduces its knots exactly, so each
  // interior bin is predicted leave-one-out by the spline through the other bins instead.
  double sigma_rel_rms = 0;  // RMS of (sigma_fit - sigma_bin) / sigma_bin
  double sigma_rel_max = 0;  // max of |that|
  double bias_rms_m = 0;     // RMS of bias_fit - bias_bin, m
  std::string error;         // empty on success; otherwise why no model was produced
};

// The paper's procedure: `captures` (>= 2, with intensity, camera-sized) of a plane perpendicular
// to the optical axis at `plane_distance_m`. True range of pixel (u, v): D * |RayZ1(u, v)| for a
// radial camera, D for z-depth.
CalibrationResult CalibrateNoiseModel(std::span<const RangeImage> captures, double plane_distance_m,
                                      const CameraModel& camera,
                                      const CalibrationConfig& config = {});

// Several distances merged: per-pixel statistics are taken per set, then all pixels are binned
// together (bias and sigma are modelled as functions of intensity alone).
CalibrationResult CalibrateNoiseModel(std::span<const PlaneCaptureSet> sets,
                                      const CameraModel& camera,
                                      const CalibrationConfig& config = {});

}  // namespace sightline::core
