#pragma once
// Stanford PLY output of a triangle mesh, readable by MeshLab, CloudCompare and Open3D.
#include <iosfwd>

#include "core/triangle_mesh.hpp"

namespace sightline::core {

enum class PlyFormat {
  kBinaryLittleEndian,  // compact; the default for maps
  kAscii,               // for small meshes, diffs and eyes
};

// Writes `mesh` (vertices in metres, in whatever frame the mesh is in): "float x y z", plus
// "float nx ny nz" when mesh.HasNormals(), and faces as "list uchar int vertex_indices".
// The stream should be opened in binary mode for kBinaryLittleEndian. Returns out.good().
bool WritePly(std::ostream& out, const TriangleMesh& mesh,
              PlyFormat format = PlyFormat::kBinaryLittleEndian);

}  // namespace sightline::core
