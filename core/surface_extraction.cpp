#include "core/surface_extraction.hpp"

#include <algorithm>
#include <cmath>
#include <unordered_set>

#include "core/marching_cubes_table.hpp"

namespace sightline::core {
namespace {

constexpr int kSide = 8;          // voxels per block edge (TsdfVolume's blocks)
constexpr int kGrid = kSide + 3;  // a block's voxels with one before and two after, per axis
constexpr int kCoordBits = 20;    // per voxel coordinate in a key: +-2^19 voxels
constexpr int64_t kCoordBias = int64_t{1} << (kCoordBits - 1);
// Blocks beyond this are not meshed: their voxel coordinates would not fit a key.
constexpr int kMaxBlock = static_cast<int>(kCoordBias / kSide) - 2;

uint64_t BlockKey(int bx, int by, int bz) {
  return (static_cast<uint64_t>(bx + kMaxBlock + 2) << 42) |
         (static_cast<uint64_t>(by + kMaxBlock + 2) << 21) |
         static_cast<uint64_t>(bz + kMaxBlock + 2);
}

// A voxel edge: its first voxel's global coordinates and the axis it runs along.
uint64_t EdgeKey(int64_t x, int64_t y, int64_t z, int axis) {
  return (static_cast<uint64_t>(x + kCoordBias) << (2 * kCoordBits + 2)) |
         (static_cast<uint64_t>(y + kCoordBias) << (kCoordBits + 2)) |
         (static_cast<uint64_t>(z + kCoordBias) << 2) | static_cast<uint64_t>(axis);
}

bool Meshable(int bx, int by, int bz) {
  return std::abs(bx) <= kMaxBlock && std::abs(by) <= kMaxBlock && std::abs(bz) <= kMaxBlock;
}

// One block's voxels and their neighbours', index -1 .. 9 per axis; NaN where the voxel is
// missing or observed too rarely.
struct Neighbourhood {
  float d[kGrid * kGrid * kGrid];
  static int Index(int i, int j, int k) { return ((k + 1) * kGrid + (j + 1)) * kGrid + (i + 1); }
  float At(int i, int j, int k) const { return d[Index(i, j, k)]; }
};

void Gather(const TsdfVolume& map, int bx, int by, int bz, float min_weight, Neighbourhood* out) {
  const float nan = std::nanf("");
  for (int oz = -1; oz <= 1; ++oz)
    for (int oy = -1; oy <= 1; ++oy)
      for (int ox = -1; ox <= 1; ++ox) {
        const TsdfVolume::BlockVoxels block = map.FindBlock(bx + ox, by + oy, bz + oz);
        // The part of this neighbour inside the -1 .. 9 window.
        const int lo[3] = {ox < 0 ? kSide - 1 : 0, oy < 0 ? kSide - 1 : 0, oz < 0 ? kSide - 1 : 0};
        const int hi[3] = {ox > 0 ? 2 : kSide, oy > 0 ? 2 : kSide, oz > 0 ? 2 : kSide};
        for (int k = lo[2]; k < hi[2]; ++k)
          for (int j = lo[1]; j < hi[1]; ++j)
            for (int i = lo[0]; i < hi[0]; ++i) {
              const int v = (k * kSide + j) * kSide + i;
              const bool seen = block.tsdf && block.weight[v] >= min_weight;
              out->d[Neighbourhood::Index(ox * kSide + i, oy * kSide + j, oz * kSide + k)] =
                  seen ? block.tsdf[v] : nan;
            }
      }
}

// The distance's gradient at voxel (i, j, k) of the window (0 .. 8 per axis), by central
// differences, one-sided where a neighbour is missing.
Eigen::Vector3f Gradient(const Neighbourhood& n, int i, int j, int k) {
  Eigen::Vector3f g;
  const int step[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const float centre = n.At(i, j, k);
  for (int a = 0; a < 3; ++a) {
    const float after = n.At(i + step[a][0], j + step[a][1], k + step[a][2]);
    const float before = n.At(i - step[a][0], j - step[a][1], k - step[a][2]);
    if (!std::isnan(after) && !std::isnan(before))
      g[a] = 0.5f * (after - before);
    else if (!std::isnan(after))
      g[a] = after - centre;
    else if (!std::isnan(before))
      g[a] = centre - before;
    else
      g[a] = 0;
  }
  return g;
}

}  // namespace

SurfaceExtractor::SurfaceExtractor(const TsdfConfig& tsdf, const FusedSurfaceConfig& config)
    : voxel_m_(static_cast<float>(tsdf.voxel_m)), config_(config) {}

SurfacePiece SurfaceExtractor::MeshBlock(const TsdfVolume& map, int bx, int by, int bz) const {
  SurfacePiece piece;
  piece.block = BlockKey(bx, by, bz);
  static thread_local Neighbourhood n;
  Gather(map, bx, by, bz, config_.min_weight, &n);
  const std::array<CellCase, 256>& cases = MarchingCubesCases();
  std::unordered_map<uint64_t, int> vertex_of;  // edge key -> index in this piece
  const int64_t gx0 = int64_t{bx} * kSide, gy0 = int64_t{by} * kSide, gz0 = int64_t{bz} * kSide;
  for (int k = 0; k < kSide; ++k)
    for (int j = 0; j < kSide; ++j)
      for (int i = 0; i < kSide; ++i) {
        float corner[8];
        int mask = 0;
        bool complete = true;
        for (int c = 0; c < 8 && complete; ++c) {
          corner[c] = n.At(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
          complete = !std::isnan(corner[c]);
          if (corner[c] < 0) mask |= 1 << c;
        }
        if (!complete || mask == 0 || mask == 255) continue;
        const CellCase& cell = cases[mask];
        int local[12];
        for (int e = 0; e < 12; ++e) local[e] = -1;
        for (int t = 0; t < cell.count; ++t) {
          int v[3];
          for (int m = 0; m < 3; ++m) {
            const int e = cell.triangles[t][m];
            if (local[e] < 0) {
              const int a = kCellEdges[e][0], b = kCellEdges[e][1];
              const int ai = i + (a & 1), aj = j + ((a >> 1) & 1), ak = k + ((a >> 2) & 1);
              const uint64_t key = EdgeKey(gx0 + ai, gy0 + aj, gz0 + ak, kCellEdgeAxis[e]);
              const auto [it, added] =
                  vertex_of.try_emplace(key, static_cast<int>(piece.edges.size()));
              if (added) {
                const float s = corner[a] / (corner[a] - corner[b]);  // a and b differ in sign
                Eigen::Vector3f p(static_cast<float>(gx0 + ai), static_cast<float>(gy0 + aj),
                                  static_cast<float>(gz0 + ak));
                p[kCellEdgeAxis[e]] += s;
                piece.edges.push_back(key);
                piece.positions.push_back((p + Eigen::Vector3f::Constant(0.5f)) * voxel_m_);
                const int bi = i + (b & 1), bj = j + ((b >> 1) & 1), bk = k + ((b >> 2) & 1);
                const Eigen::Vector3f g =
                    (1 - s) * Gradient(n, ai, aj, ak) + s * Gradient(n, bi, bj, bk);
                const float norm = g.norm();
                piece.normals.push_back(norm > 0 ? Eigen::Vector3f(g / norm)
                                                 : Eigen::Vector3f::Zero());
              }
              local[e] = it->second;
            }
            v[m] = local[e];
          }
          if (v[0] != v[1] && v[1] != v[2] && v[0] != v[2])
            piece.triangles.emplace_back(v[0], v[1], v[2]);
        }
      }
  return piece;
}

SurfaceUpdate SurfaceExtractor::Update(const TsdfVolume& map) {
  const std::vector<TsdfVolume::BlockStamp> blocks = map.BlockStamps();
  const bool first = stamps_.empty() && pieces_.empty();
  // A block's piece reads its 26 neighbours (cells reach one voxel on, gradients one more), so
  // each changed or dropped block makes its neighbours due as well.
  std::unordered_set<uint64_t> present, due;
  std::vector<std::array<int, 3>> changed;
  for (const TsdfVolume::BlockStamp& b : blocks) {
    if (!Meshable(b.x, b.y, b.z)) continue;
    const uint64_t key = BlockKey(b.x, b.y, b.z);
    present.insert(key);
    const auto it = stamps_.find(key);
    if (it == stamps_.end() || it->second != b.stamp) changed.push_back({b.x, b.y, b.z});
    stamps_[key] = b.stamp;
  }
  SurfaceUpdate update;
  for (auto it = stamps_.begin(); it != stamps_.end();) {
    if (present.count(it->first)) {
      ++it;
      continue;
    }
    const uint64_t key = it->first;
    it = stamps_.erase(it);
    if (config_.keep_dropped_blocks) continue;  // its piece stays as it was
    if (pieces_.erase(key)) update.removed.push_back(key);
    const int x = static_cast<int>(key >> 42) - kMaxBlock - 2;
    const int y = static_cast<int>((key >> 21) & ((1u << 21) - 1)) - kMaxBlock - 2;
    const int z = static_cast<int>(key & ((1u << 21) - 1)) - kMaxBlock - 2;
    changed.push_back({x, y, z});
  }
  for (const std::array<int, 3>& c : changed)
    for (int oz = -1; oz <= 1; ++oz)
      for (int oy = -1; oy <= 1; ++oy)
        for (int ox = -1; ox <= 1; ++ox) {
          const uint64_t key = BlockKey(c[0] + ox, c[1] + oy, c[2] + oz);
          if (present.count(key)) due.insert(key);
        }
  for (const TsdfVolume::BlockStamp& b : blocks) {
    if (!Meshable(b.x, b.y, b.z)) continue;
    const uint64_t key = BlockKey(b.x, b.y, b.z);
    if (!due.count(key)) continue;
    SurfacePiece piece = MeshBlock(map, b.x, b.y, b.z);
    ++update.meshed;
    if (piece.triangles.empty()) {
      if (pieces_.erase(key) || first) update.removed.push_back(key);
      continue;
    }
    auto existing = pieces_.find(key);
    if (existing != pieces_.end() && existing->second.positions == piece.positions &&
        existing->second.triangles == piece.triangles && existing->second.normals == piece.normals)
      continue;  // meshed again, the same
    pieces_[key] = std::move(piece);
    update.changed.push_back(key);
  }
  std::sort(update.changed.begin(), update.changed.end());
  std::sort(update.removed.begin(), update.removed.end());
  return update;
}

const SurfacePiece* SurfaceExtractor::Piece(uint64_t block) const {
  const auto it = pieces_.find(block);
  return it == pieces_.end() ? nullptr : &it->second;
}

TriangleMesh SurfaceExtractor::Mesh() const {
  std::vector<const SurfacePiece*> all;
  all.reserve(pieces_.size());
  for (const auto& entry : pieces_) all.push_back(&entry.second);
  return WeldPieces(std::move(all));
}

TriangleMesh WeldPieces(std::vector<const SurfacePiece*> pieces) {
  std::sort(pieces.begin(), pieces.end(),
            [](const SurfacePiece* a, const SurfacePiece* b) { return a->block < b->block; });
  TriangleMesh mesh;
  std::unordered_map<uint64_t, int> vertex_of;
  for (const SurfacePiece* piece : pieces) {
    std::vector<int> global(piece->edges.size());
    for (size_t v = 0; v < piece->edges.size(); ++v) {
      const auto [it, added] =
          vertex_of.try_emplace(piece->edges[v], static_cast<int>(mesh.vertices.size()));
      if (added) {
        mesh.vertices.push_back(piece->positions[v]);
        mesh.normals.push_back(piece->normals[v]);
      }
      global[v] = it->second;
    }
    for (const Eigen::Vector3i& t : piece->triangles)
      mesh.triangles.emplace_back(global[t[0]], global[t[1]], global[t[2]]);
  }
  return mesh;
}

Eigen::AlignedBox3f SurfacePiece::Bounds() const {
  Eigen::AlignedBox3f box;
  for (const Eigen::Vector3f& p : positions) box.extend(p);
  return box;
}

TriangleMesh ExtractSurface(const TsdfVolume& map, const FusedSurfaceConfig& config) {
  SurfaceExtractor extractor(map.config(), config);
  extractor.Update(map);
  return extractor.Mesh();
}

}  // namespace sightline::core
