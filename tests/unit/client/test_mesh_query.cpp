#include <gtest/gtest.h>

#include "clients/client/mesh_query.hpp"

namespace sightline::client {
namespace {

TEST(ParseBox, ReadsSixNumbersInOrder) {
  const BoxParse parsed = ParseBox("-1,-2.5,0,1,2.5,+3e0");
  ASSERT_TRUE(parsed.ok()) << parsed.error;
  EXPECT_EQ(parsed.box.min_x(), -1);
  EXPECT_EQ(parsed.box.min_y(), -2.5);
  EXPECT_EQ(parsed.box.min_z(), 0);
  EXPECT_EQ(parsed.box.max_x(), 1);
  EXPECT_EQ(parsed.box.max_y(), 2.5);
  EXPECT_EQ(parsed.box.max_z(), 3);
}

TEST(ParseBox, RejectsWrongCountsAndNonNumbers) {
  for (const char* text : {"", "1,2,3", "1,2,3,4,5,6,7", "1,2,3,4,5,", ",1,2,3,4,5", "1,2,3,a,5,6",
                           "1,2,3,4,5,6 ", "1;2;3;4;5;6", "nan,0,0,1,1,1", "0,0,0,inf,1,1"}) {
    const BoxParse parsed = ParseBox(text);
    EXPECT_FALSE(parsed.ok()) << "'" << text << "' parsed";
    EXPECT_NE(parsed.error.find("six numbers"), std::string::npos) << parsed.error;
  }
}

TEST(ParseBox, NeedsEachMinimumBelowItsMaximum) {
  EXPECT_EQ(ParseBox("1,0,0,0,1,1").error, "x0 must be below x1 in '1,0,0,0,1,1'");
  EXPECT_EQ(ParseBox("0,0,0,1,0,1").error, "y0 must be below y1 in '0,0,0,1,0,1'");
  EXPECT_EQ(ParseBox("0,0,2,1,1,1").error, "z0 must be below z1 in '0,0,2,1,1,1'");
}

// A chunk of `triangles` triangles in a fan over triangles + 2 vertices at height z.
v1::MeshChunk FanChunk(uint32_t index, int triangles, float z, bool normals, bool last) {
  v1::MeshChunk chunk;
  chunk.set_chunk_index(index);
  chunk.set_last(last);
  for (int i = 0; i < triangles + 2; ++i) {
    chunk.add_positions(static_cast<float>(i));
    chunk.add_positions(static_cast<float>(i % 2));
    chunk.add_positions(z);
    if (normals) {
      chunk.add_normals(0);
      chunk.add_normals(0);
      chunk.add_normals(1);
    }
  }
  for (int i = 0; i < triangles; ++i) {
    chunk.add_triangles(0);
    chunk.add_triangles(i + 1);
    chunk.add_triangles(i + 2);
  }
  return chunk;
}

TEST(MeshAssembler, MergesChunksReindexingTheirTriangles) {
  MeshAssembler assembler;
  ASSERT_EQ(assembler.Add(FanChunk(0, 2, 1.f, true, false)), "");
  ASSERT_EQ(assembler.Add(FanChunk(1, 3, 2.f, true, true)), "");
  EXPECT_EQ(assembler.CheckComplete(), "");
  EXPECT_EQ(assembler.chunks(), 2);
  const core::TriangleMesh mesh = assembler.TakeMesh();
  ASSERT_EQ(mesh.vertices.size(), 4u + 5u);
  ASSERT_EQ(mesh.triangles.size(), 5u);
  EXPECT_TRUE(mesh.HasNormals());
  // The second chunk's first triangle (0, 1, 2) now points past the first chunk's 4 vertices.
  EXPECT_EQ(mesh.triangles[2], Eigen::Vector3i(4, 5, 6));
  EXPECT_EQ(mesh.triangles[4], Eigen::Vector3i(4, 7, 8));
  EXPECT_EQ(mesh.vertices[4], Eigen::Vector3f(0, 0, 2));
  EXPECT_EQ(mesh.vertices[3], Eigen::Vector3f(3, 1, 1));
}

TEST(MeshAssembler, DropsNormalsUnlessEveryChunkHasThem) {
  MeshAssembler assembler;
  ASSERT_EQ(assembler.Add(FanChunk(0, 2, 1.f, true, false)), "");
  ASSERT_EQ(assembler.Add(FanChunk(1, 1, 2.f, false, true)), "");
  const core::TriangleMesh mesh = assembler.TakeMesh();
  EXPECT_EQ(mesh.vertices.size(), 7u);
  EXPECT_TRUE(mesh.normals.empty());
}

TEST(MeshAssembler, NoChunksIsAnEmptyMesh) {
  MeshAssembler assembler;
  EXPECT_EQ(assembler.CheckComplete(), "");
  EXPECT_TRUE(assembler.TakeMesh().vertices.empty());
}

TEST(MeshAssembler, RefusesMalformedChunks) {
  {
    v1::MeshChunk chunk = FanChunk(0, 1, 0.f, false, true);
    chunk.add_positions(1);  // a tenth coordinate
    EXPECT_NE(MeshAssembler().Add(chunk).find("not x, y, z per vertex"), std::string::npos);
  }
  {
    v1::MeshChunk chunk = FanChunk(0, 1, 0.f, true, true);
    chunk.mutable_normals()->Truncate(3);
    EXPECT_NE(MeshAssembler().Add(chunk).find("1 normals for 3 vertices"), std::string::npos);
  }
  {
    v1::MeshChunk chunk = FanChunk(0, 1, 0.f, false, true);
    chunk.add_triangles(0);
    EXPECT_NE(MeshAssembler().Add(chunk).find("not three per triangle"), std::string::npos);
  }
  {
    v1::MeshChunk chunk = FanChunk(0, 1, 0.f, false, true);
    chunk.set_triangles(2, 3);  // three vertices: 3 is out of range
    EXPECT_EQ(MeshAssembler().Add(chunk), "mesh chunk 0: vertex index 3 of 3 vertices");
  }
  EXPECT_EQ(MeshAssembler().Add(FanChunk(1, 1, 0.f, false, true)),
            "mesh chunk 0 says it is chunk 1");
}

TEST(MeshAssembler, AnErrorLeavesTheMeshAsItWas) {
  MeshAssembler assembler;
  ASSERT_EQ(assembler.Add(FanChunk(0, 2, 1.f, false, false)), "");
  v1::MeshChunk bad = FanChunk(1, 2, 2.f, false, true);
  bad.set_triangles(0, 99);
  EXPECT_NE(assembler.Add(bad), "");
  EXPECT_EQ(assembler.chunks(), 1);
  const core::TriangleMesh mesh = assembler.TakeMesh();
  EXPECT_EQ(mesh.vertices.size(), 4u);
  EXPECT_EQ(mesh.triangles.size(), 2u);
}

TEST(MeshAssembler, NeedsTheLastChunkAndNothingAfterIt) {
  MeshAssembler assembler;
  ASSERT_EQ(assembler.Add(FanChunk(0, 1, 0.f, false, false)), "");
  EXPECT_EQ(assembler.CheckComplete(),
            "the mesh stream ended after chunk 0 without the chunk marked last");
  ASSERT_EQ(assembler.Add(FanChunk(1, 1, 0.f, false, true)), "");
  EXPECT_EQ(assembler.CheckComplete(), "");
  EXPECT_EQ(assembler.Add(FanChunk(2, 1, 0.f, false, true)),
            "mesh chunk 2 arrived after the chunk marked last");
}

}  // namespace
}  // namespace sightline::client
