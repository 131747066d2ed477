#pragma once
// What the robot does to a frame before sending it (paper §2.2): pixels whose received intensity
// lies outside the noise model's valid window become invalid (too dark / saturated), and the
// remaining ranges are corrected by the calibrated mean error, r <- r - bias(I).
#include "core/noise_model.hpp"
#include "core/range_image.hpp"

namespace sightline::core {

struct RangeCorrectionResult {
  RangeImage image;                // corrected copy; intensity passed through unchanged
  int too_dark = 0;                // valid pixels invalidated: I < min_intensity (or I not finite)
  int saturated = 0;               // valid pixels invalidated: I > max_intensity
  int corrected = 0;               // valid pixels kept, range minus bias(I)
  bool intensity_missing = false;  // intensity model but the image has none: passed through
};

// Applies `model` to `raw`. Intensity models need raw.HasIntensity(); without it the image is
// returned unchanged with intensity_missing set. Depth-only models leave every range (and NaN)
// as it is. Invalid input pixels stay NaN and are not counted. Ranges in metres.
RangeCorrectionResult CorrectRange(const RangeImage& raw, const NoiseModel& model);

}  // namespace sightline::core
