// The fused surface (core/surface_extraction.hpp) of maps filled with analytic signed distances:
// where its vertices lie, whether it is closed and consistently oriented, whether block borders
// duplicate vertices, and whether an incremental update gives what a fresh extraction gives.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <set>
#include <tuple>

#include "core/marching_cubes_table.hpp"
#include "core/surface_extraction.hpp"

namespace sightline::core {
namespace {

constexpr double kVoxel = 0.015;
constexpr double kTrunc = 0.06;
using Sdf = std::function<double(const Eigen::Vector3d&)>;

TsdfConfig Config() {
  TsdfConfig c;
  c.voxel_m = kVoxel;
  c.truncation_m = kTrunc;
  return c;
}

// A map holding `sdf` in every block of the box lo..hi (block coordinates) that the truncation
// band reaches, weight `weight(x)` per voxel, every block stamped `stamp`.
TsdfState FillState(const Sdf& sdf, const Eigen::Vector3i& lo, const Eigen::Vector3i& hi,
                    const std::function<float(const Eigen::Vector3d&)>& weight,
                    uint32_t stamp = 1) {
  TsdfState state;
  state.integrations = stamp;
  const double block_m = 8 * kVoxel;
  for (int bz = lo.z(); bz <= hi.z(); ++bz)
    for (int by = lo.y(); by <= hi.y(); ++by)
      for (int bx = lo.x(); bx <= hi.x(); ++bx) {
        const Eigen::Vector3d centre =
            (Eigen::Vector3d(bx, by, bz) + Eigen::Vector3d::Constant(0.5)) * block_m;
        if (std::abs(sdf(centre)) > kTrunc + block_m) continue;  // only near the surface
        state.block_coords.insert(state.block_coords.end(), {bx, by, bz});
        state.stamps.push_back(stamp);
        for (int k = 0; k < 8; ++k)
          for (int j = 0; j < 8; ++j)
            for (int i = 0; i < 8; ++i) {
              const Eigen::Vector3d x = (Eigen::Vector3d(8 * bx + i, 8 * by + j, 8 * bz + k) +
                                         Eigen::Vector3d::Constant(0.5)) *
                                        kVoxel;
              state.tsdf.push_back(static_cast<float>(std::clamp(sdf(x) / kTrunc, -1.0, 1.0)));
              state.weight.push_back(weight(x));
            }
      }
  return state;
}

TsdfVolume Map(const TsdfState& state) {
  TsdfVolume map(Config());
  EXPECT_TRUE(map.SetState(state));
  return map;
}

float Seen(const Eigen::Vector3d&) { return 10.0f; }

const Eigen::Vector3d kCentre(0.051, -0.023, 0.907);
constexpr double kRadius = 0.3;
double Sphere(const Eigen::Vector3d& x) { return (x - kCentre).norm() - kRadius; }

// Every undirected edge in exactly two triangles, each direction once: closed and consistently
// oriented. Returns the number of edges (0 when the check fails).
size_t ClosedOrientedEdges(const TriangleMesh& mesh) {
  std::map<std::pair<int, int>, int> directed;
  for (const Eigen::Vector3i& t : mesh.triangles)
    for (int k = 0; k < 3; ++k) ++directed[{t[k], t[(k + 1) % 3]}];
  for (const auto& [edge, count] : directed) {
    if (count != 1) return 0;
    const auto back = directed.find({edge.second, edge.first});
    if (back == directed.end() || back->second != 1) return 0;
  }
  return directed.size() / 2;
}

size_t DistinctPositions(const TriangleMesh& mesh) {
  std::set<std::tuple<float, float, float>> seen;
  for (const Eigen::Vector3f& v : mesh.vertices) seen.insert({v.x(), v.y(), v.z()});
  return seen.size();
}

TEST(MarchingCubesTable, EveryCaseIsClosedAroundItsInsideCorners) {
  const auto& cases = MarchingCubesCases();
  EXPECT_EQ(cases[0].count, 0);
  EXPECT_EQ(cases[255].count, 0);
  EXPECT_EQ(cases[1].count, 1);   // one corner cut off
  EXPECT_EQ(cases[3].count, 2);   // an edge: a quad
  EXPECT_EQ(cases[15].count, 2);  // a face: a quad
  for (int mask = 1; mask < 255; ++mask) {
    // Each crossed edge (corners of different sides) is used, and no other.
    std::set<int> used;
    for (int t = 0; t < cases[mask].count; ++t)
      for (int m = 0; m < 3; ++m) used.insert(cases[mask].triangles[t][m]);
    for (int e = 0; e < 12; ++e) {
      const bool crossed = ((mask >> kCellEdges[e][0]) & 1) != ((mask >> kCellEdges[e][1]) & 1);
      EXPECT_EQ(used.count(e) == 1, crossed) << "mask " << mask << " edge " << e;
    }
  }
}

TEST(SurfaceExtraction, SphereIsClosedOnTheTrueSurfaceWithOutwardNormals) {
  const TsdfVolume map =
      Map(FillState(Sphere, Eigen::Vector3i(-4, -5, 4), Eigen::Vector3i(4, 4, 12), Seen));
  const TriangleMesh mesh = ExtractSurface(map);
  ASSERT_GT(mesh.triangles.size(), 1000u);
  ASSERT_TRUE(mesh.HasNormals());
  double worst = 0, sum = 0;
  for (size_t v = 0; v < mesh.vertices.size(); ++v) {
    const Eigen::Vector3d p = mesh.vertices[v].cast<double>();
    const double error = std::abs(Sphere(p));
    worst = std::max(worst, error);
    sum += error;
    const Eigen::Vector3d radial = (p - kCentre).normalized();
    EXPECT_GT(mesh.normals[v].cast<double>().dot(radial), 0.99) << v;
  }
  EXPECT_LT(worst, 0.05 * kVoxel);
  EXPECT_LT(sum / static_cast<double>(mesh.vertices.size()), 0.02 * kVoxel);
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Eigen::Vector3f a = mesh.vertices[t[0]], b = mesh.vertices[t[1]], c = mesh.vertices[t[2]];
    const Eigen::Vector3d face = (b - a).cross(c - a).cast<double>();
    EXPECT_GT(face.dot(((a + b + c) / 3).cast<double>() - kCentre), 0) << "front faces outward";
  }
  const size_t edges = ClosedOrientedEdges(mesh);
  ASSERT_GT(edges, 0u) << "not closed, or not consistently oriented";
  // A sphere's Euler characteristic: V - E + F = 2.
  EXPECT_EQ(static_cast<long>(mesh.vertices.size()) - static_cast<long>(edges) +
                static_cast<long>(mesh.triangles.size()),
            2);
  EXPECT_EQ(DistinctPositions(mesh), mesh.vertices.size()) << "a vertex twice (block borders)";
}

TEST(SurfaceExtraction, SlantedPlaneAcrossManyBlocksHasNoDuplicateVertices) {
  const Eigen::Vector3d normal = Eigen::Vector3d(0.3, -0.2, 1.0).normalized();
  const Sdf plane = [&](const Eigen::Vector3d& x) { return normal.dot(x) - 1.0; };
  const TsdfVolume map =
      Map(FillState(plane, Eigen::Vector3i(-6, -6, 4), Eigen::Vector3i(5, 5, 12), Seen));
  const TriangleMesh mesh = ExtractSurface(map);
  ASSERT_GT(mesh.triangles.size(), 1000u);
  for (size_t v = 0; v < mesh.vertices.size(); ++v) {
    EXPECT_LT(std::abs(plane(mesh.vertices[v].cast<double>())), 1e-3 * kVoxel) << v;
    EXPECT_GT(mesh.normals[v].cast<double>().dot(normal), 0.999) << v;
  }
  EXPECT_EQ(DistinctPositions(mesh), mesh.vertices.size());
}

TEST(SurfaceExtraction, BoxCornerStaysNearTheBox) {
  const Eigen::Vector3d corner(0.02, 0.03, 1.01);
  // The exact distance to the solid octant x <= corner.x, y <= corner.y, z >= corner.z.
  const Sdf box = [&](const Eigen::Vector3d& x) {
    const Eigen::Vector3d q(x.x() - corner.x(), x.y() - corner.y(), corner.z() - x.z());
    return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
  };
  const TsdfVolume map =
      Map(FillState(box, Eigen::Vector3i(-3, -3, 6), Eigen::Vector3i(3, 3, 11), Seen));
  const TriangleMesh mesh = ExtractSurface(map);
  ASSERT_GT(mesh.triangles.size(), 500u);
  double worst = 0;
  for (const Eigen::Vector3f& v : mesh.vertices)
    worst = std::max(worst, std::abs(box(v.cast<double>())));
  // Cells that straddle the corner's edges cut them; away from them the faces are exact.
  EXPECT_LT(worst, 0.3 * kVoxel);
  EXPECT_EQ(DistinctPositions(mesh), mesh.vertices.size());
}

TEST(SurfaceExtraction, VoxelsSeenTooRarelyAreLeftOut) {
  // The half of the sphere with x > centre.x seen twice: below the default threshold of 3.
  const auto weight = [](const Eigen::Vector3d& x) { return x.x() > kCentre.x() ? 2.0f : 10.0f; };
  const TsdfVolume map =
      Map(FillState(Sphere, Eigen::Vector3i(-4, -5, 4), Eigen::Vector3i(4, 4, 12), weight));
  const TriangleMesh mesh = ExtractSurface(map);
  ASSERT_GT(mesh.triangles.size(), 500u);
  for (const Eigen::Vector3f& v : mesh.vertices) EXPECT_LE(v.x(), kCentre.x() + 1e-6);
  FusedSurfaceConfig all;
  all.min_weight = 1;
  EXPECT_GT(ExtractSurface(map, all).triangles.size(), mesh.triangles.size() * 3 / 2);
}

TEST(SurfaceExtraction, AnUpdateMeshesOnlyWhatChangedAndMatchesAFreshExtraction) {
  const Eigen::Vector3i lo(-4, -5, 4), hi(4, 4, 12);
  TsdfVolume map = Map(FillState(Sphere, lo, hi, Seen));
  SurfaceExtractor extractor(Config(), FusedSurfaceConfig{});
  const int first = extractor.Update(map).meshed;
  EXPECT_EQ(first, static_cast<int>(map.block_count()));
  EXPECT_EQ(extractor.Update(map).meshed, 0) << "nothing changed";
  // A bump on the sphere inside one block, stamped by a second integration.
  TsdfState state = map.State();
  const Eigen::Vector3d bump = kCentre + Eigen::Vector3d(0, 0, -kRadius);
  const Sdf bumped = [&](const Eigen::Vector3d& x) {
    return std::min(Sphere(x), (x - bump).norm() - 0.02);
  };
  const TsdfState fresh = FillState(bumped, lo, hi, Seen);
  ASSERT_EQ(fresh.stamps.size(), state.stamps.size());
  state.integrations = 2;
  int changed_blocks = 0;
  for (size_t b = 0; b < state.stamps.size(); ++b) {
    const auto from = state.tsdf.begin() + static_cast<long>(b * 512);
    if (!std::equal(from, from + 512, fresh.tsdf.begin() + static_cast<long>(b * 512))) {
      std::copy_n(fresh.tsdf.begin() + static_cast<long>(b * 512), 512, from);
      state.stamps[b] = 2;
      ++changed_blocks;
    }
  }
  ASSERT_GE(changed_blocks, 1);
  ASSERT_TRUE(map.SetState(state));
  const SurfaceUpdate update = extractor.Update(map);
  const int again = update.meshed;
  EXPECT_GT(update.changed.size(), 0u);
  EXPECT_LT(update.changed.size(), static_cast<size_t>(again) + 1);
  EXPECT_GT(again, 0);
  EXPECT_LE(again, 8 * changed_blocks);  // a block and the 7 before it
  EXPECT_LT(again, first / 4);
  const TriangleMesh incremental = extractor.Mesh();
  const TriangleMesh whole = ExtractSurface(map);
  ASSERT_EQ(incremental.vertices.size(), whole.vertices.size());
  ASSERT_EQ(incremental.triangles.size(), whole.triangles.size());
  for (size_t v = 0; v < whole.vertices.size(); ++v)
    EXPECT_EQ(incremental.vertices[v], whole.vertices[v]) << v;
  EXPECT_GT(ClosedOrientedEdges(incremental), 0u);
}

}  // namespace
}  // namespace sightline::core
