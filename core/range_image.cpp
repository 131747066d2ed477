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

// Output pixels k..k+3 of a Downsample2x row from input pixels 2k..2k+7 of rows r0 and r1 (and
// of i0, i1 for intensity), branch-free per 2x2 block (holes and edges are scattered: branches on
// them mispredict): an invalid pixel counts as infinitely far, which the nearest pixel never keeps,
// and a dropped pixel adds 0, which leaves the sums exact.
template <bool kWithIntensity>
void DownsampleFourBlocks(const float* r0, const float* r1, const float* i0, const float* i1, int k,
                          float max_jump_m, float* out_r, float* out_i) {
  const Float4 inf = Splat4(std::numeric_limits<float>::infinity()), zero{};
  const Float4 jump = Splat4(max_jump_m);
  // x - x == 0 is false exactly for NaN and infinity.
  const auto finite_or_inf = [&](Float4 x) { return x - x == zero ? x : inf; };
  Float4 a, b, c, d;
  LoadDeinterleaved(r0 + 2 * k, a, b);
  LoadDeinterleaved(r1 + 2 * k, c, d);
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
  Store4(out_r + k, surface ? sum_r / kept_f : Splat4(kInvalidRange));
  if constexpr (kWithIntensity) {
    Float4 ia, ib, ic, id;
    LoadDeinterleaved(i0 + 2 * k, ia, ib);
    LoadDeinterleaved(i1 + 2 * k, ic, id);
    Float4 sum_i = zero;
    sum_i += ka ? ia : zero;
    sum_i += kb ? ib : zero;
    sum_i += kc ? ic : zero;
    sum_i += kd ? id : zero;
    Store4(out_i + k, surface ? sum_i / kept_f : zero);
  }
}

// One output row of Downsample2x, four blocks at a time; the last 1-3 blocks of the row go
// through the same code from copies padded with invalid pixels.
template <bool kWithIntensity>
void DownsampleRow(const float* r0, const float* r1, const float* i0, const float* i1,
                   float max_jump_m, int out_width, float* out_r, float* out_i) {
  int u = 0;
  for (; u + 4 <= out_width; u += 4)
    DownsampleFourBlocks<kWithIntensity>(r0, r1, i0, i1, u, max_jump_m, out_r, out_i);
  const int rest = out_width - u;
  if (rest == 0) return;
  float pr0[8], pr1[8], pi0[8] = {}, pi1[8] = {}, qr[4], qi[4];
  std::fill(pr0, pr0 + 8, kInvalidRange);
  std::fill(pr1, pr1 + 8, kInvalidRange);
  std::copy(r0 + 2 * u, r0 + 2 * out_width, pr0);
  std::copy(r1 + 2 * u, r1 + 2 * out_width, pr1);
  if constexpr (kWithIntensity) {
    std::copy(i0 + 2 * u, i0 + 2 * out_width, pi0);
    std::copy(i1 + 2 * u, i1 + 2 * out_width, pi1);
  }
  DownsampleFourBlocks<kWithIntensity>(pr0, pr1, pi0, pi1, 0, max_jump_m, qr, qi);
  std::copy(qr, qr + rest, out_r + u);
  if constexpr (kWithIntensity) std::copy(qi, qi + rest, out_i + u);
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
