#include "core/reference_map.hpp"

#include <utility>

namespace sightline::core {

ReferenceMap::ReferenceMap(const TsdfConfig& config, const CameraModel& camera, size_t kept_renders)
    : config_(config),
      camera_(camera),
      kept_renders_(kept_renders),
      volume_(std::make_unique<TsdfVolume>(config)) {}

ReferenceMap::~ReferenceMap() {
  if (fusion_.valid()) fusion_.wait();  // not get(): a destructor must not throw
}

void ReferenceMap::WaitForFusion() {
  if (fusion_.valid()) fusion_.get();
}

void ReferenceMap::Reset() {
  WaitForFusion();
  volume_ = std::make_unique<TsdfVolume>(config_);
  renders_.clear();
}

void ReferenceMap::Fuse(std::shared_ptr<const std::vector<SurfaceFrame>> frame,
                        const Eigen::Isometry3d& T_world_sensor) {
  WaitForFusion();  // fusions run in frame order
  auto fuse = [this, frame = std::move(frame), T_world_sensor] {
    volume_->Integrate(frame->front().range_m, camera_, T_world_sensor);
  };
  if (background_)
    fusion_ = std::async(std::launch::async, std::move(fuse));
  else
    fuse();
}

void ReferenceMap::Integrate(const std::vector<float>& range_m,
                             const Eigen::Isometry3d& T_world_sensor) {
  WaitForFusion();
  volume_->Integrate(range_m, camera_, T_world_sensor);
}

RangeImage ReferenceMap::Render(const SurfaceFrame& frame, const std::vector<float>& intensity,
                                const Eigen::Isometry3d& T_world_sensor, int index) {
  WaitForFusion();
  RangeImage rendered;
  rendered.width = frame.width();
  rendered.height = frame.height();
  rendered.range_m =
      volume_->Render(frame.camera, T_world_sensor, frame.range_m, background_ ? 2 : 1);
  rendered.intensity = intensity;
  if (index >= 0) Remember({index, T_world_sensor, rendered});
  return rendered;
}

void ReferenceMap::Remember(TrackerMapSnapshot::Keyframe keyframe) {
  renders_.push_back(std::move(keyframe));
  while (renders_.size() > kept_renders_) renders_.pop_front();
}

TrackerMapSnapshot ReferenceMap::Snapshot(int frames) {
  WaitForFusion();
  TrackerMapSnapshot snapshot;
  snapshot.frames = frames;
  snapshot.map = volume_->State();
  snapshot.keyframes.assign(renders_.begin(), renders_.end());
  return snapshot;
}

bool ReferenceMap::SetState(const TsdfState& state) {
  WaitForFusion();
  return volume_->SetState(state);
}

const TsdfVolume& ReferenceMap::Volume() {
  WaitForFusion();
  return *volume_;
}

}  // namespace sightline::core
