#pragma once
// A range image: one contiguous row-major buffer of range (metres, in the camera's range kind)
// and an optional one of received intensity. Invalid pixels are NaN in `range_m`.
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "core/camera_model.hpp"

namespace sightline::core {

inline constexpr float kInvalidRange = std::numeric_limits<float>::quiet_NaN();

struct RangeImage {
  int width = 0;
  int height = 0;
  std::vector<float> range_m;    // width*height; NaN = invalid (no return, saturated, filtered)
  std::vector<float> intensity;  // width*height, sensor units; empty when the sensor has none
  int64_t t_capture_ns = 0;      // capture time

  RangeImage() = default;
  RangeImage(int w, int h, bool with_intensity = false)
      : width(w), height(h), range_m(static_cast<size_t>(w) * h, kInvalidRange) {
    if (with_intensity) intensity.assign(static_cast<size_t>(w) * h, 0.0f);
  }

  bool HasIntensity() const { return !intensity.empty(); }
  int Index(int u, int v) const { return v * width + u; }
  float Range(int u, int v) const { return range_m[Index(u, v)]; }
  bool IsValid(int u, int v) const { return std::isfinite(range_m[Index(u, v)]); }
  int ValidCount() const;
};

// Sensor-frame 3-D point per pixel (NaN where the range is invalid): the image's vertex map.
struct VertexMap {
  int width = 0;
  int height = 0;
  std::vector<Eigen::Vector3f> points;  // row-major, NaN components where invalid
  const Eigen::Vector3f& At(int u, int v) const { return points[v * width + u]; }
};

VertexMap ComputeVertexMap(const RangeImage& image, const CameraModel& camera);

// Half-resolution image for a coarse-to-fine pyramid: each output pixel is the
// average of the valid pixels of its 2x2 block whose range agrees with the block's nearest within
// `max_jump_m` (so depth edges are not blurred into phantom surfaces).
RangeImage Downsample2x(const RangeImage& image, float max_jump_m);

}  // namespace sightline::core
