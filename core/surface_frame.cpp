#include "core/surface_frame.hpp"

#include <algorithm>
#include <array>

#include "core/normals.hpp"

namespace sightline::core {

namespace {

// sigma(I) sampled on a fine grid over the calibrated window: a spline evaluation per pixel would
// cost more than the rest of the preparation. Linear interpolation between 512 samples of a
// smooth spline is exact to well under 1 %.
class SigmaTable {
 public:
  explicit SigmaTable(const NoiseModel& noise) : noise_(noise) {
    use_table_ = noise.kind == NoiseKind::kIntensity && noise.sigma_of_intensity.IsValid();
    if (!use_table_) return;
    lo_ = noise.sigma_of_intensity.xs().front();
    hi_ = noise.sigma_of_intensity.xs().back();
    step_ = (hi_ - lo_) / (kSamples - 1);
    for (int k = 0; k < kSamples; ++k)
      table_[k] = static_cast<float>(noise.Sigma(lo_ + k * step_, 1.0));
  }
  float operator()(float intensity, float range_m) const {
    if (!use_table_) return static_cast<float>(noise_.Sigma(intensity, range_m));
    const double x = (std::clamp<double>(intensity, lo_, hi_) - lo_) / step_;
    const int k = std::min(static_cast<int>(x), kSamples - 2);
    const float f = static_cast<float>(x - k);
    return table_[k] + f * (table_[k + 1] - table_[k]);
  }

 private:
  static constexpr int kSamples = 512;
  const NoiseModel& noise_;
  bool use_table_ = false;
  double lo_ = 0, hi_ = 1, step_ = 1;
  std::array<float, kSamples> table_{};
};

}  // namespace

int SurfaceFrame::ValidNormalCount() const {
  return static_cast<int>(std::count_if(normals.begin(), normals.end(),
                                        [](const Eigen::Vector3f& n) { return n.allFinite(); }));
}

void CompleteNormals(SurfaceFrame& frame, const SurfaceConfig& config) {
  const int radius_px = NormalRadiusPx(config, frame.width());
  if (frame.normal_stride <= 1 && frame.normal_radius_px == radius_px) return;
  VertexMap vertices{frame.width(), frame.height(), std::move(frame.points)};
  frame.normals = EstimateNormals(vertices, frame.range_m,
                                  ContinuityTest(frame.camera, config.continuity), radius_px);
  frame.points = std::move(vertices.points);
  frame.normal_stride = 1;
  frame.normal_radius_px = radius_px;
}

TrianglePlane TrianglePlaneOf(const SurfaceFrame& frame, int quad, bool triangle_a) {
  if (!(frame.triangles[quad] & (triangle_a ? kTriangleA : kTriangleB)))
    return TrianglePlane{{0, 0, 0}, 0};
  const int w = frame.width();
  const int p00 = quad / (w - 1) * w + quad % (w - 1);
  const Eigen::Vector3f& a = frame.points[p00];
  const Eigen::Vector3f& b = frame.points[triangle_a ? p00 + 1 : p00 + w + 1];
  const Eigen::Vector3f& c = frame.points[triangle_a ? p00 + w + 1 : p00 + w];
  const Eigen::Vector3f m = (b - a).cross(c - a);
  return TrianglePlane{{m.x(), m.y(), m.z()}, m.dot(a)};
}

std::vector<TrianglePlane> TrianglePlanes(const SurfaceFrame& frame) {
  std::vector<TrianglePlane> planes(2 * frame.triangles.size());
  for (size_t quad = 0; quad < frame.triangles.size(); ++quad) {
    planes[2 * quad] = TrianglePlaneOf(frame, static_cast<int>(quad), true);
    planes[2 * quad + 1] = TrianglePlaneOf(frame, static_cast<int>(quad), false);
  }
  return planes;
}

int NormalRadiusPx(const SurfaceConfig& config, int width_px) {
  if (config.normal_radius_px > 0) return config.normal_radius_px;
  return std::max(2, (width_px + 16) / 32);
}

SurfaceFrame PrepareSurface(const RangeImage& image, const CameraModel& camera,
                            const NoiseModel& noise, const SurfaceConfig& config,
                            int normal_stride) {
  SurfaceFrame frame;
  frame.camera = camera;
  frame.range_m = image.range_m;
  VertexMap vertices = ComputeVertexMap(image, camera);
  const ContinuityTest continuous(camera, config.continuity);
  frame.normal_stride = std::max(normal_stride, 1);
  frame.normal_radius_px = NormalRadiusPx(config, camera.width);
  frame.normals = EstimateNormals(vertices, frame.range_m, continuous, frame.normal_radius_px,
                                  frame.normal_stride);
  frame.points = std::move(vertices.points);

  const int w = camera.width, h = camera.height;
  const SigmaTable sigma(noise);
  frame.sigma_m.assign(frame.range_m.size(), kInvalidRange);
  for (size_t k = 0; k < frame.range_m.size(); ++k) {
    const float r = frame.range_m[k];
    if (!std::isfinite(r)) continue;
    frame.sigma_m[k] = sigma(image.HasIntensity() ? image.intensity[k] : 0.0f, r);
  }

  // Median noise against median pitch decides which normals the ICP matches against.
  std::vector<float> sigma_per_pitch;
  sigma_per_pitch.reserve(frame.range_m.size() / 16 + 1);
  const float focal = static_cast<float>(std::min(camera.fx, camera.fy));
  for (size_t k = 0; k < frame.range_m.size(); k += 16)
    if (std::isfinite(frame.sigma_m[k]))
      sigma_per_pitch.push_back(frame.sigma_m[k] * focal / frame.range_m[k]);
  if (!sigma_per_pitch.empty()) {
    auto mid = sigma_per_pitch.begin() + sigma_per_pitch.size() / 2;
    std::nth_element(sigma_per_pitch.begin(), mid, sigma_per_pitch.end());
    frame.match_pixel_normals = *mid > config.max_sigma_per_pitch_for_triangle_normals;
  }

  const size_t quads = static_cast<size_t>(std::max(w - 1, 0)) * std::max(h - 1, 0);
  frame.triangles.assign(quads, 0);
  if (w < 2 || h < 2) return frame;
  // Each grid edge is tested once (a quad's 5 edges are shared with its neighbours): the
  // horizontal edges of rows j and j+1, the vertical and diagonal edges between them. NaN
  // compares false, so Continuous() is false for any invalid pixel.
  const float* range = frame.range_m.data();
  std::vector<uint8_t> across_top(w - 1), across_bottom(w - 1), down(w);
  auto horizontal = [&](int j, std::vector<uint8_t>& out) {
    const float* row = range + static_cast<size_t>(j) * w;
    for (int i = 0; i + 1 < w; ++i) out[i] = continuous.Continuous(row[i], row[i + 1]);
  };
  horizontal(0, across_top);
  for (int j = 0; j + 1 < h; ++j) {
    horizontal(j + 1, across_bottom);
    const float* top = range + static_cast<size_t>(j) * w;
    const float* bottom = top + w;
    for (int i = 0; i < w; ++i) down[i] = continuous.Continuous(top[i], bottom[i]);
    uint8_t* bits = frame.triangles.data() + frame.QuadIndex(0, j);
    for (int i = 0; i + 1 < w; ++i) {
      // & rather than &&: no branches, so the row vectorises.
      const bool diagonal = continuous.Continuous(top[i], bottom[i + 1]);
      const bool a = diagonal & across_top[i] & down[i + 1];  // (i,j) (i+1,j) (i+1,j+1)
      const bool b = diagonal & down[i] & across_bottom[i];   // (i,j) (i+1,j+1) (i,j+1)
      bits[i] = static_cast<uint8_t>((a ? kTriangleA : 0) | (b ? kTriangleB : 0));
    }
    across_top.swap(across_bottom);
  }

  return frame;
}

}  // namespace sightline::core
