#include "core/line_of_sight_icp.hpp"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <vector>

#include "core/point_to_plane.hpp"
#include "core/simd4.hpp"

namespace sightline::core {

namespace {

// A model vertex ready for the iterations: point, normal and the base weight of its pixel.
struct ModelSample {
  Eigen::Vector3f x_model;
  Eigen::Vector3f n_model;
  float inv_sigma;    // 1/sigma of the pixel, m^-1
  float base_weight;  // the weighting scheme's weight of the pixel
  int block;          // block of kBlockPx x kBlockPx samples holding the pixel (degeneracy)
};

// Degeneracy is judged on normals averaged over image blocks: single-pixel normals of a ToF
// image carry degrees of noise, whose random tangential parts would look like constraints on
// directions the geometry leaves free (a wall's in-plane motion). Blocks span kBlockPx samples
// each way, i.e. kBlockPx * stride pixels: a block must hold enough samples to average (with a
// budget of 4000 samples of a 640x480 frame, 8-pixel blocks held at most one and every frame
// came out degenerate in all six directions).
constexpr int kBlockPx = 8;

struct Samples {
  std::vector<ModelSample> samples;
  int blocks = 0;  // block count of the image
};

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

// The line-of-sight intersection (see IntersectLineOfSight), inlined into the ICP loop. `planes`:
// the scene's TrianglePlanes(), or null to compute the one hit triangle's.
inline bool IntersectRay(const SurfaceFrame& scene, const TrianglePlane* planes,
                         const Eigen::Vector3f& x, RayHit& hit) {
  if (!(x.z() > 0)) return false;
  const CameraModel& cam = scene.camera;
  const float inv_z = 1.0f / x.z();
  const float u = static_cast<float>(cam.fx) * x.x() * inv_z + static_cast<float>(cam.cx);
  const float v = static_cast<float>(cam.fy) * x.y() * inv_z + static_cast<float>(cam.cy);
  // Bounds in float before the cast: a float beyond int's range converts to anything (a camera
  // with fx = 1e12 read outside the image). Also rejects NaN.
  if (!(u >= 0 && v >= 0 && u < static_cast<float>(cam.width - 1) &&
        v < static_cast<float>(cam.height - 1)))
    return false;
  const int i = static_cast<int>(u), j = static_cast<int>(v);
  if (i >= cam.width - 1 || j >= cam.height - 1) return false;
  // The grid triangle containing (u, v): A above the diagonal (frac u >= frac v), B below.
  const bool in_a = (u - i) >= (v - j);
  const int quad = scene.QuadIndex(i, j);
  if (!(scene.triangles[quad] & (in_a ? kTriangleA : kTriangleB))) return false;
  const int w = cam.width;
  const TrianglePlane plane =
      planes ? planes[2 * quad + (in_a ? 0 : 1)] : TrianglePlaneOf(scene, quad, in_a);
  const Eigen::Vector3f m(plane.m[0], plane.m[1], plane.m[2]);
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
  hit.y = x * (plane.d / denom);
  return true;
}

Samples CollectSamples(const SurfaceFrame& model, int stride, Weighting weighting,
                       float min_incidence_cos) {
  Samples out;
  std::vector<ModelSample>& samples = out.samples;
  const int w = model.width(), h = model.height();
  assert(stride % model.normal_stride == 0);  // every sampled pixel has its normal
  samples.reserve(static_cast<size_t>(w / stride + 1) * (h / stride + 1));
  const int block_px = kBlockPx * stride;
  const int blocks_across = (w + block_px - 1) / block_px;
  out.blocks = blocks_across * ((h + block_px - 1) / block_px);
  for (int v = 0; v < h; v += stride) {
    for (int u = 0; u < w; u += stride) {
      const int k = v * w + u;
      if (!model.normals[k].allFinite() || !std::isfinite(model.sigma_m[k])) continue;
      const int block = (v / block_px) * blocks_across + u / block_px;
      float sigma = model.sigma_m[k];
      if (min_incidence_cos < 1.0f)
        sigma *= std::max(std::abs(model.normals[k].dot(model.points[k].normalized())),
                          std::max(min_incidence_cos, 0.01f));
      const float inv_sigma = 1.0f / sigma;
      samples.push_back({model.points[k], model.normals[k], inv_sigma,
                         static_cast<float>(BaseWeight(weighting, inv_sigma)), block});
    }
  }
  return out;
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
    case RobustKernel::kCauchy:
      return 1.0 / (1.0 + (a / scale) * (a / scale));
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
  double sum_sq_normalized = 0;  // sum (residual / sigma)^2 (statistics pass only)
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
                           const TrianglePlane* planes, const Eigen::Isometry3d& T_scene_model,
                           const IcpConfig& config, Pass pass, BlockSums* blocks,
                           std::vector<float>* abs_normalized = nullptr) {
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
    if (!IntersectRay(scene, planes, x, hit)) continue;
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
    eq.sum_sq_normalized += static_cast<double>(residual * s.inv_sigma) * (residual * s.inv_sigma);
    if (abs_normalized) abs_normalized->push_back(std::abs(residual * s.inv_sigma));
    eq.sum_sq_range += hit.y.squaredNorm();
    ++eq.count;
  }
  eq.Flush();
  return eq;
}

// The solve pass four samples at a time (GCC/Clang vector extensions: SSE2 on x86-64), for
// every case but the degeneracy freeze (which needs per-block sums). The same arithmetic as
// Accumulate() in the same order per sample, with rejections as lane masks; scene look-ups are per
// lane. A test checks it against the scalar pass (LineOfSightIcp.BatchedPassMatchesScalarPass).

struct SampleLanes {  // structure of arrays, padded to a multiple of 4 with weight-0 samples
  std::vector<float> px, py, pz, nx, ny, nz, weight, inv_sigma;
  explicit SampleLanes(const std::vector<ModelSample>& samples) {
    const size_t n = (samples.size() + 3) / 4 * 4;
    for (auto* v : {&px, &py, &pz, &nx, &ny, &nz, &weight, &inv_sigma}) v->assign(n, 0.0f);
    pz.assign(n, -1.0f);  // padding lies behind the sensor: rejected
    for (size_t k = 0; k < samples.size(); ++k) {
      px[k] = samples[k].x_model.x();
      py[k] = samples[k].x_model.y();
      pz[k] = samples[k].x_model.z();
      nx[k] = samples[k].n_model.x();
      ny[k] = samples[k].n_model.y();
      nz[k] = samples[k].n_model.z();
      weight[k] = samples[k].base_weight;
      inv_sigma[k] = samples[k].inv_sigma;
    }
  }
};

inline Float4 Load4(const std::vector<float>& v, size_t k) { return core::Load4(v.data() + k); }

// KernelWeight() per lane, in float (residual r, 1/sigma, threshold `scale` in sigmas).
inline Float4 KernelWeight4(RobustKernel kernel, Float4 r, Float4 inv_sigma, float scale) {
  const Float4 one{1, 1, 1, 1}, zero{};
  const Float4 a0 = r * inv_sigma;
  const Float4 a = a0 < zero ? -a0 : a0;  // |r| / sigma
  switch (kernel) {
    case RobustKernel::kNone:
      return one;
    case RobustKernel::kHuber:
      return a <= scale ? one : scale / a;
    case RobustKernel::kTukey: {
      const Float4 q = one - (a / scale) * (a / scale);
      return a >= scale ? zero : q * q;
    }
    case RobustKernel::kCauchy:
      return one / (one + (a / scale) * (a / scale));
  }
  return one;
}

// AVX2's 3-operand encoding needs fewer register moves: ~15 % faster here.
SIGHTLINE_AVX2_CLONE NormalEquations AccumulateBatched(const SampleLanes& lanes,
                                                       const SurfaceFrame& scene,
                                                       const TrianglePlane* planes,
                                                       const Eigen::Isometry3d& T_scene_model,
                                                       const IcpConfig& config) {
  NormalEquations eq;
  const Eigen::Matrix3f R = T_scene_model.linear().cast<float>();
  const Eigen::Vector3f t = T_scene_model.translation().cast<float>();
  const CameraModel& cam = scene.camera;
  const float fx = static_cast<float>(cam.fx), fy = static_cast<float>(cam.fy);
  const float cx = static_cast<float>(cam.cx), cy = static_cast<float>(cam.cy);
  const float u_max = static_cast<float>(cam.width - 1), v_max = static_cast<float>(cam.height - 1);
  const float max_distance_sq = static_cast<float>(config.max_distance_m * config.max_distance_m);
  const float min_cos = static_cast<float>(config.min_normal_cos);
  const float min_cos_sq = min_cos * min_cos;
  constexpr float kMinCosGrazingSq = 0.045f * 0.045f;  // as IntersectRay
  const float kernel_scale = static_cast<float>(config.kernel_scale_sigmas);
  const int w = cam.width;
  Float4 acc[27] = {};
  Float4 acc_res_sq = {}, acc_range_sq = {};
  int batches_in_chunk = 0;
  auto flush = [&] {
    for (int k = 0; k < 27; ++k) {
      eq.sum[k] += static_cast<double>(acc[k][0]) + acc[k][1] + acc[k][2] + acc[k][3];
      acc[k] = Float4{};
    }
    batches_in_chunk = 0;
  };
  const size_t n = lanes.px.size();
  for (size_t k = 0; k < n; k += 4) {
    const Float4 px = Load4(lanes.px, k), py = Load4(lanes.py, k), pz = Load4(lanes.pz, k);
    const Float4 mx = Load4(lanes.nx, k), my = Load4(lanes.ny, k), mz = Load4(lanes.nz, k);
    const Float4 x0 = R(0, 0) * px + R(0, 1) * py + R(0, 2) * pz + t.x();
    const Float4 x1 = R(1, 0) * px + R(1, 1) * py + R(1, 2) * pz + t.y();
    const Float4 x2 = R(2, 0) * px + R(2, 1) * py + R(2, 2) * pz + t.z();
    const Float4 n0 = R(0, 0) * mx + R(0, 1) * my + R(0, 2) * mz;
    const Float4 n1 = R(1, 0) * mx + R(1, 1) * my + R(1, 2) * mz;
    const Float4 n2 = R(2, 0) * mx + R(2, 1) * my + R(2, 2) * mz;
    const Float4 inv_z = 1.0f / x2;
    const Float4 u = fx * x0 * inv_z + cx, v = fy * x1 * inv_z + cy;
    // Lane masks are all-ones (-1) where true; NaN compares false.
    Int4 ok = (x2 > 0) & (u >= 0) & (v >= 0) & (u < u_max) & (v < v_max);
    // Scene look-ups without branches: indices in vector arithmetic (rejected lanes read pixel
    // 0, harmlessly), then one load per lane and value.
    const Float4 zero4{};
    const Float4 u_safe = ok ? u : zero4, v_safe = ok ? v : zero4;
    const Int4 i = __builtin_convertvector(u_safe, Int4), j = __builtin_convertvector(v_safe, Int4);
    const Int4 in_a = (u_safe - __builtin_convertvector(i, Float4)) >=
                      (v_safe - __builtin_convertvector(j, Float4));
    // The hit triangle's plane, one 16-byte load per lane, transposed into m0, m1, m2 and d
    // lanes. A triangle that is not surface has m = 0, which the grazing test below rejects.
    const Int4 plane_index = 2 * (j * (w - 1) + i) + (in_a ? Int4{} : Int4{1, 1, 1, 1});
    Float4 p[4];
    for (int l = 0; l < 4; ++l) p[l] = core::Load4(planes[plane_index[l]].m);
    const Float4 t0 = __builtin_shufflevector(p[0], p[1], 0, 4, 1, 5);
    const Float4 t1 = __builtin_shufflevector(p[2], p[3], 0, 4, 1, 5);
    const Float4 t2 = __builtin_shufflevector(p[0], p[1], 2, 6, 3, 7);
    const Float4 t3 = __builtin_shufflevector(p[2], p[3], 2, 6, 3, 7);
    const Float4 m0 = __builtin_shufflevector(t0, t1, 0, 1, 4, 5);
    const Float4 m1 = __builtin_shufflevector(t0, t1, 2, 3, 6, 7);
    const Float4 m2 = __builtin_shufflevector(t2, t3, 0, 1, 4, 5);
    const Float4 plane_d = __builtin_shufflevector(t2, t3, 2, 3, 6, 7);
    Float4 pnx{}, pny{}, pnz{};
    if (scene.match_pixel_normals) {
      const Int4 nearest = __builtin_convertvector(v_safe + 0.5f, Int4) * w +
                           __builtin_convertvector(u_safe + 0.5f, Int4);
      for (int l = 0; l < 4; ++l) {
        const Eigen::Vector3f& pn = scene.normals[nearest[l]];
        pnx[l] = pn.x(), pny[l] = pn.y(), pnz[l] = pn.z();
      }
      ok &= (pnx == pnx) & (pny == pny) & (pnz == pnz);  // NaN: no normal there
    }
    // The ray-plane intersection y = x (d / m.x), grazing rejection.
    const Float4 denom = m0 * x0 + m1 * x1 + m2 * x2;
    const Float4 m_sq = m0 * m0 + m1 * m1 + m2 * m2;
    const Float4 x_sq = x0 * x0 + x1 * x1 + x2 * x2;
    ok &= denom * denom > kMinCosGrazingSq * m_sq * x_sq;
    const Float4 s = plane_d / denom;
    const Float4 y0 = x0 * s, y1 = x1 * s, y2 = x2 * s;
    Float4 dot_normal, normal_sq;
    if (scene.match_pixel_normals) {
      dot_normal = n0 * pnx + n1 * pny + n2 * pnz;
      normal_sq = Float4{1, 1, 1, 1};
    } else {
      const Float4 flip = denom > 0 ? Float4{-1, -1, -1, -1} : Float4{1, 1, 1, 1};
      dot_normal = flip * (n0 * m0 + n1 * m1 + n2 * m2);
      normal_sq = m_sq;
    }
    ok &= (dot_normal > 0) & (dot_normal * dot_normal >= min_cos_sq * normal_sq);
    const Float4 d0 = y0 - x0, d1 = y1 - x1, d2 = y2 - x2;
    ok &= d0 * d0 + d1 * d1 + d2 * d2 <= max_distance_sq;
    // eq. (1), J = [-n; n x y] (core/point_to_plane.hpp), masked weight.
    // Rejected lanes may hold NaN (0/0 for a missing triangle): zero them, 0 * NaN is NaN.
    const Float4 zero{};
    Float4 r = ok ? n0 * d0 + n1 * d1 + n2 * d2 : zero;
    Float4 wgt = ok ? Load4(lanes.weight, k) : zero;
    if (config.kernel != RobustKernel::kNone) {
      wgt *= KernelWeight4(config.kernel, r, Load4(lanes.inv_sigma, k), kernel_scale);
      ok &= wgt > zero;  // a Tukey weight of 0 drops the pair, as the scalar pass does
      r = ok ? r : zero;
    }
    const Float4 J[6] = {ok ? -n0 : zero,
                         ok ? -n1 : zero,
                         ok ? -n2 : zero,
                         ok ? n1 * y2 - n2 * y1 : zero,
                         ok ? n2 * y0 - n0 * y2 : zero,
                         ok ? n0 * y1 - n1 * y0 : zero};
    int idx = 0;
    for (int a = 0; a < 6; ++a) {
      const Float4 wj = wgt * J[a];
      for (int b = a; b < 6; ++b) acc[idx++] += wj * J[b];
    }
    for (int a = 0; a < 6; ++a) acc[21 + a] += wgt * J[a] * r;
    acc_res_sq += r * r;
    acc_range_sq += ok ? y0 * y0 + y1 * y1 + y2 * y2 : zero;
    for (int l = 0; l < 4; ++l) eq.count += ok[l] ? 1 : 0;
    if (++batches_in_chunk == NormalEquations::kChunk / 4) flush();
  }
  flush();
  eq.sum_sq_residual =
      static_cast<double>(acc_res_sq[0]) + acc_res_sq[1] + acc_res_sq[2] + acc_res_sq[3];
  eq.sum_sq_range =
      static_cast<double>(acc_range_sq[0]) + acc_range_sq[1] + acc_range_sq[2] + acc_range_sq[3];
  return eq;
}

}  // namespace

std::optional<LineOfSightMatch> IntersectLineOfSight(const SurfaceFrame& scene,
                                                     const Eigen::Vector3f& x_scene) {
  assert(scene.normal_stride == 1);
  RayHit hit;
  if (!IntersectRay(scene, scene.planes.empty() ? nullptr : scene.planes.data(), x_scene, hit))
    return std::nullopt;
  return LineOfSightMatch{hit.y, hit.normal / std::sqrt(hit.normal_sq)};
}

int ModelSampleStride(int width, int height, const IcpConfig& config) {
  int stride = std::max(config.model_stride, 1);
  if (config.max_samples > 0) {
    // A regular grid keeps the samples spread over the whole view, which conditions the pose.
    const double pixels = static_cast<double>(width) * height;
    while (pixels / (static_cast<double>(stride) * stride) > config.max_samples) ++stride;
  }
  return stride;
}

IcpResult AlignLineOfSight(const SurfaceFrame& model, const SurfaceFrame& scene,
                           const Eigen::Isometry3d& T_scene_model_init, const IcpConfig& config) {
  IcpResult result;
  result.T_scene_model = T_scene_model_init;
  if (model.points.empty() || scene.points.empty() || scene.width() < 2 || scene.height() < 2)
    return result;
  assert(scene.normal_stride == 1);  // CompleteNormals: ray hits read any pixel's normal
  const Samples collected =
      CollectSamples(model, ModelSampleStride(model.width(), model.height(), config),
                     config.weighting, static_cast<float>(config.min_incidence_cos));
  const std::vector<ModelSample>& samples = collected.samples;
  if (static_cast<int>(samples.size()) < config.min_inliers) return result;
  const SampleLanes lanes(samples);
  // A scene whose planes were not built (TrianglePlanes) gets them for this call only.
  std::vector<TrianglePlane> own_planes;
  if (scene.planes.empty()) own_planes = TrianglePlanes(scene);
  const TrianglePlane* planes = scene.planes.empty() ? own_planes.data() : scene.planes.data();

  const size_t block_count = static_cast<size_t>(collected.blocks);
  Eigen::Isometry3d T = T_scene_model_init;
  bool step_converged = false;
  Vector6d previous_delta = Vector6d::Zero();
  // The freeze's constrained subspace, from the first iteration whose pairs cover at least half
  // of the samples (the scalar pass, which collects block sums); later iterations reuse it in the
  // batched pass. Far from the solution few pairs survive the distance test, and those of a room
  // 20 cm behind in depth are mostly floor and side walls, which leave the depth free: frozen
  // there, it never moved (measured: forward steps of 17-33 cm failed with the freeze on).
  constexpr double kMinPairedForFreeze = 0.5;
  std::optional<Degeneracy> freeze;
  for (int iteration = 0; iteration < config.max_iterations; ++iteration) {
    std::optional<BlockSums> blocks;
    if (config.freeze_degenerate && !freeze) blocks.emplace(block_count);
    const bool batched = !blocks;
    const NormalEquations eq = batched ? AccumulateBatched(lanes, scene, planes, T, config)
                                       : Accumulate(samples, scene, planes, T, config, Pass::kSolve,
                                                    blocks ? &*blocks : nullptr);
    result.iterations = iteration + 1;
    if (eq.count < config.min_inliers) break;
    const Matrix6d H = eq.H();
    Vector6d delta;
    if (blocks && eq.count >= kMinPairedForFreeze * static_cast<double>(samples.size())) {
      const double length_scale = std::sqrt(eq.sum_sq_range / eq.count);
      freeze =
          AnalyzeDegeneracy(blocks->GeometryMatrix(), length_scale, config.degenerate_eigen_ratio);
    }
    if (freeze) {
      delta = SolveConstrained(H, eq.G(), *freeze);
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
  std::vector<float> abs_normalized;
  abs_normalized.reserve(samples.size());
  const NormalEquations stats =
      Accumulate(samples, scene, planes, T, config, Pass::kStatistics, &blocks, &abs_normalized);
  result.T_scene_model = T;
  result.samples = static_cast<int>(samples.size());
  result.inliers = stats.count;
  if (stats.count > 0) {
    result.rms_residual_m = std::sqrt(stats.sum_sq_residual / stats.count);
    result.rms_residual_sigmas = std::sqrt(stats.sum_sq_normalized / stats.count);
    // The median absolute residual over 0.6745, a Gaussian's sigma, robust to outliers.
    const auto middle = abs_normalized.begin() + static_cast<ptrdiff_t>(abs_normalized.size() / 2);
    std::nth_element(abs_normalized.begin(), middle, abs_normalized.end());
    result.residual_scale_sigmas = 1.4826 * *middle;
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

double InlierRatio(const IcpResult& result) {
  return static_cast<double>(result.inliers) / std::max(1, result.samples);
}

bool PairsHealthy(const IcpResult& r, int min_inliers, double min_inlier_ratio,
                  double max_residual_scale_sigmas, int max_degenerate_directions) {
  return r.inliers >= min_inliers && r.inliers >= min_inlier_ratio * r.samples &&
         r.residual_scale_sigmas <= max_residual_scale_sigmas &&
         r.degeneracy.degenerate_directions <= max_degenerate_directions;
}

}  // namespace sightline::core
