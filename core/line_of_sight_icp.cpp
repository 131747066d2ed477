#include "core/line_of_sight_icp.hpp"

#include <array>
#include <cmath>
#include <vector>

#include "core/point_to_plane.hpp"

namespace sightline::core {

namespace {

// A model vertex ready for the iterations: point, normal and the base weight of its pixel.
struct ModelSample {
  Eigen::Vector3f x_model;
  Eigen::Vector3f n_model;
  float inv_sigma;    // 1/sigma of the pixel, m^-1
  float base_weight;  // the weighting scheme's weight of the pixel
  int block;          // kBlockPx x kBlockPx image block of the pixel (degeneracy analysis)
};

// Degeneracy is judged on normals averaged over image blocks: single-pixel normals of a ToF
// image carry degrees of noise, whose random tangential parts would look like constraints on
// directions the geometry leaves free (a wall's in-plane motion).
constexpr int kBlockPx = 8;

double BaseWeight(Weighting weighting, double inv_sigma) {
  switch (weighting) {
    case Weighting::kNone:
      return 1.0;
    case Weighting::kInverseSigma:
      return inv_sigma;  // eq. (4): rho = 1/sigma(I)
    case Weighting::kInverseVariance:
      return inv_sigma * inv_sigma;
  }
  return 1.0;
}

// Where the scene camera's ray through x meets the scene mesh, and the scene's surface normal
// there: the hit triangle's own, or, where the frame is too noisy for that
// (SurfaceFrame::match_pixel_normals: a 640x480 ToF triangle at 1 m is 1.6 mm wide against 5 mm
// of noise), the estimated normal of the nearest pixel, whose baseline scales with the image.
struct RayHit {
  Eigen::Vector3f y;
  Eigen::Vector3f normal;  // facing the sensor; unit for pixel normals, else the raw cross product
  float normal_sq;         // |normal|^2, so angles are tested without a square root
};

// The line-of-sight intersection (see IntersectLineOfSight), inlined into the ICP loop.
inline bool IntersectRay(const SurfaceFrame& scene, const Eigen::Vector3f& x, RayHit& hit) {
  if (!(x.z() > 0)) return false;
  const CameraModel& cam = scene.camera;
  const float inv_z = 1.0f / x.z();
  const float u = static_cast<float>(cam.fx) * x.x() * inv_z + static_cast<float>(cam.cx);
  const float v = static_cast<float>(cam.fy) * x.y() * inv_z + static_cast<float>(cam.cy);
  if (!(u >= 0 && v >= 0)) return false;  // also rejects NaN
  const int i = static_cast<int>(u), j = static_cast<int>(v);
  if (i >= cam.width - 1 || j >= cam.height - 1) return false;
  // The grid triangle containing (u, v): A above the diagonal (frac u >= frac v), B below.
  const bool in_a = (u - i) >= (v - j);
  if (!(scene.triangles[scene.QuadIndex(i, j)] & (in_a ? kTriangleA : kTriangleB))) return false;
  const int w = cam.width;
  const int p00 = j * w + i;
  const Eigen::Vector3f& a = scene.points[p00];
  const Eigen::Vector3f& b = scene.points[in_a ? p00 + 1 : p00 + w + 1];
  const Eigen::Vector3f& c = scene.points[in_a ? p00 + w + 1 : p00 + w];
  const Eigen::Vector3f m = (b - a).cross(c - a);
  const float denom = m.dot(x);
  // The triangle's vertices lie on the rays of its pixels, so the ray through (u, v) meets it
  // inside; only a ray nearly parallel to the plane is rejected (< ~2.5 deg of grazing).
  constexpr float kMinCosGrazing = 0.045f;
  if (!(denom * denom > kMinCosGrazing * kMinCosGrazing * m.squaredNorm() * x.squaredNorm()))
    return false;
  if (scene.match_pixel_normals) {
    hit.normal = scene.normals[static_cast<int>(v + 0.5f) * w + static_cast<int>(u + 0.5f)];
    if (!hit.normal.allFinite()) return false;
    hit.normal_sq = 1.0f;
  } else {
    hit.normal = denom > 0 ? -m : m;  // facing the sensor
    hit.normal_sq = m.squaredNorm();
  }
  hit.y = x * (m.dot(a) / denom);
  return true;
}

std::vector<ModelSample> CollectSamples(const SurfaceFrame& model, int stride, int max_samples,
                                        Weighting weighting) {
  std::vector<ModelSample> samples;
  const int w = model.width(), h = model.height();
  stride = std::max(stride, 1);
  if (max_samples > 0) {
    // A regular grid keeps the samples spread over the whole view, which conditions the pose.
    const double pixels = static_cast<double>(w) * h;
    while (pixels / (static_cast<double>(stride) * stride) > max_samples) ++stride;
  }
  samples.reserve(static_cast<size_t>(w / stride + 1) * (h / stride + 1));
  for (int v = 0; v < h; v += stride) {
    for (int u = 0; u < w; u += stride) {
      const int k = v * w + u;
      if (!model.normals[k].allFinite() || !std::isfinite(model.sigma_m[k])) continue;
      const int block = (v / kBlockPx) * ((w + kBlockPx - 1) / kBlockPx) + u / kBlockPx;
      const float inv_sigma = 1.0f / model.sigma_m[k];
      samples.push_back({model.points[k], model.normals[k], inv_sigma,
                         static_cast<float>(BaseWeight(weighting, inv_sigma)), block});
    }
  }
  return samples;
}

// IRLS weight of a residual measured in sigmas.
double KernelWeight(RobustKernel kernel, double residual_sigmas, double scale) {
  const double a = std::abs(residual_sigmas);
  switch (kernel) {
    case RobustKernel::kNone:
      return 1.0;
    case RobustKernel::kHuber:
      return a <= scale ? 1.0 : scale / a;
    case RobustKernel::kTukey: {
      if (a >= scale) return 0.0;
      const double q = 1.0 - (a / scale) * (a / scale);
      return q * q;
    }
  }
  return 1.0;
}

// Normal equations accumulated as the upper triangle of H (21 terms) and g (6 terms). Terms are
// summed in float over chunks of kChunk pairs (fast, and exact enough for so few terms), then
// the chunk sums in double, so precision does not degrade with image size.
struct NormalEquations {
  static constexpr int kChunk = 64;
  std::array<double, 27> sum{};  // h[0..20], g[21..26]
  Eigen::Matrix<float, 6, 6> chunk_h = Eigen::Matrix<float, 6, 6>::Zero();
  Eigen::Matrix<float, 6, 1> chunk_g = Eigen::Matrix<float, 6, 1>::Zero();
  int in_chunk = 0;
  double sum_sq_residual = 0;
  double sum_sq_range = 0;
  int count = 0;

  void Add(const Eigen::Matrix<float, 6, 1>& J, float residual, float weight) {
    const Eigen::Matrix<float, 6, 1> wJ = weight * J;
    chunk_h.noalias() += wJ * J.transpose();  // full 6x6: vectorises better than a triangle
    chunk_g.noalias() += wJ * residual;
    if (++in_chunk == kChunk) Flush();
  }
  void AddMatrix(const Vector6d& J, double weight) {
    int k = 0;
    for (int a = 0; a < 6; ++a)
      for (int b = a; b < 6; ++b) sum[k++] += weight * J(a) * J(b);
  }
  void Flush() {
    int k = 0;
    for (int a = 0; a < 6; ++a)
      for (int b = a; b < 6; ++b) sum[k++] += chunk_h(a, b);
    for (int a = 0; a < 6; ++a) sum[21 + a] += chunk_g(a);
    chunk_h.setZero();
    chunk_g.setZero();
    in_chunk = 0;
  }
  Matrix6d H() const {
    Matrix6d m;
    int k = 0;
    for (int a = 0; a < 6; ++a)
      for (int b = a; b < 6; ++b) m(a, b) = m(b, a) = sum[k++];
    return m;
  }
  Vector6d G() const { return Eigen::Map<const Vector6d>(sum.data() + 21); }
};

// Per-block sums of matched normals and points, for the block-averaged geometry matrix.
struct BlockSums {
  std::vector<Eigen::Vector3d> normal_sum, point_sum;
  std::vector<int> count;
  explicit BlockSums(size_t blocks)
      : normal_sum(blocks, Eigen::Vector3d::Zero()),
        point_sum(blocks, Eigen::Vector3d::Zero()),
        count(blocks, 0) {}
  // sum over blocks of count * J J^T for the block's mean normal and point.
  Matrix6d GeometryMatrix() const {
    NormalEquations eq;
    for (size_t b = 0; b < count.size(); ++b) {
      if (count[b] < 4) continue;
      const Eigen::Vector3d n = normal_sum[b].normalized();
      const Eigen::Vector3d y = point_sum[b] / count[b];
      Vector6d J;
      J << -n, n.cross(y);
      eq.AddMatrix(J, count[b]);
    }
    return eq.H();
  }
};

enum class Pass { kSolve, kStatistics };

// One association pass over all samples at pose T_scene_model; `blocks` (optional) collects the
// block sums for the degeneracy analysis.
NormalEquations Accumulate(const std::vector<ModelSample>& samples, const SurfaceFrame& scene,
                           const Eigen::Isometry3d& T_scene_model, const IcpConfig& config,
                           Pass pass, BlockSums* blocks) {
  NormalEquations eq;
  const Eigen::Matrix3f R = T_scene_model.linear().cast<float>();
  const Eigen::Vector3f t = T_scene_model.translation().cast<float>();
  const float max_distance_sq = static_cast<float>(config.max_distance_m * config.max_distance_m);
  const float min_cos = static_cast<float>(config.min_normal_cos);
  const float min_cos_sq = min_cos * min_cos;  // valid as min_cos > 0
  const bool robust = pass == Pass::kSolve && config.kernel != RobustKernel::kNone;
  RayHit hit;
  for (const ModelSample& s : samples) {
    const Eigen::Vector3f x = R * s.x_model + t;
    if (!IntersectRay(scene, x, hit)) continue;
    const Eigen::Vector3f n = R * s.n_model;
    // Normals disagree by more than acos(min_cos): a false match (n.m >= min_cos |m|, squared).
    const float n_dot_m = n.dot(hit.normal);
    if (!(n_dot_m > 0 && n_dot_m * n_dot_m >= min_cos_sq * hit.normal_sq)) continue;
    const Eigen::Vector3f d = hit.y - x;  // along the ray
    if (d.squaredNorm() > max_distance_sq) continue;
    // eq. (1) and its Jacobian: r = n.(y - x), J = [-n; n x y].
    const PointToPlaneTerm<float> term = LinearizePointToPlane(x, n, hit.y);
    const float residual = term.residual_m;
    float weight;
    if (pass == Pass::kSolve) {
      weight = s.base_weight;
      if (robust)
        weight *= static_cast<float>(
            KernelWeight(config.kernel, residual * s.inv_sigma, config.kernel_scale_sigmas));
      if (weight <= 0) continue;
    } else {
      weight = s.inv_sigma * s.inv_sigma;  // Fisher information
    }
    eq.Add(term.jacobian, residual, weight);
    if (blocks) {
      blocks->normal_sum[s.block] += n.cast<double>();
      blocks->point_sum[s.block] += hit.y.cast<double>();
      ++blocks->count[s.block];
    }
    eq.sum_sq_residual += residual * residual;
    eq.sum_sq_range += hit.y.squaredNorm();
    ++eq.count;
  }
  eq.Flush();
  return eq;
}

}  // namespace

std::optional<LineOfSightMatch> IntersectLineOfSight(const SurfaceFrame& scene,
                                                     const Eigen::Vector3f& x_scene) {
  RayHit hit;
  if (!IntersectRay(scene, x_scene, hit)) return std::nullopt;
  return LineOfSightMatch{hit.y, hit.normal / std::sqrt(hit.normal_sq)};
}

IcpResult AlignLineOfSight(const SurfaceFrame& model, const SurfaceFrame& scene,
                           const Eigen::Isometry3d& T_scene_model_init, const IcpConfig& config) {
  IcpResult result;
  result.T_scene_model = T_scene_model_init;
  if (model.points.empty() || scene.points.empty() || scene.width() < 2 || scene.height() < 2)
    return result;
  const std::vector<ModelSample> samples =
      CollectSamples(model, config.model_stride, config.max_samples, config.weighting);
  if (static_cast<int>(samples.size()) < config.min_inliers) return result;

  const size_t block_count = static_cast<size_t>((model.width() + kBlockPx - 1) / kBlockPx) *
                             ((model.height() + kBlockPx - 1) / kBlockPx);
  Eigen::Isometry3d T = T_scene_model_init;
  bool step_converged = false;
  Vector6d previous_delta = Vector6d::Zero();
  for (int iteration = 0; iteration < config.max_iterations; ++iteration) {
    std::optional<BlockSums> blocks;
    if (config.freeze_degenerate) blocks.emplace(block_count);
    const NormalEquations eq =
        Accumulate(samples, scene, T, config, Pass::kSolve, blocks ? &*blocks : nullptr);
    result.iterations = iteration + 1;
    if (eq.count < config.min_inliers) break;
    const Matrix6d H = eq.H();
    Vector6d delta;
    if (blocks) {
      const double length_scale = std::sqrt(eq.sum_sq_range / eq.count);
      delta = SolveConstrained(
          H, eq.G(),
          AnalyzeDegeneracy(blocks->GeometryMatrix(), length_scale, config.degenerate_eigen_ratio));
    } else {
      delta = H.ldlt().solve(-eq.G());
    }
    if (!delta.allFinite()) break;
    T = Orthonormalized(ExpSE3(delta) * T);  // left update, as core/se3.hpp fixes
    auto small = [&](const Vector6d& d) {
      return d.head<3>().norm() < config.stop_translation_m &&
             d.tail<3>().norm() < config.stop_rotation_rad;
    };
    if (small(delta)) {
      step_converged = true;
      break;
    }
    // With noisy data a pixel entering and leaving the pair set can make the iterations hop
    // between two poses (delta, then about -delta). The minimum lies between: stop at the middle.
    if (iteration > 0 && small(delta + previous_delta)) {
      T = Orthonormalized(ExpSE3(-0.5 * delta) * T);
      step_converged = true;
      break;
    }
    previous_delta = delta;
  }

  BlockSums blocks(block_count);
  const NormalEquations stats = Accumulate(samples, scene, T, config, Pass::kStatistics, &blocks);
  result.T_scene_model = T;
  result.inliers = stats.count;
  if (stats.count > 0) {
    result.rms_residual_m = std::sqrt(stats.sum_sq_residual / stats.count);
    result.information = stats.H();
    result.degeneracy =
        AnalyzeDegeneracy(blocks.GeometryMatrix(), std::sqrt(stats.sum_sq_range / stats.count),
                          config.degenerate_eigen_ratio);
  } else {
    result.degeneracy = AnalyzeDegeneracy(Matrix6d::Zero(), 1.0, config.degenerate_eigen_ratio);
  }
  result.converged = step_converged && stats.count >= config.min_inliers;
  return result;
}

}  // namespace sightline::core
