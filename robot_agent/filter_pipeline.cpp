#include "robot_agent/filter_pipeline.hpp"

#include <cmath>
#include <limits>
#include <utility>

#include "core/range_correction.hpp"

namespace sightline::agent {

std::string FilterConfig::Validate() const {
  if (median) return median->Validate();
  return "";
}

FilterPipeline::FilterPipeline(FilterConfig config, core::NoiseModel noise)
    : config_(std::move(config)), noise_(std::move(noise)) {
  if (config_.median) median_.emplace(*config_.median);
}

FilterResult FilterPipeline::Apply(const core::RangeImage& raw) {
  FilterResult result;
  const bool intensity_model = noise_.kind == core::NoiseKind::kIntensity && raw.HasIntensity();
  if (intensity_model && (config_.validity_window || config_.bias_correction)) {
    // CorrectRange does both steps; a disabled step is switched off through its model part.
    core::NoiseModel model = noise_;
    if (!config_.validity_window) {
      model.min_intensity = -std::numeric_limits<double>::infinity();
      model.max_intensity = std::numeric_limits<double>::infinity();
    }
    if (!config_.bias_correction) model.bias_of_intensity = core::CubicSpline();
    core::RangeCorrectionResult corrected = core::CorrectRange(raw, model);
    result.image = std::move(corrected.image);
    result.too_dark = corrected.too_dark;
    result.saturated = corrected.saturated;
    result.corrected = config_.bias_correction ? corrected.corrected : 0;
    // A bias larger than the measured range leaves no return, not a negative distance (which
    // the server would refuse, losing the whole frame for one pixel).
    for (float& r : result.image.range_m)
      if (r <= 0.0f) {
        r = core::kInvalidRange;
        ++result.non_positive;
      }
  } else {
    result.image = raw;
  }
  if (median_) result.image = median_->Push(result.image);
  return result;
}

}  // namespace sightline::agent
