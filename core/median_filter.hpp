#pragma once
// Spatio-temporal median filter over X x Y pixels and T frames (paper §2.3), invalid-aware: the
// output is the median of the VALID (finite) range samples in the window, so NaNs never drag the
// result. Causal: the output for the newest frame uses it and the T-1 frames before it.
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/range_image.hpp"

namespace sightline::core {

struct MedianConfig {
  int size_x = 3, size_y = 3, size_t = 1;  // window in pixels (x, y) and frames; all odd, >= 1
  // Output valid only if >= this fraction of the window's samples (clipped to the image and to
  // the frames held) is valid.
  double min_valid_fraction = 0.5;
  // The centre pixel must be valid in the newest frame, so the filter never grows surfaces into
  // holes or past edges.
  bool require_valid_centre = true;

  // Empty when usable; otherwise what is wrong (even or non-positive size, bad fraction).
  std::string Validate() const;
};

// Parses "XxYxT" (e.g. "3x3x3", "5x5x1"; 'x' or 'X') into `base` with its sizes replaced.
// nullopt when the text is not three positive integers; sizes are checked by Validate(), not here.
std::optional<MedianConfig> ParseMedianConfig(std::string_view text_xyt, MedianConfig base = {});

class SpatioTemporalMedianFilter {
 public:
  // Precondition: config.Validate() is empty (debug-asserted; sizes are clamped to >= 1 otherwise).
  explicit SpatioTemporalMedianFilter(MedianConfig config);

  // Filters `newest` with the frames held (up to size_t, newest included) and keeps it in the
  // history. A frame whose width, height or intensity presence differs from the history resets it
  // first. Output: same size and timestamp as `newest`; range is the median of the window's valid
  // samples or NaN; intensity (when present) is the median of the same samples' intensities, and
  // the newest raw intensity where the output is invalid.
  RangeImage Push(const RangeImage& newest);

  // Forgets the history: the next Push sees only its own frame in time.
  void Reset();

  // Frames currently held (<= config.size_t).
  int FramesHeld() const { return held_; }
  const MedianConfig& config() const { return config_; }

 private:
  MedianConfig config_;
  std::vector<RangeImage> ring_;  // size_t slots, reused so steady state allocates nothing new
  int newest_slot_ = -1;          // slot of the newest frame, -1 when empty
  int held_ = 0;
  std::vector<float> scratch_range_;      // one window of valid samples, reused across pixels
  std::vector<float> scratch_intensity_;  // their intensities
};

// Offline: output[i] is what SpatioTemporalMedianFilter(config).Push gives for frames[i] after
// frames[0..i-1] were pushed (so the first T-1 outputs use fewer frames).
std::vector<RangeImage> MedianFilterStack(std::span<const RangeImage> frames,
                                          const MedianConfig& config);

}  // namespace sightline::core
