#pragma once
// Surface normals from a range image's vertex map.
#include <vector>

#include "core/range_image.hpp"
#include "core/surface_continuity.hpp"

namespace sightline::core {

// Normal of every pixel from the cross product of its horizontal and vertical tangents (central
// differences, one-sided where a neighbour is missing or across a discontinuity), oriented toward
// the sensor. NaN where a pixel has no continuous neighbour on one of the axes.
std::vector<Eigen::Vector3f> EstimateNormals(const VertexMap& vertices,
                                             const std::vector<float>& range_m,
                                             const ContinuityTest& continuous);

}  // namespace sightline::core
