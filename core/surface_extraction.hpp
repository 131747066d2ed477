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
};

class SurfaceExtractor {
 public:
  SurfaceExtractor(const TsdfConfig& tsdf, const FusedSurfaceConfig& config);

  // Meshes again what changed in `map` since the last update (everything the first time), and
  // forgets blocks the map dropped. Returns the number of blocks meshed.
  int Update(const TsdfVolume& map);
  // The surface: vertices welded across blocks, no duplicates.
  TriangleMesh Mesh() const;

 private:
  struct Piece {
    std::vector<uint64_t> keys;  // of each vertex: its voxel edge (EdgeKey)
    std::vector<Eigen::Vector3f> positions;
    std::vector<Eigen::Vector3f> normals;
    std::vector<Eigen::Vector3i> triangles;  // into this piece's vertices
  };
  Piece MeshBlock(const TsdfVolume& map, int bx, int by, int bz) const;

  float voxel_m_;
  FusedSurfaceConfig config_;
  std::unordered_map<uint64_t, uint32_t> stamps_;  // block key -> stamp when last meshed
  std::unordered_map<uint64_t, Piece> pieces_;     // block key -> its piece (non-empty only)
};

// The whole surface at once.
TriangleMesh ExtractSurface(const TsdfVolume& map, const FusedSurfaceConfig& config = {});

}  // namespace sightline::core
