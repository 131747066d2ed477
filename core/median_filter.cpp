#include "core/median_filter.hpp"

#include <algorithm>
#include <cassert>
#include <charconv>
#include <cmath>

namespace sightline::core {
namespace {

// Cap on X*Y*T, so a typo such as "333x3x3" is caught where config enters, not in a huge buffer.
constexpr long kMaxWindowSamples = 1 << 16;

bool SameShape(const RangeImage& a, const RangeImage& b) {
  return a.width == b.width && a.height == b.height && a.HasIntensity() == b.HasIntensity();
}

// Median of values[0, n), n >= 1, reordering them. Even n: mean of the two middle values (the
// usual definition; unbiased for symmetric noise), computed in float as (lo + hi) * 0.5f.
float MedianInPlace(float* values, int n) {
  float* mid = values + n / 2;
  std::nth_element(values, mid, values + n);
  const float hi = *mid;
  if (n % 2 == 1) return hi;
  const float lo = *std::max_element(values, mid);  // nth_element leaves the lower half before mid
  return (lo + hi) * 0.5f;
}

}  // namespace

std::string MedianConfig::Validate() const {
  for (const auto& [name, size] :
       {std::pair{"size_x", size_x}, std::pair{"size_y", size_y}, std::pair{"size_t", size_t}}) {
    if (size < 1) return std::string("median ") + name + " must be >= 1";
    if (size % 2 == 0) return std::string("median ") + name + " must be odd (centred window)";
  }
  if (static_cast<long>(size_x) * size_y * size_t > kMaxWindowSamples)
    return "median window too large (X*Y*T > 65536)";
  if (!(min_valid_fraction >= 0.0 && min_valid_fraction <= 1.0))
    return "median min_valid_fraction must be in [0, 1]";
  return {};
}

std::optional<MedianConfig> ParseMedianConfig(std::string_view text_xyt, MedianConfig base) {
  int sizes[3] = {0, 0, 0};
  const char* p = text_xyt.data();
  const char* end = p + text_xyt.size();
  for (int k = 0; k < 3; ++k) {
    if (k > 0) {
      if (p == end || (*p != 'x' && *p != 'X')) return std::nullopt;
      ++p;
    }
    if (p == end || *p < '0' || *p > '9') return std::nullopt;  // from_chars would accept '-'
    const auto [next, ec] = std::from_chars(p, end, sizes[k]);
    if (ec != std::errc() || sizes[k] <= 0) return std::nullopt;
    p = next;
  }
  if (p != end) return std::nullopt;
  base.size_x = sizes[0];
  base.size_y = sizes[1];
  base.size_t = sizes[2];
  return base;
}

SpatioTemporalMedianFilter::SpatioTemporalMedianFilter(MedianConfig config) : config_(config) {
  assert(config_.Validate().empty());
  config_.size_x = std::max(config_.size_x, 1);
  config_.size_y = std::max(config_.size_y, 1);
  config_.size_t = std::max(config_.size_t, 1);
  ring_.resize(static_cast<std::size_t>(config_.size_t));
  const std::size_t window = static_cast<std::size_t>(config_.size_x) * config_.size_y *
                             static_cast<std::size_t>(config_.size_t);
  scratch_range_.resize(window);
  scratch_intensity_.resize(window);
}

void SpatioTemporalMedianFilter::Reset() {
  newest_slot_ = -1;
  held_ = 0;
}

RangeImage SpatioTemporalMedianFilter::Push(const RangeImage& newest) {
  assert(newest.range_m.size() == static_cast<std::size_t>(newest.width) * newest.height);
  if (held_ > 0 && !SameShape(ring_[newest_slot_], newest)) Reset();
  newest_slot_ = (newest_slot_ + 1) % config_.size_t;
  ring_[newest_slot_] = newest;  // copy-assign: reuses the slot's buffers once warmed up
  held_ = std::min(held_ + 1, config_.size_t);

  const int w = newest.width, h = newest.height;
  const bool with_intensity = newest.HasIntensity();
  RangeImage out(w, h, with_intensity);
  out.t_capture_ns = newest.t_capture_ns;

  // The held frames, in any order: the median does not care which frame a sample came from.
  std::vector<const float*> frame_range(static_cast<std::size_t>(held_));
  std::vector<const float*> frame_intensity(static_cast<std::size_t>(held_));
  for (int k = 0; k < held_; ++k) {
    const RangeImage& frame = ring_[(newest_slot_ - k + config_.size_t) % config_.size_t];
    frame_range[k] = frame.range_m.data();
    frame_intensity[k] = with_intensity ? frame.intensity.data() : nullptr;
  }

  const int half_x = config_.size_x / 2, half_y = config_.size_y / 2;
  float* buf_r = scratch_range_.data();
  float* buf_i = scratch_intensity_.data();
  for (int v = 0; v < h; ++v) {
    const int y0 = std::max(0, v - half_y), y1 = std::min(h - 1, v + half_y);
    for (int u = 0; u < w; ++u) {
      const int idx = v * w + u;
      if (with_intensity) out.intensity[idx] = newest.intensity[idx];
      if (config_.require_valid_centre && !std::isfinite(newest.range_m[idx])) continue;
      const int x0 = std::max(0, u - half_x), x1 = std::min(w - 1, u + half_x);
      const int window = (y1 - y0 + 1) * (x1 - x0 + 1) * held_;
      int n = 0;
      for (int k = 0; k < held_; ++k) {
        const float* r = frame_range[k];
        const float* in = frame_intensity[k];
        for (int y = y0; y <= y1; ++y) {
          for (int x = x0; x <= x1; ++x) {
            const int j = y * w + x;
            if (!std::isfinite(r[j])) continue;
            buf_r[n] = r[j];
            if (in != nullptr) buf_i[n] = in[j];
            ++n;
          }
        }
      }
      if (n == 0 || static_cast<double>(n) < config_.min_valid_fraction * window) continue;
      out.range_m[idx] = MedianInPlace(buf_r, n);
      if (with_intensity) out.intensity[idx] = MedianInPlace(buf_i, n);
    }
  }
  return out;
}

std::vector<RangeImage> MedianFilterStack(std::span<const RangeImage> frames,
                                          const MedianConfig& config) {
  SpatioTemporalMedianFilter filter(config);
  std::vector<RangeImage> out;
  out.reserve(frames.size());
  for (const RangeImage& frame : frames) out.push_back(filter.Push(frame));
  return out;
}

}  // namespace sightline::core
