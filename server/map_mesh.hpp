#pragma once
// A session's map as map queries return it, for gRPC (Maps.GetMesh, chunked) and HTTP (one PLY):
// the stored mesh pieces that touch the box, cropped to it and decimated by vertex clustering.
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/triangle_mesh.hpp"
#include "server/store.hpp"

namespace sightline::server {

// One mesh per stored piece, in storage order, with the empty ones left out. "" on success.
std::string LoadMapMesh(const Store& store, int64_t session_id,
                        const std::optional<Eigen::AlignedBox3f>& box, int decimate,
                        std::vector<core::TriangleMesh>* pieces);

}  // namespace sightline::server
