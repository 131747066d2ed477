#pragma once
// Loss judgement (core/tracker.hpp): whether an alignment is a registration. With
// TrackerConfig::recovery off (the paper) any converged alignment is; on, its pairs must also be
// healthy by geometry and its residual in proportion to the sequence's own.
#include "core/line_of_sight_icp.hpp"
#include "core/tracker_config.hpp"

namespace sightline::core {

class LossJudge {
 public:
  // `typical_residual_scale`: TrackerMotionState's (0: none yet, and no residual is judged).
  LossJudge(const TrackerConfig& config, double typical_residual_scale)
      : config_(config), typical_residual_scale_(typical_residual_scale) {}

  bool Healthy(const IcpResult& result) const;
  // Healthy's tests of the pairs (inlier ratio, residual, degeneracy) without convergence.
  bool PairsHealthy(const IcpResult& result) const;
  // Out of iterations while its pairs pass those tests: usually still sliding, not wrong.
  bool RanOutWithHealthyPairs(const IcpResult& result) const;

 private:
  const TrackerConfig& config_;
  double typical_residual_scale_;
};

// The typical residual scale after a frame tracked with `result`: a running mean over the last
// ~10 tracked frames, which follows a scene's or a motion's residual level while one wrong
// minimum stands out against it.
double TypicalResidualScaleAfter(double typical_residual_scale, const IcpResult& result);

}  // namespace sightline::core
