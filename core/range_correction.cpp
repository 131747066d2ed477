#include "core/range_correction.hpp"

#include <cmath>

namespace sightline::core {

RangeCorrectionResult CorrectRange(const RangeImage& raw, const NoiseModel& model) {
  RangeCorrectionResult result;
  result.image = raw;
  if (model.kind != NoiseKind::kIntensity) return result;  // depth-only: no bias, no window
  if (!raw.HasIntensity()) {
    result.intensity_missing = true;
    return result;
  }
  std::vector<float>& range_m = result.image.range_m;
  const std::vector<float>& intensity = raw.intensity;
  for (std::size_t i = 0; i < range_m.size(); ++i) {
    if (!std::isfinite(range_m[i])) continue;
    const double in = intensity[i];
    if (in > model.max_intensity) {
      range_m[i] = kInvalidRange;
      ++result.saturated;
    } else if (!(in >= model.min_intensity)) {  // also catches NaN intensity: no usable return
      range_m[i] = kInvalidRange;
      ++result.too_dark;
    } else {
      // Paper §2.2: "a spline through mean error vs intensity corrects range before use".
      range_m[i] = static_cast<float>(range_m[i] - model.Bias(in));
      ++result.corrected;
    }
  }
  return result;
}

}  // namespace sightline::core
