#pragma once
// The fused surface of a TSDF map: marching cubes over its blocks (core/marching_cubes_table.hpp)
// at the zero crossing of the distance, one vertex per crossed voxel edge shared by every cell
// and block that meets it, with normals from the distance's gradient.
//
// Incremental: SurfaceExtractor keeps each block's piece and meshes again only the blocks that
// changed since its last update, and those whose cells or gradients reach into them.
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "core/triangle_mesh.hpp"
#include "core/tsdf_volume.hpp"

namespace sightline::core {

struct FusedSurfaceConfig {
  // Voxels observed fewer times than this are left out, with every cell that touches them: one
  // frame's noise and the fringes of the truncation band. Weights grow by one per frame.
  float min_weight = 3.0f;
  // A block the map dropped keeps its piece (a tracker's map forgets what it left long ago,
  // TsdfConfig::max_blocks, while the surface should not); false: its piece goes too.
  bool keep_dropped_blocks = false;
};

// One block's part of the surface: the cells whose first corner lies in the block.
struct SurfacePiece {
  uint64_t block = 0;                      // SurfaceExtractor's block key
  std::vector<uint64_t> edges;             // of each vertex: the voxel edge it lies on, for welding
  std::vector<Eigen::Vector3f> positions;  // world, m
  std::vector<Eigen::Vector3f> normals;
  std::vector<Eigen::Vector3i> triangles;  // into this piece's vertices
  Eigen::AlignedBox3f Bounds() const;
};

// What an update changed: pieces meshed anew (and not empty), and pieces that went away. The
// first update of an extractor neither seeded nor updated before also lists in `removed` the
// map's blocks without surface, so that pieces stored by an earlier extractor that could not be
// seeded go where they no longer hold.
struct SurfaceUpdate {
  std::vector<uint64_t> changed;
  std::vector<uint64_t> removed;
  int meshed = 0;  // blocks meshed
};

class SurfaceExtractor {
 public:
  SurfaceExtractor(const TsdfConfig& tsdf, const FusedSurfaceConfig& config);

  // Meshes again what changed in `map` since the last update (everything the first time), and
  // forgets blocks the map dropped (unless keep_dropped_blocks).
  SurfaceUpdate Update(const TsdfVolume& map);
  // Before the first Update: the pieces an earlier extractor of the same map left (a restarted
  // server's, from its store). The first Update then reports only what differs from them.
  void Seed(std::vector<SurfacePiece> pieces);
  const SurfacePiece* Piece(uint64_t block) const;
  // The surface: vertices welded across blocks, no duplicates.
  TriangleMesh Mesh() const;

 private:
  SurfacePiece MeshBlock(const TsdfVolume& map, int bx, int by, int bz) const;

  float voxel_m_;
  FusedSurfaceConfig config_;
  std::unordered_map<uint64_t, uint32_t> stamps_;      // block key -> stamp when last meshed
  std::unordered_map<uint64_t, SurfacePiece> pieces_;  // block key -> its piece (non-empty only)
};

// Pieces welded into one mesh by their edges (a vertex two pieces share appears once), in
// ascending block order, so that the same pieces give the same mesh.
TriangleMesh WeldPieces(std::vector<const SurfacePiece*> pieces);

// The whole surface at once.
TriangleMesh ExtractSurface(const TsdfVolume& map, const FusedSurfaceConfig& config = {});

}  // namespace sightline::core
