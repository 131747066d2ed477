#pragma once
// Meshing of a registered range image (paper §3, zippered-grid style): the surface triangles of
// the pixel grid (SurfaceFrame::triangles, broken at depth jumps) with per-vertex normals.
#include "core/surface_frame.hpp"
#include "core/triangle_mesh.hpp"

namespace sightline::core {

// The frame's mesh in its own sensor frame; only pixels used by a triangle become vertices.
// Triangles wind counter-clockwise seen from the sensor.
TriangleMesh MeshSurface(const SurfaceFrame& frame);

// The same, placed in the world frame with T_world_sensor.
TriangleMesh MeshSurfaceInWorld(const SurfaceFrame& frame, const Eigen::Isometry3d& T_world_sensor);

// A map-sized mesh of a range image: the image halved (Downsample2x) until it is at most
// `max_width_px` wide (0 = full resolution), meshed and placed in the world frame. A 640x480
// frame meshed in full is ~300 k vertices; merged over a run that is gigabytes of PLY.
TriangleMesh MeshRangeImageInWorld(const RangeImage& image, const CameraModel& camera,
                                   const NoiseModel& noise, const Eigen::Isometry3d& T_world_sensor,
                                   int max_width_px, const SurfaceConfig& config = {});

}  // namespace sightline::core
