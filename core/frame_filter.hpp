#pragma once
// What every frame goes through before registration (paper §2.2-2.3): on the robot, the agent
// runs it before spooling; `sightline track` runs it on datasets. In this order:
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

namespace sightline::core {

struct FrameFilterConfig {
  bool validity_window = true;         // intensity outside [min, max] -> invalid
  bool bias_correction = true;         // subtract the calibrated mean error
  std::optional<MedianConfig> median;  // absent: no median filter

  // Empty when usable; otherwise what is wrong (the median's sizes).
  std::string Validate() const;
};

// Per-frame counts, for the status line and tests.
struct FrameFilterResult {
  RangeImage image;
  int too_dark = 0;      // valid pixels invalidated below the window
  int saturated = 0;     // valid pixels invalidated above it
  int corrected = 0;     // pixels whose range was bias-corrected
  int non_positive = 0;  // of those, invalidated because the correction left a range <= 0
};

class FrameFilter {
 public:
  // Precondition: config.Validate() is empty.
  FrameFilter(FrameFilterConfig config, NoiseModel noise);

  // Filters one frame (metres, NaN invalid); the median keeps the last T-1 frames.
  FrameFilterResult Apply(const RangeImage& raw);

  const FrameFilterConfig& config() const { return config_; }

 private:
  FrameFilterConfig config_;
  NoiseModel noise_;
  std::optional<SpatioTemporalMedianFilter> median_;
};

}  // namespace sightline::core
