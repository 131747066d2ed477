#include "core/range_image.hpp"

#include <algorithm>
#include <limits>

#include "core/simd4.hpp"

namespace sightline::core {

int RangeImage::ValidCount() const {
  return static_cast<int>(
      std::count_if(range_m.begin(), range_m.end(), [](float r) { return std::isfinite(r); }));
}

VertexMap ComputeVertexMap(const RangeImage& image, const CameraModel& camera) {
  VertexMap map;
  map.width = image.width;
  map.height = image.height;
  map.points.resize(image.range_m.size());
  // Per column and per row ray components, so the pixel loop is branch-free arithmetic that
  // vectorises: an invalid (NaN) range gives a NaN point by itself; r <= 0 is made NaN too.
  std::vector<float> ray_x(image.width), ray_y(image.height);
  for (int u = 0; u < image.width; ++u) ray_x[u] = static_cast<float>((u - camera.cx) / camera.fx);
  for (int v = 0; v < image.height; ++v) ray_y[v] = static_cast<float>((v - camera.cy) / camera.fy);
  const bool radial = camera.range_kind == RangeKind::kRadial;
  const float nan = kInvalidRange;
  for (int v = 0; v < image.height; ++v) {
    const float* range = image.range_m.data() + static_cast<size_t>(v) * image.width;
    Eigen::Vector3f* out = map.points.data() + static_cast<size_t>(v) * image.width;
    const float y = ray_y[v];
    for (int u = 0; u < image.width; ++u) {
      const float x = ray_x[u];
      const float r = range[u] > 0 ? range[u] : nan;
      // Radial range is along the unit ray; z-depth scales the ray with z = 1.
      const float scale = radial ? r / std::sqrt(x * x + y * y + 1.0f) : r;
      out[u] = Eigen::Vector3f(x * scale, y * scale, scale);
    }
  }
  return map;
}

namespace {

// One output row of Downsample2x, branch-free per 2x2 block (holes and edges are scattered:
// branches on them mispredict): an invalid pixel counts as infinitely far, which the nearest
// pixel never keeps, and a dropped pixel adds 0, which leaves the sums exact. Four blocks at a
// time, then the same arithmetic per block for the rest of the row.
template <bool kWithIntensity>
void DownsampleRow(const float* r0, const float* r1, const float* i0, const float* i1,
                   float max_jump_m, int out_width, float* out_r, float* out_i) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  const Float4 inf = Splat4(kInf), zero{}, jump = Splat4(max_jump_m);
  // x - x == 0 is false exactly for NaN and infinity.
  const auto finite_or_inf = [&](Float4 x) { return x - x == zero ? x : inf; };
  int u = 0;
  for (; u + 4 <= out_width; u += 4) {
    Float4 a, b, c, d;
    LoadDeinterleaved(r0 + 2 * u, a, b);
    LoadDeinterleaved(r1 + 2 * u, c, d);
    a = finite_or_inf(a), b = finite_or_inf(b), c = finite_or_inf(c), d = finite_or_inf(d);
    const Float4 ab = b < a ? b : a, cd = d < c ? d : c;
    const Float4 nearest = cd < ab ? cd : ab;
    // inf - x and inf - inf are not <= max_jump: invalid pixels are never kept.
    const Int4 ka = a - nearest <= jump, kb = b - nearest <= jump;
    const Int4 kc = c - nearest <= jump, kd = d - nearest <= jump;
    Float4 sum_r = zero;
    sum_r += ka ? a : zero;
    sum_r += kb ? b : zero;
    sum_r += kc ? c : zero;
    sum_r += kd ? d : zero;
    const Int4 kept = -(ka + kb + kc + kd);  // masks are -1
    // Need at least 3 of 4 agreeing pixels: a half-empty block is an edge, not a surface.
    const Int4 surface = kept >= 3;
    const Float4 kept_f = __builtin_convertvector(kept, Float4);
    Store4(out_r + u, surface ? sum_r / kept_f : Splat4(kInvalidRange));
    if constexpr (kWithIntensity) {
      Float4 ia, ib, ic, id;
      LoadDeinterleaved(i0 + 2 * u, ia, ib);
      LoadDeinterleaved(i1 + 2 * u, ic, id);
      Float4 sum_i = zero;
      sum_i += ka ? ia : zero;
      sum_i += kb ? ib : zero;
      sum_i += kc ? ic : zero;
      sum_i += kd ? id : zero;
      Store4(out_i + u, surface ? sum_i / kept_f : zero);
    }
  }
  for (; u < out_width; ++u) {
    const auto finite = [&](float x) { return x - x == 0.0f ? x : kInf; };
    const float a = finite(r0[2 * u]), b = finite(r0[2 * u + 1]);
    const float c = finite(r1[2 * u]), d = finite(r1[2 * u + 1]);
    const float nearest = std::min(std::min(a, b), std::min(c, d));
    const bool ka = a - nearest <= max_jump_m, kb = b - nearest <= max_jump_m;
    const bool kc = c - nearest <= max_jump_m, kd = d - nearest <= max_jump_m;
    float sum_r = 0;
    sum_r += ka ? a : 0.0f;
    sum_r += kb ? b : 0.0f;
    sum_r += kc ? c : 0.0f;
    sum_r += kd ? d : 0.0f;
    const int kept = ka + kb + kc + kd;
    out_r[u] = kept >= 3 ? sum_r / static_cast<float>(kept) : kInvalidRange;
    if constexpr (kWithIntensity) {
      float sum_i = 0;
      sum_i += ka ? i0[2 * u] : 0.0f;
      sum_i += kb ? i0[2 * u + 1] : 0.0f;
      sum_i += kc ? i1[2 * u] : 0.0f;
      sum_i += kd ? i1[2 * u + 1] : 0.0f;
      out_i[u] = kept >= 3 ? sum_i / static_cast<float>(kept) : 0.0f;
    }
  }
}

}  // namespace

RangeImage Downsample2x(const RangeImage& image, float max_jump_m) {
  RangeImage out(image.width / 2, image.height / 2, image.HasIntensity());
  out.t_capture_ns = image.t_capture_ns;
  for (int v = 0; v < out.height; ++v) {
    const size_t in_row = static_cast<size_t>(2 * v) * image.width;
    const size_t out_row = static_cast<size_t>(v) * out.width;
    const float* r0 = image.range_m.data() + in_row;
    if (image.HasIntensity()) {
      const float* i0 = image.intensity.data() + in_row;
      DownsampleRow<true>(r0, r0 + image.width, i0, i0 + image.width, max_jump_m, out.width,
                          out.range_m.data() + out_row, out.intensity.data() + out_row);
    } else {
      DownsampleRow<false>(r0, r0 + image.width, nullptr, nullptr, max_jump_m, out.width,
                           out.range_m.data() + out_row, nullptr);
    }
  }
  return out;
}

}  // namespace sightline::core
