#include <gtest/gtest.h>

#include <cstring>
#include <sstream>
#include <string>

#include "core/ply_writer.hpp"

namespace sightline::core {
namespace {

TriangleMesh TestMesh(bool with_normals) {
  TriangleMesh mesh;
  // Values that are not short decimals, so a lossy ASCII print would show.
  mesh.vertices = {{0.1f, -0.2f, 1.0f / 3.0f},
                   {1e-7f, 2.5f, -3.75f},
                   {1234.5678f, 0, 0.7f},
                   {-0.0625f, 9.999f, 0.3f}};
  if (with_normals)
    mesh.normals = {Eigen::Vector3f(1, 2, 3).normalized(),
                    {0, 0, 1},
                    {0, -1, 0},
                    Eigen::Vector3f(-1, 1, 0).normalized()};
  mesh.triangles = {{0, 1, 2}, {0, 2, 3}, {3, 2, 1}};
  return mesh;
}

// A minimal PLY reader for exactly what WritePly emits, independent of the writer's code.
struct ParsedPly {
  std::string format;
  std::vector<std::string> vertex_properties;
  std::vector<std::vector<float>> vertices;
  std::vector<std::vector<int>> faces;
};

ParsedPly ParsePly(const std::string& bytes) {
  ParsedPly ply;
  std::istringstream in(bytes);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "ply");
  size_t vertex_count = 0, face_count = 0;
  std::string element;
  while (std::getline(in, line) && line != "end_header") {
    std::istringstream words(line);
    std::string word;
    words >> word;
    if (word == "format") {
      words >> ply.format;
    } else if (word == "element") {
      size_t count = 0;
      words >> element >> count;
      (element == "vertex" ? vertex_count : face_count) = count;
    } else if (word == "property" && element == "vertex") {
      std::string type, name;
      words >> type >> name;
      EXPECT_EQ(type, "float");
      ply.vertex_properties.push_back(name);
    } else if (word == "property" && element == "face") {
      EXPECT_EQ(line, "property list uchar int vertex_indices");
    }
  }
  const size_t n_props = ply.vertex_properties.size();
  const bool binary = ply.format == "binary_little_endian";
  size_t offset = static_cast<size_t>(in.tellg());
  auto read4 = [&](auto* value) {
    unsigned char b[4];
    std::memcpy(b, bytes.data() + offset, 4);
    offset += 4;
    const uint32_t u = b[0] | (b[1] << 8) | (b[2] << 16) | (uint32_t(b[3]) << 24);
    std::memcpy(value, &u, 4);
  };
  for (size_t i = 0; i < vertex_count; ++i) {
    std::vector<float> v(n_props);
    for (float& x : v) {
      if (binary) {
        read4(&x);
      } else {
        in >> x;
      }
    }
    ply.vertices.push_back(v);
  }
  for (size_t i = 0; i < face_count; ++i) {
    int count = 0;
    if (binary) {
      count = static_cast<unsigned char>(bytes[offset++]);
    } else {
      in >> count;
    }
    std::vector<int> face(count);
    for (int& k : face) {
      if (binary) {
        read4(&k);
      } else {
        in >> k;
      }
    }
    ply.faces.push_back(face);
  }
  if (binary) {
    EXPECT_EQ(offset, bytes.size()) << "trailing or missing bytes";
  } else {
    std::string rest;
    in >> rest;
    EXPECT_TRUE(rest.empty()) << "trailing text: " << rest;
  }
  return ply;
}

void ExpectSameMesh(const ParsedPly& ply, const TriangleMesh& mesh) {
  const bool with_normals = mesh.HasNormals();
  const std::vector<std::string> expected_props =
      with_normals ? std::vector<std::string>{"x", "y", "z", "nx", "ny", "nz"}
                   : std::vector<std::string>{"x", "y", "z"};
  EXPECT_EQ(ply.vertex_properties, expected_props);
  ASSERT_EQ(ply.vertices.size(), mesh.vertices.size());
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    // Exact equality: binary is bit-exact and ASCII prints 9 significant digits, enough for float.
    for (int k = 0; k < 3; ++k) EXPECT_EQ(ply.vertices[i][k], mesh.vertices[i][k]) << i;
    if (with_normals) {
      for (int k = 0; k < 3; ++k) EXPECT_EQ(ply.vertices[i][3 + k], mesh.normals[i][k]) << i;
    }
  }
  ASSERT_EQ(ply.faces.size(), mesh.triangles.size());
  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    ASSERT_EQ(ply.faces[i].size(), 3u);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(ply.faces[i][k], mesh.triangles[i][k]);
  }
}

TEST(PlyWriter, BinaryRoundTripsWithAndWithoutNormals) {
  for (bool with_normals : {true, false}) {
    const TriangleMesh mesh = TestMesh(with_normals);
    std::ostringstream out(std::ios::binary);
    ASSERT_TRUE(WritePly(out, mesh, PlyFormat::kBinaryLittleEndian));
    const ParsedPly ply = ParsePly(out.str());
    EXPECT_EQ(ply.format, "binary_little_endian");
    ExpectSameMesh(ply, mesh);
  }
}

TEST(PlyWriter, AsciiRoundTripsWithAndWithoutNormals) {
  for (bool with_normals : {true, false}) {
    const TriangleMesh mesh = TestMesh(with_normals);
    std::ostringstream out;
    ASSERT_TRUE(WritePly(out, mesh, PlyFormat::kAscii));
    const ParsedPly ply = ParsePly(out.str());
    EXPECT_EQ(ply.format, "ascii");
    ExpectSameMesh(ply, mesh);
  }
}

TEST(PlyWriter, EmptyMeshIsAValidFile) {
  std::ostringstream out;
  ASSERT_TRUE(WritePly(out, TriangleMesh{}, PlyFormat::kBinaryLittleEndian));
  const ParsedPly ply = ParsePly(out.str());
  EXPECT_TRUE(ply.vertices.empty());
  EXPECT_TRUE(ply.faces.empty());
}

}  // namespace
}  // namespace sightline::core
