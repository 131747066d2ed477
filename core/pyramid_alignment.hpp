#pragma once
// Coarse-to-fine alignment (core/tracker.hpp): line-of-sight ICP from the coarsest pyramid level
// to the finest, each level starting where the coarser one ended.
#include <cstddef>

#include "core/line_of_sight_icp.hpp"
#include "core/tracker_config.hpp"
#include "core/tracker_pyramid.hpp"

namespace sightline::core {

// The ICP settings of pyramid level `level` (0 = finest, `finest` = FinestIcpConfig) for frames
// aligned to a scene; coarser levels pair within coarse_distance_scale times the distance.
IcpConfig LevelIcpConfig(const TrackerConfig& config, const IcpConfig& finest, size_t level,
                         double coarse_distance_scale = 1.0);

// Aligns `model` (a new frame's pyramid) to `scene` from T_scene_model_init. Iterations are summed
// over the levels. With the degeneracy freeze, directions a coarse level leaves free keep the
// start's value, and a frozen finest result is solved free once more where that clearly lowers
// the residual.
IcpResult AlignPyramid(const TrackerConfig& config, const IcpConfig& finest, const Pyramid& model,
                       const Pyramid& scene, const Eigen::Isometry3d& T_scene_model_init,
                       double coarse_distance_scale = 1.0);

}  // namespace sightline::core
