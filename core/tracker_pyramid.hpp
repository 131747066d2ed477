#pragma once
// Pyramid preparation for the tracker (core/tracker.hpp): a frame's images at the tracked levels
// with their surfaces, finest first, and the completion a pyramid needs before frames are aligned
// to it (a scene).
#include <memory>
#include <vector>

#include "core/range_image.hpp"
#include "core/surface_frame.hpp"
#include "core/tracker_config.hpp"

namespace sightline::core {

using Pyramid = std::vector<SurfaceFrame>;
// Shared, not copied, when a frame becomes the reference or a recent keyframe (a 640x480 level is
// ~10 MB); modified only once, by MakeScene, before its first use as a scene.
using PyramidPtr = std::shared_ptr<Pyramid>;

class PyramidBuilder {
 public:
  PyramidBuilder(const CameraModel& input, const NoiseModel& noise, const TrackerConfig& config);

  // One per level in use, finest first (TrackedCameras).
  const std::vector<CameraModel>& cameras() const { return cameras_; }

  // `finest_intensity`, when not null, receives the finest level's intensities. A frame's pyramid
  // gets normals only where its registrations sample it (with keyframes most frames never become
  // a scene; a normal per pixel was a fifth of a 640x480 frame's cost); MakeScene completes them.
  // `as_scene`: every normal at once, along the surface's baseline.
  Pyramid Build(const RangeImage& frame, std::vector<float>* finest_intensity = nullptr,
                bool as_scene = false) const;
  // A rendered reference's pyramid, ready as a scene.
  PyramidPtr BuildScene(const RangeImage& rendered) const;
  // The frame at the finest level tracked: `frame` itself, or halved into `scratch`.
  const RangeImage& FinestImage(const RangeImage& frame, RangeImage* scratch) const;
  // Adds what a scene needs to every level, once: the normals Build skipped and the triangle
  // planes (SurfaceFrame::planes).
  void MakeScene(Pyramid& pyramid) const;

 private:
  NoiseModel noise_;
  TrackerConfig config_;
  IcpConfig finest_icp_;  // FinestIcpConfig: the sample strides Build's normals follow
  std::vector<CameraModel> cameras_;
};

}  // namespace sightline::core
