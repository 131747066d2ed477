#pragma once
// Pictures of a map for people: a top-down plot of trajectories over the map's footprint, and a
// shaded perspective rendering of the mesh. Pure rasterisation into an RGB buffer (io/png_rgb
// writes it), so a map can be checked from a terminal or put in a report.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/trajectory.hpp"
#include "core/triangle_mesh.hpp"

namespace sightline::core {

struct RgbImage {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> rgb;  // row-major, 3 bytes a pixel

  RgbImage() = default;
  RgbImage(int w, int h, uint8_t gray)
      : width(w), height(h), rgb(static_cast<size_t>(w) * h * 3, gray) {}
  uint8_t* At(int u, int v) { return &rgb[(static_cast<size_t>(v) * width + u) * 3]; }
};

struct PlotLine {
  Trajectory poses;
  Eigen::Vector3i color;   // 0..255
  double radius_px = 1.5;  // half the line width
};

// The world seen from above (the sensor frame's y points down, so the view is along +y): mesh
// vertices shade the footprint by density, each trajectory is a polyline with a dot at its start,
// and the scale is the same on both axes. `width_px` is the image width; the height follows the
// map's aspect. A 1 m scale bar sits at the bottom left.
RgbImage PlotTopDown(const TriangleMesh& mesh, const std::vector<PlotLine>& lines, int width_px);

// The mesh in perspective from above and behind its centre, z-buffered, each triangle shaded by
// the angle between its normal and the light (two-sided) and tinted by height.
RgbImage RenderMesh(const TriangleMesh& mesh, int width_px, int height_px);

}  // namespace sightline::core
