#include "core/tracker_pyramid.hpp"

#include "core/pyramid_alignment.hpp"

namespace sightline::core {

PyramidBuilder::PyramidBuilder(const CameraModel& input, const NoiseModel& noise,
                               const TrackerConfig& config)
    : noise_(noise),
      config_(config),
      finest_icp_(FinestIcpConfig(config, input, noise)),
      cameras_(TrackedCameras(config, input)) {}

Pyramid PyramidBuilder::Build(const RangeImage& frame, std::vector<float>* finest_intensity,
                              bool as_scene) const {
  // Without keyframes every frame becomes the next one's scene.
  auto normal_stride = [&](size_t level) {
    return as_scene || !config_.keyframes
               ? 1
               : ModelSampleStride(cameras_[level].width, cameras_[level].height,
                                   LevelIcpConfig(config_, finest_icp_, level));
  };
  Pyramid pyramid;
  pyramid.reserve(cameras_.size());
  const float max_jump_m = static_cast<float>(config_.surface.continuity.noise_margin_m);
  RangeImage image;
  const RangeImage* finest = &FinestImage(frame, &image);
  // A frame to be aligned takes its finest normals from the aligned baseline; should it become a
  // scene after all, MakeScene estimates them again with the surface's.
  SurfaceConfig finest_surface = config_.surface;
  if (!as_scene)
    finest_surface.normal_radius_px = AlignedNormalRadiusPx(
        config_.aligned_normal_radius_px, config_.aligned_normal_max_noise_rad, config_.surface,
        finest->range_m, cameras_[0]);
  pyramid.push_back(PrepareSurface(*finest, cameras_[0], noise_, finest_surface, normal_stride(0)));
  if (finest_intensity) *finest_intensity = finest->intensity;
  for (size_t level = 1; level < cameras_.size(); ++level) {
    image = Downsample2x(level == 1 ? *finest : image, max_jump_m);
    pyramid.push_back(
        PrepareSurface(image, cameras_[level], noise_, config_.surface, normal_stride(level)));
  }
  return pyramid;
}

PyramidPtr PyramidBuilder::BuildScene(const RangeImage& rendered) const {
  PyramidPtr scene = std::make_shared<Pyramid>(Build(rendered, nullptr, /*as_scene=*/true));
  MakeScene(*scene);
  return scene;
}

const RangeImage& PyramidBuilder::FinestImage(const RangeImage& frame, RangeImage* scratch) const {
  // max_width_px: halve before the finest level (without copying the full-size frame first).
  const float max_jump_m = static_cast<float>(config_.surface.continuity.noise_margin_m);
  const RangeImage* finest = &frame;
  while (finest->width > cameras_[0].width) {
    *scratch = Downsample2x(*finest, max_jump_m);
    finest = scratch;
  }
  return *finest;
}

void PyramidBuilder::MakeScene(Pyramid& pyramid) const {
  for (SurfaceFrame& level : pyramid) {
    CompleteNormals(level, config_.surface);
    if (level.planes.empty()) level.planes = TrianglePlanes(level);
  }
}

}  // namespace sightline::core
