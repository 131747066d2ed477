#include "clients/client/mesh_query.hpp"

#include <charconv>
#include <cmath>
#include <vector>

namespace sightline::client {

BoxParse ParseBox(std::string_view text) {
  BoxParse result;
  std::vector<double> values;
  size_t start = 0;
  while (start <= text.size()) {
    const size_t comma = std::min(text.find(',', start), text.size());
    std::string_view token = text.substr(start, comma - start);
    if (!token.empty() && token.front() == '+') token.remove_prefix(1);
    double v = 0;
    const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), v);
    if (token.empty() || ec != std::errc() || end != token.data() + token.size() ||
        !std::isfinite(v)) {
      result.error = "expected six numbers x0,y0,z0,x1,y1,z1, got '" + std::string(text) + "'";
      return result;
    }
    values.push_back(v);
    start = comma + 1;
  }
  if (values.size() != 6) {
    result.error = "expected six numbers x0,y0,z0,x1,y1,z1, got " + std::to_string(values.size()) +
                   " in '" + std::string(text) + "'";
    return result;
  }
  constexpr const char* kAxis[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a)
    if (!(values[a] < values[a + 3])) {
      result.error = std::string(kAxis[a]) + "0 must be below " + kAxis[a] + "1 in '" +
                     std::string(text) + "'";
      return result;
    }
  result.box.set_min_x(values[0]);
  result.box.set_min_y(values[1]);
  result.box.set_min_z(values[2]);
  result.box.set_max_x(values[3]);
  result.box.set_max_y(values[4]);
  result.box.set_max_z(values[5]);
  return result;
}

std::string MeshAssembler::Add(const v1::MeshChunk& chunk) {
  const std::string which = "mesh chunk " + std::to_string(chunks_);
  if (saw_last_) return which + " arrived after the chunk marked last";
  if (chunk.chunk_index() != static_cast<uint32_t>(chunks_))
    return which + " says it is chunk " + std::to_string(chunk.chunk_index());
  if (chunk.positions_size() % 3 != 0)
    return which + ": " + std::to_string(chunk.positions_size()) +
           " position values, not x, y, z per vertex";
  const int vertices = chunk.positions_size() / 3;
  if (chunk.normals_size() != 0 && chunk.normals_size() != chunk.positions_size())
    return which + ": " + std::to_string(chunk.normals_size() / 3) + " normals for " +
           std::to_string(vertices) + " vertices";
  if (chunk.triangles_size() % 3 != 0)
    return which + ": " + std::to_string(chunk.triangles_size()) +
           " triangle indices, not three per triangle";
  for (uint32_t index : chunk.triangles())
    if (index >= static_cast<uint32_t>(vertices))
      return which + ": vertex index " + std::to_string(index) + " of " + std::to_string(vertices) +
             " vertices";

  const int base = static_cast<int>(mesh_.vertices.size());
  const auto& p = chunk.positions();
  for (int i = 0; i < vertices; ++i)
    mesh_.vertices.emplace_back(p.Get(3 * i), p.Get(3 * i + 1), p.Get(3 * i + 2));
  if (chunk.normals_size() == 0 && vertices > 0) all_have_normals_ = false;
  if (all_have_normals_) {
    const auto& n = chunk.normals();
    for (int i = 0; i < chunk.normals_size() / 3; ++i)
      mesh_.normals.emplace_back(n.Get(3 * i), n.Get(3 * i + 1), n.Get(3 * i + 2));
  }
  const auto& t = chunk.triangles();
  for (int i = 0; i < chunk.triangles_size() / 3; ++i)
    mesh_.triangles.emplace_back(base + static_cast<int>(t.Get(3 * i)),
                                 base + static_cast<int>(t.Get(3 * i + 1)),
                                 base + static_cast<int>(t.Get(3 * i + 2)));
  ++chunks_;
  saw_last_ = chunk.last();
  return {};
}

std::string MeshAssembler::CheckComplete() const {
  if (chunks_ == 0 || saw_last_) return {};
  return "the mesh stream ended after chunk " + std::to_string(chunks_ - 1) +
         " without the chunk marked last";
}

core::TriangleMesh MeshAssembler::TakeMesh() {
  if (!all_have_normals_) mesh_.normals.clear();
  return std::move(mesh_);
}

}  // namespace sightline::client
