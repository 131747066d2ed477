#include "core/tracking_loss.hpp"

#include <limits>

namespace sightline::core {

bool LossJudge::Healthy(const IcpResult& result) const {
  if (!result.converged) return false;
  if (!config_.recovery) return true;  // the paper: converged is tracked
  return PairsHealthy(result);
}

bool LossJudge::RanOutWithHealthyPairs(const IcpResult& result) const {
  return !result.converged && PairsHealthy(result);
}

bool LossJudge::PairsHealthy(const IcpResult& result) const {
  // With the ICP's own minimum count a frame without valid pixels stays lost (it was reported
  // tracked at the predicted pose, "recovered").
  const double max_scale = typical_residual_scale_ > 0
                               ? config_.loss_max_residual_jump * typical_residual_scale_
                               : std::numeric_limits<double>::infinity();
  return core::PairsHealthy(result, config_.icp.min_inliers, config_.loss_min_inlier_ratio,
                            max_scale, config_.loss_max_degenerate_directions);
}

double TypicalResidualScaleAfter(double typical_residual_scale, const IcpResult& result) {
  if (result.residual_scale_sigmas <= 0) return typical_residual_scale;
  if (typical_residual_scale <= 0) return result.residual_scale_sigmas;
  constexpr double kGain = 0.1;
  return typical_residual_scale + kGain * (result.residual_scale_sigmas - typical_residual_scale);
}

}  // namespace sightline::core
