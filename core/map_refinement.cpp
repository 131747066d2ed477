#include "core/map_refinement.hpp"

#include <cmath>
#include <future>
#include <limits>
#include <string>

#include "core/se3.hpp"

namespace sightline::core {
namespace {

// A frame's re-alignment against a map: the correction T (the new pose is the old one times T)
// and whether it passed the health check.
struct Correction {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  bool healthy = false;
};

Correction AlignToMap(const TsdfVolume& map, const CameraModel& camera, const NoiseModel& noise,
                      const MapRefinementConfig& config, const RefinementFrame& frame) {
  RangeImage rendered;
  rendered.width = camera.width;
  rendered.height = camera.height;
  // The frame fused from this pose says where each ray meets the surface: the render searches
  // only there. Its intensities go with it, so the noise model gives the scene the same sigma.
  rendered.range_m = map.Render(camera, frame.T_world_sensor, frame.image.range_m);
  rendered.intensity = frame.image.intensity;
  SurfaceFrame scene = PrepareSurface(rendered, camera, noise, config.surface);
  scene.planes = TrianglePlanes(scene);
  SurfaceConfig aligned = config.surface;
  aligned.normal_radius_px =
      AlignedNormalRadiusPx(config.aligned_normal_radius_px, config.aligned_normal_max_noise_rad,
                            config.surface, frame.image.range_m, camera);
  const SurfaceFrame model =
      PrepareSurface(frame.image, camera, noise, aligned,
                     ModelSampleStride(camera.width, camera.height, config.icp));
  const IcpResult r = AlignLineOfSight(model, scene, Eigen::Isometry3d::Identity(), config.icp);
  return {r.T_scene_model,
          r.converged && PairsHealthy(r, config.icp.min_inliers, config.min_inlier_ratio,
                                      std::numeric_limits<double>::infinity(),
                                      config.max_degenerate_directions)};
}

// Where a frame aligns to a map of itself alone: not the identity, since the map resamples the
// frame's surface on the voxel grid. Every frame carries that offset into each pass's alignment.
Correction SelfOffset(const CameraModel& camera, const NoiseModel& noise,
                      const MapRefinementConfig& config, const RefinementFrame& frame) {
  TsdfVolume alone(config.tsdf);
  alone.Integrate(frame.image.range_m, camera, frame.T_world_sensor);
  return AlignToMap(alone, camera, noise, config, frame);
}

}  // namespace

MapRefinementConfig MapRefinementConfigFor(const TrackerConfig& tracker, const CameraModel& input,
                                           const NoiseModel& noise) {
  MapRefinementConfig config;
  // The frames are refined at the width they were tracked at: the finest level's settings.
  config.icp = FinestIcpConfig(tracker, input, noise);
  // One level instead of a pyramid, once per pass: twice the tracker's budget (9600 of a
  // 320x240 frame's 76800 pixels with the default, so every 3rd pixel: 8533).
  if (config.icp.max_samples > 0) config.icp.max_samples *= 2;
  config.surface = tracker.surface;
  config.aligned_normal_radius_px = tracker.aligned_normal_radius_px;
  config.aligned_normal_max_noise_rad = tracker.aligned_normal_max_noise_rad;
  config.tsdf = tracker.tsdf;
  config.tsdf.max_blocks *= 4;
  config.min_inlier_ratio = tracker.loss_min_inlier_ratio;
  config.max_degenerate_directions = tracker.loss_max_degenerate_directions;
  return config;
}

MapRefinementResult RefineAgainstMap(
    const CameraModel& camera, const NoiseModel& noise, const MapRefinementConfig& config,
    std::vector<RefinementFrame>* frames,
    const std::function<void(int pass, const MapRefinementPass&)>& on_pass) {
  MapRefinementResult result;
  const size_t pixels = static_cast<size_t>(camera.width) * camera.height;
  int first_used = -1;
  for (size_t i = 0; i < frames->size(); ++i) {
    const RangeImage& image = (*frames)[i].image;
    if (image.width != camera.width || image.height != camera.height ||
        image.range_m.size() != pixels ||
        (image.HasIntensity() && image.intensity.size() != pixels))
      result.error = "frame " + std::to_string(i) + " is " + std::to_string(image.width) + "x" +
                     std::to_string(image.height) + ", the camera " + std::to_string(camera.width) +
                     "x" + std::to_string(camera.height);
    if (!result.error.empty()) return result;
    if (first_used < 0 && (*frames)[i].use) first_used = static_cast<int>(i);
  }
  if (config.passes < 0 || config.threads < 1 || config.threads > 2)
    result.error = "passes must be >= 0 and threads 1 or 2";
  if (!result.error.empty() || first_used < 0) return result;

  // Runs fn(i) for every frame that is moved, on one or two threads (each i on one thread).
  auto for_each_moved = [&](const std::function<void(size_t)>& fn) {
    auto every = [&](size_t begin, size_t step) {
      for (size_t i = begin; i < frames->size(); i += step)
        if ((*frames)[i].use && static_cast<int>(i) != first_used) fn(i);
    };
    if (config.threads == 2) {
      std::future<void> odd = std::async(std::launch::async, every, 1, 2);
      every(0, 2);
      odd.get();
    } else {
      every(0, 1);
    }
  };
  std::vector<Correction> self(frames->size());
  if (config.subtract_self_offset)
    for_each_moved([&](size_t i) { self[i] = SelfOffset(camera, noise, config, (*frames)[i]); });

  for (int pass = 0; pass < config.passes; ++pass) {
    TsdfVolume map(config.tsdf);
    for (const RefinementFrame& frame : *frames)
      if (frame.use) map.Integrate(frame.image.range_m, camera, frame.T_world_sensor);
    std::vector<Correction> corrections(frames->size());
    for_each_moved([&](size_t i) {
      Correction& c = corrections[i];
      c = AlignToMap(map, camera, noise, config, (*frames)[i]);
      if (config.subtract_self_offset) {
        c.T = c.T * self[i].T.inverse();
        c.healthy = c.healthy && self[i].healthy;  // an offset not measured: not moved
      }
      c.healthy = c.healthy && c.T.translation().norm() <= config.max_correction_m &&
                  RotationAngle(c.T.linear()) <= config.max_correction_rad;
    });
    MapRefinementPass report;
    report.map_bytes = map.memory_bytes();
    double sum_m2 = 0, sum_rad2 = 0;
    for (size_t i = 0; i < frames->size(); ++i) {
      RefinementFrame& frame = (*frames)[i];
      if (!frame.use || static_cast<int>(i) == first_used) continue;
      if (!corrections[i].healthy) {
        ++report.refused;
        continue;
      }
      ++report.realigned;
      const double m = corrections[i].T.translation().norm();
      const double rad = RotationAngle(corrections[i].T.linear());
      sum_m2 += m * m;
      sum_rad2 += rad * rad;
      report.max_correction_m = std::max(report.max_correction_m, m);
      frame.T_world_sensor = Orthonormalized(frame.T_world_sensor * corrections[i].T);
    }
    if (report.realigned > 0) {
      report.rms_correction_m = std::sqrt(sum_m2 / report.realigned);
      report.rms_correction_rad = std::sqrt(sum_rad2 / report.realigned);
    }
    result.passes.push_back(report);
    if (on_pass) on_pass(pass, report);
    if (report.realigned == 0 || report.rms_correction_m < config.min_rms_correction_m) break;
  }
  return result;
}

}  // namespace sightline::core
