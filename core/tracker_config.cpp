#include "core/tracker_config.hpp"

#include <algorithm>
#include <cmath>

#include "core/aligned_normal_baseline.hpp"

namespace sightline::core {

namespace {

// Below ~32 px a level holds too little structure: its ICP locks into wrong minima that the
// finer levels then do not leave (measured: 5-7 cm errors on forward steps at 16x16).
constexpr int kMinLevelWidthPx = 32;

bool TooSmall(const CameraModel& camera) {
  return camera.width < kMinLevelWidthPx || camera.height < kMinLevelWidthPx * 3 / 4;
}

// The finest tracked camera for a sensor of `input` size, and how many halvings led to it.
CameraModel FinestCamera(const TrackerConfig& config, const CameraModel& input, int* halvings) {
  CameraModel finest = input;
  int count = 0;
  while (config.max_width_px > 0 && finest.width > config.max_width_px) {
    const CameraModel coarser = finest.Halved();
    if (TooSmall(coarser)) break;
    finest = coarser;
    ++count;
  }
  *halvings = count;
  return finest;
}

}  // namespace

TrackerConfig DefaultTrackerConfig() {
  TrackerConfig config;
  config.pyramid_levels = 3;
  config.constant_velocity = true;
  config.keyframes = true;
  config.recovery = true;
  config.icp.weighting = Weighting::kInverseVariance;
  config.icp.kernel = RobustKernel::kHuber;
  config.icp.kernel_scale_sigmas = 3.0;
  config.icp.freeze_degenerate = true;
  config.icp.max_samples = 19200;  // sensor pixels: 160x120 in full, 4800 of a 640x480 frame
  config.max_width_px = 320;
  config.coarse_budget_scales = true;
  config.model = true;
  config.wide_starts = true;
  config.continue_unconverged = true;
  config.aligned_normal_radius_px = kAlignedNormalsFromNoise;
  config.incidence_sigma_from_noise = true;
  return config;
}

std::vector<CameraModel> TrackedCameras(const TrackerConfig& config, const CameraModel& input) {
  int halvings = 0;
  std::vector<CameraModel> cameras = {FinestCamera(config, input, &halvings)};
  for (int level = 1; level < std::max(config.pyramid_levels, 1); ++level) {
    const CameraModel coarser = cameras.back().Halved();
    if (TooSmall(coarser)) break;
    cameras.push_back(coarser);
  }
  return cameras;
}

int AlignedNormalRadiusPx(int setting, double max_noise_rad, const SurfaceConfig& surface,
                          const std::vector<float>& range_m, const CameraModel& camera) {
  const int widest = NormalRadiusPx(surface, camera.width);
  if (setting == 0) return widest;
  if (setting > 0) return setting;
  return NarrowestNormalRadiusPx(PixelNoisePerPitch(range_m, camera), max_noise_rad, widest);
}

int TrackedHalvings(const TrackerConfig& config, const CameraModel& input) {
  int halvings = 0;
  FinestCamera(config, input, &halvings);
  return halvings;
}

IcpConfig FinestIcpConfig(const TrackerConfig& config, const CameraModel& input,
                          const NoiseModel& noise) {
  IcpConfig icp = config.icp;
  if (icp.max_samples > 0)
    icp.max_samples = std::max(1, icp.max_samples >> (2 * TrackedHalvings(config, input)));
  if (config.incidence_sigma_from_noise && noise.kind == NoiseKind::kDepth)
    icp.min_incidence_cos = std::cos(config.surface.continuity.max_incidence_deg * M_PI / 180.0);
  return icp;
}

}  // namespace sightline::core
