#include "core/pyramid_alignment.hpp"

#include <algorithm>

#include "core/se3.hpp"

namespace sightline::core {

IcpConfig LevelIcpConfig(const TrackerConfig& config, const IcpConfig& finest, size_t level,
                         double coarse_distance_scale) {
  if (level == 0) return finest;
  IcpConfig coarse = finest;
  coarse.max_iterations = config.coarse_max_iterations;
  coarse.max_distance_m *= coarse_distance_scale;
  coarse.model_stride = 1;  // coarse levels are small; max_samples still caps their cost
  // A coarse level only has to bring the pose into the finer level's basin: a quarter of the
  // budget per level down (as its pixel count) is enough, and three full budgets cost as much.
  if (config.coarse_budget_scales && coarse.max_samples > 0)
    coarse.max_samples = std::max(500, coarse.max_samples >> (2 * level));
  // Fewer pixels at a coarse level: scale the minimum so the level still counts.
  coarse.min_inliers = std::max(6, config.icp.min_inliers >> (2 * level));
  return coarse;
}

IcpResult AlignPyramid(const TrackerConfig& config, const IcpConfig& finest, const Pyramid& model,
                       const Pyramid& scene, const Eigen::Isometry3d& T_scene_model_init,
                       double coarse_distance_scale) {
  Eigen::Isometry3d T = T_scene_model_init;
  int coarse_iterations = 0;
  for (size_t level = model.size() - 1; level >= 1; --level) {
    const IcpResult r =
        AlignLineOfSight(model[level], scene[level], T,
                         LevelIcpConfig(config, finest, level, coarse_distance_scale));
    coarse_iterations += r.iterations;
    if (!r.converged) continue;  // a coarse level that did not converge proves nothing
    if (config.icp.freeze_degenerate && r.degeneracy.degenerate) {
      // What the coarse level's pairs do not constrain stays at the prior: a coarse image of a
      // few hundred pairs often leaves directions free, and sliding along one put the finer
      // level into a wrong minimum (the agent's simulated robot run, frame 29: 8 cm sideways).
      const Vector6d step = LogSE3(r.T_scene_model * T.inverse());
      T = Orthonormalized(ExpSE3(ProjectConstrained(step, r.degeneracy)) * T);
    } else {
      T = r.T_scene_model;
    }
  }
  IcpResult fine = AlignLineOfSight(model[0], scene[0], T, finest);
  fine.iterations += coarse_iterations;
  if (finest.freeze_degenerate && fine.degeneracy.degenerate && fine.converged) {
    // The freeze judges from block-averaged geometry, which a 320x240 depth frame's fine
    // structure can still constrain: solved free from the frozen pose, the residual then falls
    // clearly, where along a truly free direction it falls by ~k/N (k directions, N pairs) and
    // by the pairs that sliding gains or loses at the image border (a 64x64 wall: 1-2 %).
    // Measured in docs/benchmarks.md (2026-12-25).
    constexpr double kMaxResidualRatioToUnfreeze = 0.98;
    IcpConfig free = finest;
    free.freeze_degenerate = false;
    IcpResult unfrozen = AlignLineOfSight(model[0], scene[0], fine.T_scene_model, free);
    unfrozen.iterations += fine.iterations;
    if (unfrozen.converged && unfrozen.inliers >= fine.inliers &&
        unfrozen.rms_residual_m <= kMaxResidualRatioToUnfreeze * fine.rms_residual_m)
      return unfrozen;
    fine.iterations = unfrozen.iterations;
  }
  return fine;
}

}  // namespace sightline::core
