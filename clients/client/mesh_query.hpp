#pragma once
// Maps.GetMesh from the client's side: the --bbox text as a v1.Box, and the chunks of the
// stream merged into one core::TriangleMesh.
#include <cstdint>
#include <string>
#include <string_view>

#include "core/triangle_mesh.hpp"
#include "sightline/v1/maps.pb.h"

namespace sightline::client {

struct BoxParse {
  v1::Box box;
  std::string error;  // empty on success
  bool ok() const { return error.empty(); }
};

// "x0,y0,z0,x1,y1,z1" (metres, world frame): six finite numbers, each minimum below its maximum.
BoxParse ParseBox(std::string_view text);

// Merges the chunks of one GetMesh stream in arrival order. Each chunk is checked: whole
// vertices and triangles, normals absent or one per vertex, indices inside the chunk,
// chunk_index counting 0, 1, 2, ..., nothing after the chunk marked last.
class MeshAssembler {
 public:
  // Appends the chunk (its indices shifted past the vertices so far). Returns an error, empty
  // when fine; after an error the assembler keeps what it had.
  std::string Add(const v1::MeshChunk& chunk);
  // Empty when the stream may end here: no chunk at all (an empty selection), or the last
  // chunk seen was marked last.
  std::string CheckComplete() const;
  int chunks() const { return chunks_; }
  // The merged mesh. Normals are dropped unless every chunk carried them.
  core::TriangleMesh TakeMesh();

 private:
  core::TriangleMesh mesh_;
  int chunks_ = 0;
  bool saw_last_ = false;
  bool all_have_normals_ = true;
};

}  // namespace sightline::client
