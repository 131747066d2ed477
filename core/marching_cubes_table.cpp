#include "core/marching_cubes_table.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <vector>

namespace sightline::core {
namespace {

Eigen::Vector3d CornerOffset(int c) { return Eigen::Vector3d(c & 1, (c >> 1) & 1, (c >> 2) & 1); }

int EdgeOf(int a, int b) {
  for (int e = 0; e < 12; ++e)
    if ((kCellEdges[e][0] == a && kCellEdges[e][1] == b) ||
        (kCellEdges[e][0] == b && kCellEdges[e][1] == a))
      return e;
  return -1;
}

// The 4 corners of each face in counter-clockwise order seen from outside the cell.
std::array<std::array<int, 4>, 6> Faces() {
  std::array<std::array<int, 4>, 6> faces{};
  int f = 0;
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      std::vector<int> corners;
      for (int c = 0; c < 8; ++c)
        if (((c >> axis) & 1) == side) corners.push_back(c);
      const Eigen::Vector3d u = Eigen::Vector3d::Unit((axis + 1) % 3);
      const Eigen::Vector3d v = Eigen::Vector3d::Unit((axis + 2) % 3);  // u x v = +axis
      const Eigen::Vector3d centre = Eigen::Vector3d::Constant(0.5);
      auto angle = [&](int c) {
        const Eigen::Vector3d d = CornerOffset(c) - centre;
        return std::atan2(d.dot(v), d.dot(u));
      };
      std::sort(corners.begin(), corners.end(), [&](int a, int b) { return angle(a) < angle(b); });
      if (side == 0) std::reverse(corners.begin(), corners.end());  // seen from -axis
      std::copy(corners.begin(), corners.end(), faces[f++].begin());
    }
  return faces;
}

CellCase Triangulate(int mask, const std::array<std::array<int, 4>, 6>& faces) {
  auto inside = [mask](int c) { return ((mask >> c) & 1) != 0; };
  // next[e]: the segment that starts where the surface crosses edge e ends at edge next[e].
  int next[12];
  std::fill(std::begin(next), std::end(next), -1);
  for (const std::array<int, 4>& q : faces)
    for (int i = 0; i < 4; ++i) {
      const int before = q[(i + 3) % 4];
      if (!inside(q[i]) || inside(before)) continue;  // not the first corner of an inside run
      int last = i;
      while (inside(q[(last + 1) % 4])) last = (last + 1) % 4;
      next[EdgeOf(before, q[i])] = EdgeOf(q[last], q[(last + 1) % 4]);
    }
  CellCase out;
  bool used[12] = {};
  for (int start = 0; start < 12; ++start) {
    if (next[start] < 0 || used[start]) continue;
    std::vector<int> loop;
    for (int e = start; !used[e]; e = next[e]) {
      used[e] = true;
      loop.push_back(e);
    }
    for (size_t k = 1; k + 1 < loop.size(); ++k) {
      int8_t* t = out.triangles[out.count++];
      // Walked this way (each inside run cut from the edge entering it to the edge leaving it,
      // faces counter-clockwise seen from outside the cell), the loop runs counter-clockwise
      // seen from the positive side.
      t[0] = static_cast<int8_t>(loop[0]);
      t[1] = static_cast<int8_t>(loop[k]);
      t[2] = static_cast<int8_t>(loop[k + 1]);
    }
  }
  return out;
}

}  // namespace

const std::array<CellCase, 256>& MarchingCubesCases() {
  static const std::array<CellCase, 256> cases = [] {
    std::array<CellCase, 256> table{};
    const auto faces = Faces();
    for (int mask = 0; mask < 256; ++mask) table[mask] = Triangulate(mask, faces);
    return table;
  }();
  return cases;
}

}  // namespace sightline::core
