#pragma once
// Line-of-sight ICP (paper §3.1-3.2). Each model vertex, under the current pose, is carried along
// the scene camera's viewing ray and intersected with the scene's triangle mesh; the error is
// n . (y - x) (eq. 1), weighted by rho = 1/sigma(I) (eq. 4-5) or another scheme, linearised for
// small rotations and solved as 6x6 normal equations until the step is small.
#include <optional>

#include "core/degeneracy.hpp"
#include "core/se3.hpp"
#include "core/surface_frame.hpp"

namespace sightline::core {

enum class Weighting {
  kNone,             // every pair counts the same
  kInverseSigma,     // the paper's rho = 1/sigma(I(x)), eq. (4)
  kInverseVariance,  // 1/sigma^2: the maximum-likelihood weight for Gaussian range noise
};

enum class RobustKernel {
  kNone,    // plain least squares, as the paper
  kHuber,   // linear beyond kernel_scale_sigmas * sigma
  kTukey,   // zero weight beyond kernel_scale_sigmas * sigma
  kCauchy,  // weight 1 / (1 + (r / (kernel_scale_sigmas * sigma))^2): never zero, heavy tails
};

struct IcpConfig {
  int max_iterations = 30;
  double max_distance_m = 0.10;      // reject pairs with |y - x| (along the line of sight) above
  double min_normal_cos = 0.7;       // reject pairs whose model and scene normals differ > ~45 deg
  double stop_translation_m = 1e-4;  // converged when both parts of a step fall below (far
                                     // under a ToF pixel's noise; iterations past it only jitter)
  double stop_rotation_rad = 1e-4;
  Weighting weighting = Weighting::kInverseSigma;
  RobustKernel kernel = RobustKernel::kNone;
  double kernel_scale_sigmas = 3.0;      // robust kernel threshold in units of each pixel's sigma
                                         // (from the noise model, so no metric scale to tune)
  int model_stride = 1;                  // use every n-th model pixel in u and v (speed)
  int max_samples = 0;                   // > 0: widen the stride until at most ~this many model
                                         // pixels are used (a per-frame cost budget); 0 = all
  int min_inliers = 30;                  // fewer pairs than this: not converged
  double degenerate_eigen_ratio = 1e-3;  // lambda_min / lambda_max below this: degenerate
  bool freeze_degenerate = false;  // beyond the paper: no update along unconstrained directions
  // The sigma of a pair's residual n . (y - x): range noise moves a point along its line of
  // sight, and only |cos| of the angle between the model normal and that line of it is across
  // the surface. < 1: sigma = range sigma * max(|cos|, min_incidence_cos) in the weights and the
  // kernel (at least 0.01); 1 = the range sigma as it is (the default; 0.6 measured better on
  // every 7-Scenes variant, 0.5 on all but one, both worse on several simulated runs,
  // docs/benchmarks.md).
  double min_incidence_cos = 1.0;
};

struct IcpResult {
  Eigen::Isometry3d T_scene_model = Eigen::Isometry3d::Identity();
  bool converged = false;
  int iterations = 0;
  int samples = 0;                          // model pixels tried (after stride and budget)
  int inliers = 0;                          // pairs used at the solution
  double rms_residual_m = 0;                // unweighted RMS of n . (y - x) at the solution
  double rms_residual_sigmas = 0;           // RMS of n . (y - x) / sigma(x): ~1-2 when the pairs
                                            // agree within the noise model, far above when not
  double residual_scale_sigmas = 0;         // 1.4826 * median |n . (y - x)| / sigma(x): the same
                                            // robust to outliers (a Gaussian's sigma: ~1.4 when
                                            // both frames' noise is as the model says)
  Matrix6d information = Matrix6d::Zero();  // sum J^T J / sigma^2 at the solution, [v; w]
  Degeneracy degeneracy;
};

// A model vertex's line-of-sight match in the scene.
struct LineOfSightMatch {
  Eigen::Vector3f y_scene;       // intersection of the viewing ray with the scene mesh, m
  Eigen::Vector3f normal_scene;  // the scene's normal there (see SurfaceFrame::match_pixel_normals)
};

// Intersects the scene camera's ray through x_scene (a point in the scene's sensor frame) with the
// scene mesh. nullopt when x projects outside the image, behind the sensor or onto a non-surface
// triangle, when the ray grazes the triangle, or when the nearest pixel has no normal.
std::optional<LineOfSightMatch> IntersectLineOfSight(const SurfaceFrame& scene,
                                                     const Eigen::Vector3f& x_scene);

// The pixel stride at which AlignLineOfSight samples a width x height model (model_stride,
// widened to the max_samples budget): the model needs normals only at those pixels.
int ModelSampleStride(int width, int height, const IcpConfig& config);

// Aligns `model` to `scene` starting from T_scene_model_init (maps model-frame points into the
// scene frame). Bad data (empty, all invalid, no overlap) gives converged = false. Preconditions:
// the scene has every normal (normal_stride 1); the model has them at the sampled pixels.
IcpResult AlignLineOfSight(const SurfaceFrame& model, const SurfaceFrame& scene,
                           const Eigen::Isometry3d& T_scene_model_init, const IcpConfig& config);

// The share of a result's samples that paired (0 without samples).
double InlierRatio(const IcpResult& result);

// Whether a result's pairs look like a registration (convergence aside): at least min_inliers
// pairs and min_inlier_ratio of the samples, a robust residual scale of at most
// max_residual_scale_sigmas (IcpResult::residual_scale_sigmas; infinity: any), and at most
// max_degenerate_directions unconstrained directions. (A frame without valid pixels has no
// samples, and 0 >= ratio * 0: min_inliers keeps it out.)
bool PairsHealthy(const IcpResult& result, int min_inliers, double min_inlier_ratio,
                  double max_residual_scale_sigmas, int max_degenerate_directions);

}  // namespace sightline::core
