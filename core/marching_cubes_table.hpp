#pragma once
// The marching-cubes case table (Lorensen & Cline 1987), derived at start-up rather than typed
// in: for each of the 256 ways a cell's 8 corners can lie inside (negative distance) or outside,
// the triangles that separate them, as triples of cell edges.
//
// Each cell face is cut on its own, by a rule that depends only on that face's 4 corners: every
// run of inside corners is cut off by one segment. So on a face with two diagonal inside corners
// (the ambiguous case) both neighbouring cells cut it the same way, and the surface has no holes
// between cells. The segments of the 6 faces chain into closed loops, each fanned into triangles
// whose front faces the outside (counter-clockwise seen from the positive side).
#include <array>
#include <cstdint>

namespace sightline::core {

// Corner c of a cell sits at offset (c & 1, (c >> 1) & 1, (c >> 2) & 1) from its first corner.
// Edge e joins corners kCellEdges[e][0] and kCellEdges[e][1], along axis kCellEdgeAxis[e].
inline constexpr int kCellEdges[12][2] = {{0, 1}, {2, 3}, {4, 5}, {6, 7}, {0, 2}, {1, 3},
                                          {4, 6}, {5, 7}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
inline constexpr int kCellEdgeAxis[12] = {0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2};

struct CellCase {
  int8_t triangles[12][3];  // edge indices
  int8_t count = 0;         // triangles used
};

// Indexed by the inside mask: bit c set when corner c is inside.
const std::array<CellCase, 256>& MarchingCubesCases();

}  // namespace sightline::core
