#pragma once
// Surface normals from a range image's vertex map.
#include <vector>

#include "core/range_image.hpp"
#include "core/surface_continuity.hpp"

namespace sightline::core {

// Normal of every pixel from the cross product of its horizontal and vertical tangents, taken
// between the neighbours `radius_px` pixels away on each side (one-sided where a neighbour is
// missing or across a discontinuity), oriented toward the sensor. A wider baseline divides the
// normal's noise by about the radius: with centimetre ToF noise on a 64x64 grid, radius 1 gives
// ~12 degrees of normal noise, which the ICP would read as spurious constraints. NaN where a
// pixel has no continuous neighbour on one of the axes. With `stride` > 1 only pixels whose u
// and v are multiples of it get a normal (the same as with stride 1), the others NaN: a frame
// that is only ever registered needs normals where the ICP samples it.
std::vector<Eigen::Vector3f> EstimateNormals(const VertexMap& vertices,
                                             const std::vector<float>& range_m,
                                             const ContinuityTest& continuous, int radius_px = 1,
                                             int stride = 1);

}  // namespace sightline::core
