#include "server/map_mesh.hpp"

#include "core/mesh_decimation.hpp"

namespace sightline::server {
namespace {

core::TriangleMesh ToMesh(const MeshPiece& piece) {
  core::TriangleMesh mesh;
  const size_t n = piece.positions.size() / 3;
  mesh.vertices.reserve(n);
  for (size_t i = 0; i < n; ++i)
    mesh.vertices.emplace_back(piece.positions[3 * i], piece.positions[3 * i + 1],
                               piece.positions[3 * i + 2]);
  if (piece.normals.size() == piece.positions.size())
    for (size_t i = 0; i < n; ++i)
      mesh.normals.emplace_back(piece.normals[3 * i], piece.normals[3 * i + 1],
                                piece.normals[3 * i + 2]);
  for (size_t i = 0; i + 2 < piece.triangles.size(); i += 3)
    mesh.triangles.emplace_back(static_cast<int>(piece.triangles[i]),
                                static_cast<int>(piece.triangles[i + 1]),
                                static_cast<int>(piece.triangles[i + 2]));
  return mesh;
}

}  // namespace

v1::MeshKind ResolveMeshKind(v1::MeshKind requested, const v1::TrackerParameters& tracker) {
  if (requested != v1::MESH_KIND_UNSPECIFIED) return requested;
  return tracker.model() ? v1::MESH_KIND_FUSED : v1::MESH_KIND_KEYFRAMES;
}

std::string LoadMapMesh(const Store& store, int64_t session_id, v1::MeshKind kind,
                        const std::optional<Eigen::AlignedBox3f>& box, int decimate,
                        std::vector<core::TriangleMesh>* pieces) {
  pieces->clear();
  if (kind == v1::MESH_KIND_FUSED) {
    std::vector<core::SurfacePiece> stored;
    if (std::string error = store.LoadSurface(session_id, box, &stored); !error.empty())
      return error;
    std::vector<const core::SurfacePiece*> all;
    for (const core::SurfacePiece& piece : stored) all.push_back(&piece);
    core::TriangleMesh mesh = core::WeldPieces(std::move(all));
    if (box) mesh = core::CropToBox(mesh, *box);
    if (decimate > 1)
      mesh = core::DecimateByClustering(mesh, core::ClusterCellForFactor(mesh, decimate));
    if (!mesh.triangles.empty()) pieces->push_back(std::move(mesh));
    return "";
  }
  std::vector<MeshPiece> stored;
  if (std::string error = store.LoadMeshes(session_id, box, &stored); !error.empty()) return error;
  for (const MeshPiece& piece : stored) {
    core::TriangleMesh mesh = ToMesh(piece);
    if (box) mesh = core::CropToBox(mesh, *box);
    if (decimate > 1)
      mesh = core::DecimateByClustering(mesh, core::ClusterCellForFactor(mesh, decimate));
    if (!mesh.triangles.empty()) pieces->push_back(std::move(mesh));
  }
  return "";
}

}  // namespace sightline::server
