#pragma once
// The DP200's calibrated noise model, shaped like Figs. 5-6 of the paper (100 captures of a plane
// perpendicular to the line of sight): sigma(I) and bias(I) as cubic splines over intensity.
#include "core/noise_model.hpp"

namespace sightline::core::sim {

// Intensity noise model in DP200 units (kind = kIntensity), knots over I = 10..450:
//  sigma(I), m: 4 cm at I = 10 falling gradually to ~0.4 cm near I = 340, 2 cm at I = 400.
//  bias(I), m (measured minus true range): < 2 cm over 50..250, +2.8 cm over 250..400, 8 cm at
//  I = 10. Valid window: min_intensity 15 (no return below), max_intensity 400 (saturated above).
NoiseModel Dp200NoiseModel();

}  // namespace sightline::core::sim
