#include "core/trajectory_metrics.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace sightline::core {
namespace {

bool IsSorted(const Trajectory& trajectory) {
  return std::is_sorted(trajectory.begin(), trajectory.end(),
                        [](const StampedPose& a, const StampedPose& b) { return a.t_s < b.t_s; });
}

double Rms(const std::vector<double>& values) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  double sum_sq = 0;
  for (double v : values) sum_sq += v * v;
  return std::sqrt(sum_sq / static_cast<double>(values.size()));
}

}  // namespace

std::vector<AssociatedPair> Associate(const Trajectory& gt, const Trajectory& est,
                                      double max_diff_s) {
  std::vector<AssociatedPair> pairs;
  std::vector<bool> used(gt.size(), false);
  const auto stamp_less = [](const StampedPose& p, double t) { return p.t_s < t; };
  for (size_t i = 0; i < est.size(); ++i) {
    const double t = est[i].t_s;
    // numpy.searchsorted(side='left') == lower_bound.
    const long k = std::lower_bound(gt.begin(), gt.end(), t, stamp_less) - gt.begin();
    long best = -1;
    double best_diff = 0;
    for (long c : {k - 1, k}) {
      if (c < 0 || c >= static_cast<long>(gt.size()) || used[c]) continue;
      const double d = std::abs(gt[c].t_s - t);
      if (d <= max_diff_s && (best < 0 || d < best_diff)) {
        best = c;
        best_diff = d;
      }
    }
    if (best >= 0) {
      used[best] = true;
      pairs.push_back({static_cast<int>(best), static_cast<int>(i)});
    }
  }
  return pairs;
}

Eigen::Isometry3d AlignRigid(const Eigen::Matrix3Xd& points_from,
                             const Eigen::Matrix3Xd& points_to) {
  const Eigen::Vector3d mu_from = points_from.rowwise().mean();
  const Eigen::Vector3d mu_to = points_to.rowwise().mean();
  const Eigen::Matrix3d W =
      (points_to.colwise() - mu_to) * (points_from.colwise() - mu_from).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(W, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d& U = svd.matrixU();
  const Eigen::Matrix3d& V = svd.matrixV();
  Eigen::Vector3d s(1, 1, 1);
  // Without this the optimum can be a reflection, which is no pose.
  if ((U * V.transpose()).determinant() < 0) s.z() = -1;
  Eigen::Isometry3d T_to_from = Eigen::Isometry3d::Identity();
  T_to_from.linear() = U * s.asDiagonal() * V.transpose();
  T_to_from.translation() = mu_to - T_to_from.linear() * mu_from;
  return T_to_from;
}

TrajectoryEvaluation EvaluateTrajectory(const Trajectory& gt, const Trajectory& est,
                                        const EvaluationOptions& options) {
  TrajectoryEvaluation result;
  if (!(options.max_diff_s >= 0)) {
    result.error = "max_diff_s must be >= 0";
    return result;
  }
  if (!(options.delta_s > 0)) {
    result.error = "delta_s must be > 0";
    return result;
  }
  if (!IsSorted(gt) || !IsSorted(est)) {
    result.error = "trajectories must be sorted by time";
    return result;
  }
  const std::vector<AssociatedPair> pairs = Associate(gt, est, options.max_diff_s);
  const int n = static_cast<int>(pairs.size());
  if (n < 3) {
    result.error = "only " + std::to_string(n) + " associated poses (need 3)";
    return result;
  }
  TrajectoryErrors& errors = result.errors;
  errors.pairs = n;
  errors.estimated = static_cast<int>(est.size());

  Eigen::Matrix3Xd p_gt(3, n), p_est(3, n);
  for (int i = 0; i < n; ++i) {
    p_gt.col(i) = gt[pairs[i].gt_index].T_world_sensor.translation();
    p_est.col(i) = est[pairs[i].est_index].T_world_sensor.translation();
  }
  const Eigen::Isometry3d T_gtworld_estworld = AlignRigid(p_est, p_gt);
  const Eigen::Matrix3Xd residual_m = (T_gtworld_estworld * p_est) - p_gt;
  errors.ate_rmse_m = std::sqrt(residual_m.colwise().squaredNorm().mean());

  std::vector<double> rpe_trans_m, rpe_rot_deg;
  std::vector<double> stamps_s(n);
  for (int i = 0; i < n; ++i) stamps_s[i] = est[pairs[i].est_index].t_s;
  for (int a = 0; a < n; ++a) {
    // numpy.searchsorted(side='left'): the first pair with stamp >= stamp_a + delta.
    const int b = static_cast<int>(
        std::lower_bound(stamps_s.begin(), stamps_s.end(), stamps_s[a] + options.delta_s) -
        stamps_s.begin());
    if (b >= n) break;
    const Eigen::Isometry3d& T_w_gta = gt[pairs[a].gt_index].T_world_sensor;
    const Eigen::Isometry3d& T_w_gtb = gt[pairs[b].gt_index].T_world_sensor;
    const Eigen::Isometry3d& T_w_esta = est[pairs[a].est_index].T_world_sensor;
    const Eigen::Isometry3d& T_w_estb = est[pairs[b].est_index].T_world_sensor;
    const Eigen::Isometry3d T_gta_gtb = T_w_gta.inverse() * T_w_gtb;
    const Eigen::Isometry3d T_esta_estb = T_w_esta.inverse() * T_w_estb;
    // Relative-motion error: identity when the estimate moved exactly as the ground truth.
    const Eigen::Isometry3d T_error = T_gta_gtb.inverse() * T_esta_estb;
    // Normalised to a per-delta rate, exactly as the tool: / (stamp_b - stamp_a) * delta.
    rpe_trans_m.push_back(T_error.translation().norm() / (stamps_s[b] - stamps_s[a]) *
                          options.delta_s);
    const double cos_angle = std::clamp((T_error.linear().trace() - 1) / 2, -1.0, 1.0);
    rpe_rot_deg.push_back(std::acos(cos_angle) * 180.0 / std::numbers::pi);
  }
  errors.rpe_trans_rmse_m_per_delta = Rms(rpe_trans_m);
  errors.rpe_rot_rmse_deg_per_delta = Rms(rpe_rot_deg);

  double path_m = 0;
  for (int i = 1; i < n; ++i) path_m += (p_gt.col(i) - p_gt.col(i - 1)).norm();
  errors.gt_path_length_m = path_m;
  return result;
}

}  // namespace sightline::core
