#pragma once
// What the agent does to every frame before spooling it (paper §2.2-2.3), in this order:
//   1. validity window: pixels whose intensity lies outside the noise model's window -> NaN
//   2. bias correction: r <- r - bias(I) (core/range_correction.hpp); a range left <= 0 -> NaN
//   3. spatio-temporal median X x Y x T (core/median_filter.hpp), when configured
// Steps 1-2 need an intensity noise model and frames with intensity; otherwise they pass the
// frame through (depth-only sensors have neither a window nor a bias).
#include <optional>
#include <string>

#include "core/median_filter.hpp"
#include "core/noise_model.hpp"
#include "core/range_image.hpp"

namespace sightline::agent {

struct FilterConfig {
  bool validity_window = true;               // intensity outside [min, max] -> invalid
  bool bias_correction = true;               // subtract the calibrated mean error
  std::optional<core::MedianConfig> median;  // absent: no median filter

  // Empty when usable; otherwise what is wrong (the median's sizes).
  std::string Validate() const;
};

// Per-frame counts, for the status line and tests.
struct FilterResult {
  core::RangeImage image;
  int too_dark = 0;      // valid pixels invalidated below the window
  int saturated = 0;     // valid pixels invalidated above it
  int corrected = 0;     // pixels whose range was bias-corrected
  int non_positive = 0;  // of those, invalidated because the correction left a range <= 0
};

class FilterPipeline {
 public:
  // Precondition: config.Validate() is empty.
  FilterPipeline(FilterConfig config, core::NoiseModel noise);

  // Filters one frame (metres, NaN invalid); the median keeps the last T-1 frames.
  FilterResult Apply(const core::RangeImage& raw);

  const FilterConfig& config() const { return config_; }

 private:
  FilterConfig config_;
  core::NoiseModel noise_;
  std::optional<core::SpatioTemporalMedianFilter> median_;
};

}  // namespace sightline::agent
