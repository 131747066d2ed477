#pragma once
// Trajectory error against ground truth, reproducing ../shared/tools/evaluate_traj.py (the
// project's reference numbers): greedy timestamp association, ATE after a rigid (no scale)
// Horn/Umeyama alignment, and RPE over a fixed time delta on the associated poses.
#include <string>
#include <utility>
#include <vector>

#include "core/trajectory.hpp"

namespace sightline::core {

// One associated pair: indices into the ground-truth and estimated trajectories.
struct AssociatedPair {
  int gt_index = 0;
  int est_index = 0;
};

// Greedy nearest-timestamp association, as the tool does it: for each estimate in order, the
// nearer of the two ground-truth neighbours of its stamp (lower_bound, and the one before;
// ties go to the earlier) that is unused and within max_diff_s. Each gt stamp is used at most
// once. Precondition: both trajectories sorted by t_s (ReadTum's output is). Pairs in est order.
std::vector<AssociatedPair> Associate(const Trajectory& gt, const Trajectory& est,
                                      double max_diff_s = 0.02);

// Rigid transform T_to_from (rotation and translation, no scale) minimising
// sum |T_to_from * from_i - to_i|^2 over corresponding columns: SVD of the cross-covariance with
// the reflection fix (det = -1 -> flip the last singular direction). Points in metres.
// Precondition: same column count >= 1; degenerate (collinear) sets give some minimiser.
Eigen::Isometry3d AlignRigid(const Eigen::Matrix3Xd& points_from,
                             const Eigen::Matrix3Xd& points_to);

struct TrajectoryErrors {
  int pairs = 0;                          // associated poses
  int estimated = 0;                      // poses in the estimate
  double ate_rmse_m = 0;                  // RMSE of aligned positions
  double rpe_trans_rmse_m_per_delta = 0;  // NaN when no pair is delta_s apart
  double rpe_rot_rmse_deg_per_delta = 0;  // NaN when no pair is delta_s apart
  double gt_path_length_m = 0;            // summed steps of the associated gt positions
};

struct EvaluationOptions {
  double max_diff_s = 0.02;  // association window, seconds (>= 0)
  double delta_s = 1.0;      // RPE time delta, seconds (> 0)
};

// Either the errors or, when `error` is non-empty, why they could not be computed.
struct TrajectoryEvaluation {
  TrajectoryErrors errors;
  std::string error;  // e.g. "only 2 associated poses (need 3)"
  bool ok() const { return error.empty(); }
};

// ATE/RPE of `est` against `gt`, both T_world_sensor over time in seconds, each in its own world
// frame (the alignment absorbs the difference). RPE for each associated pose a: b is the first
// with stamp >= stamp_a + delta_s (stop when none); translation error |t(inv(dgt) * dest)|
// scaled by delta_s / (stamp_b - stamp_a); rotation by the clipped arccos of the trace, degrees.
// Errors (never a crash): unsorted input, bad options, fewer than 3 associated poses.
TrajectoryEvaluation EvaluateTrajectory(const Trajectory& gt, const Trajectory& est,
                                        const EvaluationOptions& options = {});

}  // namespace sightline::core
