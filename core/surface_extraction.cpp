#include "core/surface_extraction.hpp"

#include <algorithm>
#include <cmath>
#include <unordered_set>

#include "core/marching_cubes_table.hpp"

namespace sightline::core {
namespace {

constexpr int kSide = 8;          // voxels per block edge (TsdfVolume's blocks)
constexpr int kGrid = kSide + 2;  // a block's voxels and the next block's first two, per axis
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

// One block's voxels and the first two of each following neighbour's, index 0 .. 9 per axis:
// all that the block's cells (corners up to 8) and their vertices' normals (forward differences
// up to 9) read. So a block's piece depends on itself and its 7 neighbours at +x, +y, +z only.
// NaN where the voxel is missing or observed too rarely.
struct Neighbourhood {
  float d[kGrid * kGrid * kGrid];
  static int Index(int i, int j, int k) { return (k * kGrid + j) * kGrid + i; }
  float At(int i, int j, int k) const { return d[Index(i, j, k)]; }
};

void Gather(const TsdfVolume& map, int bx, int by, int bz, float min_weight, Neighbourhood* out) {
  const float nan = std::nanf("");
  for (int oz = 0; oz <= 1; ++oz)
    for (int oy = 0; oy <= 1; ++oy)
      for (int ox = 0; ox <= 1; ++ox) {
        const TsdfVolume::BlockVoxels block = map.FindBlock(bx + ox, by + oy, bz + oz);
        // The part of this neighbour inside the 0 .. 9 window.
        const int hi[3] = {ox ? 2 : kSide, oy ? 2 : kSide, oz ? 2 : kSide};
        for (int k = 0; k < hi[2]; ++k)
          for (int j = 0; j < hi[1]; ++j)
            for (int i = 0; i < hi[0]; ++i) {
              const int v = (k * kSide + j) * kSide + i;
              const bool seen = block.tsdf && block.weight[v] >= min_weight;
              out->d[Neighbourhood::Index(ox * kSide + i, oy * kSide + j, oz * kSide + k)] =
                  seen ? block.tsdf[v] : nan;
            }
      }
}

// The distance's gradient at the crossing a fraction s along the edge from corner a to corner
// b (b = a + 1 along `axis`; both observed): along the edge the difference of its ends, across
// it the forward differences at both ends blended by s (backward at the surface's rim, one end's
// where the other's are missing). It reads only the block's window, so a block's piece depends
// on the 8 blocks of the window alone.
Eigen::Vector3f EdgeGradient(const Neighbourhood& n, const int a[3], int axis, float s) {
  int b[3] = {a[0], a[1], a[2]};
  ++b[axis];
  const float fa = n.At(a[0], a[1], a[2]), fb = n.At(b[0], b[1], b[2]);
  Eigen::Vector3f g;
  g[axis] = fb - fa;
  for (int other = 0; other < 3; ++other) {
    if (other == axis) continue;
    int an[3] = {a[0], a[1], a[2]}, bn[3] = {b[0], b[1], b[2]};
    ++an[other];
    ++bn[other];
    // Forward differences; backward ones where the next voxel is missing and the one before
    // lies in the window (the surface's rim).
    const auto difference = [&](const int at[3], const int next[3], float f) {
      const float forward = n.At(next[0], next[1], next[2]) - f;
      if (!std::isnan(forward) || at[other] == 0) return forward;
      int before[3] = {at[0], at[1], at[2]};
      --before[other];
      return f - n.At(before[0], before[1], before[2]);
    };
    const float da = difference(a, an, fa), db = difference(b, bn, fb);
    if (!std::isnan(da) && !std::isnan(db))
      g[other] = (1 - s) * da + s * db;
    else if (!std::isnan(da))
      g[other] = da;
    else if (!std::isnan(db))
      g[other] = db;
    else
      g[other] = 0;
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
  // Most blocks of a truncation band hold no crossing: both signs among the cells' corners
  // (0 .. 8 per axis) or no surface.
  bool negative = false, positive = false;
  for (int k = 0; k <= kSide && !(negative && positive); ++k)
    for (int j = 0; j <= kSide; ++j)
      for (int i = 0; i <= kSide; ++i) {
        const float d = n.At(i, j, k);
        negative |= d < 0;
        positive |= d >= 0;
      }
  if (!negative || !positive) return piece;
  const std::array<CellCase, 256>& cases = MarchingCubesCases();
  // Each window edge's vertex in this piece, by (lower corner, axis); -1: none yet.
  static thread_local int vertex_of[(kSide + 1) * (kSide + 1) * (kSide + 1) * 3];
  std::fill(std::begin(vertex_of), std::end(vertex_of), -1);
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
              int& slot =
                  vertex_of[((ak * (kSide + 1) + aj) * (kSide + 1) + ai) * 3 + kCellEdgeAxis[e]];
              if (slot < 0) {
                slot = static_cast<int>(piece.edges.size());
                const uint64_t key = EdgeKey(gx0 + ai, gy0 + aj, gz0 + ak, kCellEdgeAxis[e]);
                const float s = corner[a] / (corner[a] - corner[b]);  // a and b differ in sign
                Eigen::Vector3f p(static_cast<float>(gx0 + ai), static_cast<float>(gy0 + aj),
                                  static_cast<float>(gz0 + ak));
                p[kCellEdgeAxis[e]] += s;
                piece.edges.push_back(key);
                piece.positions.push_back((p + Eigen::Vector3f::Constant(0.5f)) * voxel_m_);
                const int at[3] = {ai, aj, ak};
                const Eigen::Vector3f g = EdgeGradient(n, at, kCellEdgeAxis[e], s);
                const float norm = g.norm();
                piece.normals.push_back(norm > 0 ? Eigen::Vector3f(g / norm)
                                                 : Eigen::Vector3f::Zero());
              }
              local[e] = slot;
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
  // A block's piece reads its neighbours at +x, +y, +z (Neighbourhood), so each changed or
  // dropped block makes the 7 blocks before it due as well.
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
    for (int oz = -1; oz <= 0; ++oz)
      for (int oy = -1; oy <= 0; ++oy)
        for (int ox = -1; ox <= 0; ++ox) {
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

void SurfaceExtractor::Seed(std::vector<SurfacePiece> pieces) {
  for (SurfacePiece& piece : pieces) {
    const uint64_t block = piece.block;
    pieces_[block] = std::move(piece);
  }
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
