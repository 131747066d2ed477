#pragma once
// How wide a tangent baseline the normals of a frame being aligned need, judged from the frame's
// own pixel-to-pixel range noise.
//
// Each sample's error is measured along the new frame's normal (paper eq. 1). A wide baseline
// smooths that normal over curvature and small structures, which tilts the errors; a narrow one
// is noisier. How noisy depends on the sensor: a time-of-flight pixel's noise is its own (the
// DP200's: about a quarter of the pixel pitch at 64x64), while a structured-light Kinect's depth
// is matched over windows and quantised, so neighbours differ far less than its sigma.
#include <vector>

#include "core/camera_model.hpp"

namespace sightline::core {

// The median, over pixels whose row neighbours are valid, of the range noise that independent
// per-pixel errors would need to give the row's second differences r(u-1) - 2 r(u) + r(u+1)
// (their spread is sqrt(6) sigma), divided by the pixel pitch (range / focal length). Every
// `row_stride`-th row is read. 0 when too few pixels are valid.
double PixelNoisePerPitch(const std::vector<float>& range_m, const CameraModel& camera,
                          int row_stride = 4);

// The narrowest radius (1..widest_px) whose normals' angular noise, about 0.71 * noise_per_pitch
// / radius for tangents taken +-radius pixels apart, stays within max_noise_rad.
int NarrowestNormalRadiusPx(double noise_per_pitch, double max_noise_rad, int widest_px);

}  // namespace sightline::core
