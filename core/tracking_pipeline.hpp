#pragma once
// One frame's steps from sensor to map, the same in `sightline track` and the server's session
// worker: correct -> filter (core/frame_filter.hpp; on the robot the agent runs these before
// streaming) -> track (core/tracker.hpp) -> mesh policy. One configuration holds every step's
// parameters, and DefaultPipelineConfig() is the default of both.
#include <optional>

#include "core/frame_filter.hpp"
#include "core/tracker.hpp"
#include "core/triangle_mesh.hpp"

namespace sightline::core {

// Which tracked frames are meshed into the keyframe map, and how finely.
struct MeshPolicy {
  int every = 1;       // every n-th keyframe (every n-th tracked frame when keyframes are off)
  int width_px = 160;  // each frame halved until at most this wide (0 = full resolution)
};

struct PipelineConfig {
  FrameFilterConfig filter;
  TrackerConfig tracker;
  MeshPolicy mesh;
};

// The measured default (DefaultTrackerConfig) and the paper's tracker (PaperTrackerConfig), each
// with the filter's and the mesh policy's defaults.
PipelineConfig DefaultPipelineConfig();
PipelineConfig PaperPipelineConfig();

// Tracks filtered frames and says which to mesh. The filter is a separate stage (FrameFilter),
// since it runs where the frames come from: the agent, or `sightline track`'s reading thread.
class TrackingPipeline {
 public:
  TrackingPipeline(const CameraModel& camera, const NoiseModel& noise,
                   const PipelineConfig& config);

  struct Step {
    TrackedFrame frame;
    bool mesh_due = false;  // the mesh policy asks for this frame's mesh (Mesh())
  };
  // Registers the next filtered frame (prepared by tracker().Prepare, possibly on another
  // thread).
  Step Track(PreparedFrame prepared);
  Step Track(const RangeImage& filtered) { return Track(tracker_.Prepare(filtered)); }
  // The mesh policy's mesh of a filtered frame, placed at T_world_sensor.
  TriangleMesh Mesh(const RangeImage& filtered, const Eigen::Isometry3d& T_world_sensor) const;

  Tracker& tracker() { return tracker_; }
  const Tracker& tracker() const { return tracker_; }
  const PipelineConfig& config() const { return config_; }

 private:
  CameraModel camera_;
  NoiseModel noise_;
  PipelineConfig config_;
  Tracker tracker_;
  int meshable_seen_ = 0;  // frames the policy could have meshed so far
};

}  // namespace sightline::core
