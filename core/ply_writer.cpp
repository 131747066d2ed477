#include "core/ply_writer.hpp"

#include <bit>
#include <cstdint>
#include <cstring>
#include <ostream>
#include <vector>

namespace sightline::core {
namespace {

// Appends the little-endian bytes of a 4-byte value whatever the host order.
template <typename T>
void AppendLittleEndian(std::vector<char>* bytes, T value) {
  static_assert(sizeof(T) == 4);
  uint32_t u;
  std::memcpy(&u, &value, 4);
  if constexpr (std::endian::native == std::endian::big) u = __builtin_bswap32(u);
  char b[4];
  std::memcpy(b, &u, 4);
  bytes->insert(bytes->end(), b, b + 4);
}

}  // namespace

bool WritePly(std::ostream& out, const TriangleMesh& mesh, PlyFormat format) {
  const bool with_normals = mesh.HasNormals();
  out << "ply\n"
      << (format == PlyFormat::kAscii ? "format ascii 1.0\n" : "format binary_little_endian 1.0\n")
      << "comment written by sightline\n"
      << "element vertex " << mesh.vertices.size() << "\n"
      << "property float x\nproperty float y\nproperty float z\n";
  if (with_normals) out << "property float nx\nproperty float ny\nproperty float nz\n";
  out << "element face " << mesh.triangles.size() << "\n"
      << "property list uchar int vertex_indices\n"
      << "end_header\n";

  if (format == PlyFormat::kAscii) {
    // max_digits10 so floats read back bit-exactly.
    const auto old_precision = out.precision(9);
    for (size_t i = 0; i < mesh.vertices.size(); ++i) {
      const Eigen::Vector3f& p = mesh.vertices[i];
      out << p.x() << ' ' << p.y() << ' ' << p.z();
      if (with_normals) {
        const Eigen::Vector3f& n = mesh.normals[i];
        out << ' ' << n.x() << ' ' << n.y() << ' ' << n.z();
      }
      out << '\n';
    }
    for (const Eigen::Vector3i& t : mesh.triangles)
      out << "3 " << t.x() << ' ' << t.y() << ' ' << t.z() << '\n';
    out.precision(old_precision);
    return out.good();
  }

  // One buffer per element block: a write per value would dominate for million-vertex maps.
  std::vector<char> bytes;
  bytes.reserve(mesh.vertices.size() * (with_normals ? 24 : 12));
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    for (int k = 0; k < 3; ++k) AppendLittleEndian(&bytes, mesh.vertices[i][k]);
    if (with_normals)
      for (int k = 0; k < 3; ++k) AppendLittleEndian(&bytes, mesh.normals[i][k]);
  }
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  bytes.clear();
  bytes.reserve(mesh.triangles.size() * 13);
  for (const Eigen::Vector3i& t : mesh.triangles) {
    bytes.push_back(3);
    for (int k = 0; k < 3; ++k) AppendLittleEndian(&bytes, static_cast<int32_t>(t[k]));
  }
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return out.good();
}

}  // namespace sightline::core
