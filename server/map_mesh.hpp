#pragma once
// A session's map as map queries return it, for gRPC (Maps.GetMesh, chunked) and HTTP (one PLY):
// the fused surface's stored pieces that touch the box, welded into one mesh, or the keyframe
// meshes that do, one mesh each; cropped to the box and decimated by vertex clustering.
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/triangle_mesh.hpp"
#include "server/store.hpp"
#include "sightline/v1/maps.pb.h"

namespace sightline::server {

// `kind` FUSED or KEYFRAMES (ResolveMeshKind first). Empty meshes are left out. "" on success.
std::string LoadMapMesh(const Store& store, int64_t session_id, v1::MeshKind kind,
                        const std::optional<Eigen::AlignedBox3f>& box, int decimate,
                        std::vector<core::TriangleMesh>* pieces);
// UNSPECIFIED as the session's tracker has it: FUSED with a map (model on), else KEYFRAMES.
v1::MeshKind ResolveMeshKind(v1::MeshKind requested, const v1::TrackerParameters& tracker);

}  // namespace sightline::server
