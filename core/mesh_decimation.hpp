#pragma once
// Map queries on meshes: crop to a box, and decimate by vertex clustering (vertices in one cell
// of a regular grid merge into their mean; triangles that collapse are dropped).
#include <Eigen/Geometry>

#include "core/triangle_mesh.hpp"

namespace sightline::core {

// The triangles with all three vertices inside `box`, with only the vertices they use.
TriangleMesh CropToBox(const TriangleMesh& mesh, const Eigen::AlignedBox3f& box);

// Clusters vertices on a grid of `cell_m` (> 0); normals are averaged and renormalised.
TriangleMesh DecimateByClustering(const TriangleMesh& mesh, float cell_m);

// The cell size that leaves about 1/factor of a grid mesh's triangles: sqrt(factor) times the
// mesh's mean edge length (a grid mesh's triangle count falls with the square of the cell).
float ClusterCellForFactor(const TriangleMesh& mesh, int factor);

}  // namespace sightline::core
