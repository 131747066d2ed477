#pragma once
// Map queries as one call each: the trajectory and the mesh of a session, fetched with a deadline
// and checked, for the commands that turn them into files and pictures.
#include <string>

#include "clients/client/call.hpp"
#include "core/triangle_mesh.hpp"
#include "sightline/v1/maps.pb.h"

namespace sightline::client {

// Maps.GetTrajectory. Returns the one-line error (DescribeError), empty on success.
std::string FetchTrajectory(const CallOptions& options, const v1::TrajectoryRequest& request,
                            v1::Trajectory* trajectory);

// Maps.GetMesh, its chunks merged and checked (MeshAssembler); `chunks` counts them. Returns the
// one-line error, empty on success.
std::string FetchMesh(const CallOptions& options, const v1::MeshRequest& request,
                      core::TriangleMesh* mesh, int* chunks);

}  // namespace sightline::client
