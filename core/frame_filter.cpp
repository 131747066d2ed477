#include "core/frame_filter.hpp"

#include <cmath>
#include <limits>
#include <utility>

#include "core/range_correction.hpp"

namespace sightline::core {

std::string FrameFilterConfig::Validate() const {
  if (median) return median->Validate();
  return "";
}

FrameFilter::FrameFilter(FrameFilterConfig config, NoiseModel noise)
    : config_(std::move(config)), noise_(std::move(noise)) {
  if (config_.median) median_.emplace(*config_.median);
}

FrameFilterResult FrameFilter::Apply(const RangeImage& raw) {
  FrameFilterResult result;
  const bool intensity_model = noise_.kind == NoiseKind::kIntensity && raw.HasIntensity();
  if (intensity_model && (config_.validity_window || config_.bias_correction)) {
    // CorrectRange does both steps; a disabled step is switched off through its model part.
    NoiseModel model = noise_;
    if (!config_.validity_window) {
      model.min_intensity = -std::numeric_limits<double>::infinity();
      model.max_intensity = std::numeric_limits<double>::infinity();
    }
    if (!config_.bias_correction) model.bias_of_intensity = CubicSpline();
    RangeCorrectionResult corrected = CorrectRange(raw, model);
    result.image = std::move(corrected.image);
    result.too_dark = corrected.too_dark;
    result.saturated = corrected.saturated;
    result.corrected = config_.bias_correction ? corrected.corrected : 0;
    // A bias larger than the measured range leaves no return, not a negative distance (which
    // the server would refuse, losing the whole frame for one pixel).
    for (float& r : result.image.range_m)
      if (r <= 0.0f) {
        r = kInvalidRange;
        ++result.non_positive;
      }
  } else {
    result.image = raw;
  }
  if (median_) result.image = median_->Push(result.image);
  return result;
}

}  // namespace sightline::core
