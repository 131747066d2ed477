#include "core/normals.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "core/simd4.hpp"

namespace sightline::core {

namespace {
// Tangent along one image axis at pixel k, neighbours k - step and k + step, `pixels` away.
std::optional<Eigen::Vector3f> Tangent(const VertexMap& vertices, const std::vector<float>& range_m,
                                       const ContinuityTest& continuous, int k, int step,
                                       int pixels, bool has_prev, bool has_next) {
  const float r = range_m[k];
  const bool prev = has_prev && continuous.Continuous(r, range_m[k - step], pixels);
  const bool next = has_next && continuous.Continuous(r, range_m[k + step], pixels);
  const auto& p = vertices.points;
  if (prev && next) return p[k + step] - p[k - step];
  if (next) return p[k + step] - p[k];
  if (prev) return p[k] - p[k - step];
  return std::nullopt;
}
}  // namespace

std::vector<Eigen::Vector3f> EstimateNormals(const VertexMap& vertices,
                                             const std::vector<float>& range_m,
                                             const ContinuityTest& continuous, int radius_px,
                                             int stride) {
  radius_px = std::max(radius_px, 1);
  const int w = vertices.width, h = vertices.height;
  const float nan = kInvalidRange;
  std::vector<Eigen::Vector3f> normals(vertices.points.size(), Eigen::Vector3f(nan, nan, nan));
  const auto& p = vertices.points;
  const int R = radius_px, Rw = radius_px * w;

  // The general case: per axis the widest baseline whose neighbours are on the surface, central
  // where both are, one-sided where one is; narrower ones where the wide neighbours are missing
  // or across an edge.
  auto general = [&](int u, int v) {
    const int k = v * w + u;
    std::optional<Eigen::Vector3f> du, dv;
    for (int r = R; r >= 1 && !du; --r)
      du = Tangent(vertices, range_m, continuous, k, r, r, u >= r, u + r < w);
    if (!du) return;
    for (int r = R; r >= 1 && !dv; --r)
      dv = Tangent(vertices, range_m, continuous, k, r * w, r, v >= r, v + r < h);
    if (!dv) return;
    Eigen::Vector3f n = du->cross(*dv);
    const float norm = n.norm();
    if (!(norm > 0)) return;
    n /= norm;
    if (n.dot(p[k]) > 0) n = -n;  // face the sensor at the origin
    normals[k] = n;
  };

  // Most pixels have all four neighbours at the full radius on their surface: their normal is the
  // cross product of the central differences, the general case's first choice. Four such pixels
  // at a time, the same formula (equal to the last bit or two: Eigen orders some sums
  // differently); the others go to general().
  const float margin = continuous.margin_m(), slope = continuous.slope_per_m();
  const Float4 zero{};
  auto continuous4 = [&](Float4 a, Float4 b) {
    // As ContinuityTest::Continuous(a, b, R): (slope * max) * R, then + margin.
    const Float4 allowed = margin + slope * Max4(a, b) * static_cast<float>(R);
    return Abs4(a - b) <= allowed;
  };
  const float* range = range_m.data();
  const float* points = p.data()->data();
  // Pixels u .. u + 3 of row v, all in the interior; only the lanes in `lanes` (bit l: pixel u + l)
  // are written.
  auto four = [&](int u, int v, unsigned lanes) {
    const int k = v * w + u;
    const Float4 r = Load4(range + k);
    const Int4 finite = r - r == zero;
    if (!(finite[0] | finite[1] | finite[2] | finite[3])) return;
    const Int4 surface =
        continuous4(r, Load4(range + k - R)) & continuous4(r, Load4(range + k + R)) &
        continuous4(r, Load4(range + k - Rw)) & continuous4(r, Load4(range + k + Rw));
    Float4 lx, ly, lz, rx, ry, rz, ux, uy, uz, dx, dy, dz, px, py, pz;
    LoadPoints4(points + 3 * (k - R), lx, ly, lz);
    LoadPoints4(points + 3 * (k + R), rx, ry, rz);
    LoadPoints4(points + 3 * (k - Rw), ux, uy, uz);
    LoadPoints4(points + 3 * (k + Rw), dx, dy, dz);
    LoadPoints4(points + 3 * k, px, py, pz);
    const Float4 ax = rx - lx, ay = ry - ly, az = rz - lz;
    const Float4 bx = dx - ux, by = dy - uy, bz = dz - uz;
    Float4 cx = ay * bz - az * by, cy = az * bx - ax * bz, cz = ax * by - ay * bx;
    const Float4 norm = Sqrt4(cx * cx + cy * cy + cz * cz);
    cx /= norm, cy /= norm, cz /= norm;
    const Int4 away = cx * px + cy * py + cz * pz > zero;  // face the sensor at the origin
    cx = away ? -cx : cx, cy = away ? -cy : cy, cz = away ? -cz : cz;
    const Int4 ok = surface & (norm > zero);
    for (int l = 0; l < 4; ++l) {
      if (!(lanes & (1u << l))) continue;
      if (ok[l])
        normals[k + l] = Eigen::Vector3f(cx[l], cy[l], cz[l]);
      else if (finite[l] && !surface[l])
        general(u + l, v);
    }
  };
  // The interior that four() covers: rows R .. h - R - 1, and in them the groups of 4 from u = R
  // that end by w - R; the rest of the image goes to general().
  const int groups_end = w - 2 * R >= 4 ? R + (w - 2 * R) / 4 * 4 : std::min(R, w);
  auto interior_row = [&](int v) { return v >= R && v + R < h; };
  if (stride > 1) {
    // Each sampled pixel through the same code as with stride 1, in the group of 4 it belongs to
    // there: bit-identical normals.
    for (int v = 0; v < h; v += stride)
      for (int u = 0; u < w; u += stride) {
        if (interior_row(v) && u >= R && u < groups_end) {
          const int group = R + (u - R) / 4 * 4;
          four(group, v, 1u << (u - group));
        } else if (std::isfinite(range[v * w + u])) {
          general(u, v);
        }
      }
    return normals;
  }
  for (int v = 0; v < h; ++v) {
    int u = 0;
    if (interior_row(v)) {
      for (; u < std::min(R, w); ++u)
        if (std::isfinite(range[v * w + u])) general(u, v);
      for (; u < groups_end; u += 4) four(u, v, 0xF);
    }
    for (; u < w; ++u)
      if (std::isfinite(range[v * w + u])) general(u, v);
  }
  return normals;
}

}  // namespace sightline::core
