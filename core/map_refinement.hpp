#pragma once
// Refinement against the map of all frames, after tracking. Sequential tracking aligns each
// frame to a map of the frames before it only, so its error grows with the path and depends on
// the order the frames came in (7-Scenes played backwards scores worse than forwards, and the
// two estimates differ by more than either's error against the reference). Here every pass fuses
// every tracked frame at its current pose into a fresh TSDF map, then re-aligns each frame to that
// map rendered at its pose (line-of-sight ICP from the current pose, one level). The map averages
// all frames, early and late alike, so a frame moves towards where the rest of the run puts its
// surfaces; a pose that disagrees with the consensus is pulled back, one that agrees stays.
//
// The map resamples every surface on its voxel grid, so even a frame aligned to a map of itself
// alone comes out off the identity (0.3-0.8 mm on 7-Scenes, up to 2.7 mm on a 64x64 corridor
// frame); each frame's such offset is measured once, before the passes, and taken out of every
// pass's correction (subtract_self_offset; 7-Scenes after 6 passes: 2.11 -> 2.08 cm, backwards
// 2.44 -> 2.38). It does not remove all of the drift the passes add: poses started at the truth
// of a noisy 64x64 corridor still move ~1.8 mm sideways a pass (noise-free: 0.1-0.4 mm), so
// there more passes make the estimate worse, not better (docs/registration.md).
//
// Each pass's re-alignments are independent given the map (any thread count gives the same
// result); the first frame used is not moved, so the world stays its sensor frame, as in
// tracking. A re-alignment is applied only when it passes the tracker's health check and moves
// the frame less than max_correction_*: the map was fused at the current poses, so a right
// correction is small, and a large one is a wrong minimum.
#include <functional>
#include <string>
#include <vector>

#include "core/line_of_sight_icp.hpp"
#include "core/noise_model.hpp"
#include "core/range_image.hpp"
#include "core/surface_frame.hpp"
#include "core/tracker.hpp"
#include "core/tsdf_volume.hpp"

namespace sightline::core {

struct MapRefinementConfig {
  int passes = 3;
  IcpConfig icp;  // each re-alignment's (one level, from the current pose)
  SurfaceConfig surface;
  int aligned_normal_radius_px = 0;  // the re-aligned frame's normals (TrackerConfig's fields)
  double aligned_normal_max_noise_rad = 0.1;
  TsdfConfig tsdf;  // a fresh map per pass, of every frame: max_blocks bounds its memory
  // Health check by geometry, as TrackerConfig's loss_* fields (the residual is not judged: a
  // pass has no sequence of residuals to judge it against).
  double min_inlier_ratio = 0.3;
  int max_degenerate_directions = 3;
  double max_correction_m = 0.05;
  double max_correction_rad = 0.05;
  // Take out each frame's offset against a map of itself alone (measured once, at the start
  // pose): what the resampling on the voxel grid alone moves it by.
  bool subtract_self_offset = true;
  // Passes stop early once a pass's RMS correction falls below this (further passes only jitter).
  double min_rms_correction_m = 1e-4;
  int threads = 1;  // 2: the re-alignments of each pass split between two threads (same result)
};

// The refinement matching a tracker's configuration for a sensor of `input` size: its
// finest-level ICP (FinestIcpConfig) with twice the sample budget (one level per frame instead
// of a pyramid), its surfaces, map and health check, and a map 4x as large (it holds the whole
// run, not the surroundings of the sensor).
MapRefinementConfig MapRefinementConfigFor(const TrackerConfig& tracker, const CameraModel& input,
                                           const NoiseModel& noise);

// One frame to refine: its range image at the width the map is fused at (see camera below) and
// its pose. Frames with `use` false (e.g. not tracked: their pose is only a prediction) are
// neither fused nor moved.
struct RefinementFrame {
  RangeImage image;
  Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();
  bool use = true;
};

struct MapRefinementPass {
  int realigned = 0;  // frames moved
  int refused = 0;    // re-alignments not applied: unhealthy, or a correction beyond the limits
  double rms_correction_m = 0;  // over the moved frames
  double max_correction_m = 0;
  double rms_correction_rad = 0;
  size_t map_bytes = 0;  // the pass's map
};

struct MapRefinementResult {
  std::vector<MapRefinementPass> passes;  // as run (fewer than configured after an early stop)
  std::string error;                      // bad input; nothing was moved
  bool ok() const { return error.empty(); }
};

// Refines the poses of `frames` in place, every image `camera`-sized. `on_pass` (optional) hears
// of each pass as it ends (for progress output).
MapRefinementResult RefineAgainstMap(
    const CameraModel& camera, const NoiseModel& noise, const MapRefinementConfig& config,
    std::vector<RefinementFrame>* frames,
    const std::function<void(int pass, const MapRefinementPass&)>& on_pass = {});

}  // namespace sightline::core
