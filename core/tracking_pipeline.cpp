#include "core/tracking_pipeline.hpp"

#include <algorithm>
#include <utility>

#include "core/range_meshing.hpp"

namespace sightline::core {

PipelineConfig DefaultPipelineConfig() {
  PipelineConfig config;
  config.tracker = DefaultTrackerConfig();
  return config;
}

PipelineConfig PaperPipelineConfig() {
  PipelineConfig config;
  config.tracker = PaperTrackerConfig();
  return config;
}

TrackingPipeline::TrackingPipeline(const CameraModel& camera, const NoiseModel& noise,
                                   const PipelineConfig& config)
    : camera_(camera), noise_(noise), config_(config), tracker_(camera, noise, config.tracker) {}

TrackingPipeline::Step TrackingPipeline::Track(PreparedFrame prepared) {
  Step step;
  step.frame = tracker_.Track(std::move(prepared));
  // A keyframe holds what the frames since the last one saw (they overlap it by design).
  const bool meshable = step.frame.tracked && (!config_.tracker.keyframes || step.frame.keyframe);
  if (meshable) step.mesh_due = meshable_seen_++ % std::max(1, config_.mesh.every) == 0;
  return step;
}

TriangleMesh TrackingPipeline::Mesh(const RangeImage& filtered,
                                    const Eigen::Isometry3d& T_world_sensor) const {
  return MeshRangeImageInWorld(filtered, camera_, noise_, T_world_sensor, config_.mesh.width_px,
                               config_.tracker.surface);
}

}  // namespace sightline::core
