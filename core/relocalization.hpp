#pragma once
// Relocalization (core/tracker.hpp): the starts that wide starts and recovery re-align a frame
// from, and when a tracked frame's start was too uncertain to trust its one alignment.
#include <Eigen/Geometry>
#include <vector>

#include "core/line_of_sight_icp.hpp"
#include "core/tracker_config.hpp"
#include "core/tracker_state.hpp"

namespace sightline::core {

// Offsets (applied on the right of a start pose, in its sensor frame) of one and two steps either
// way along (shift_m) and about (turn_rad) each sensor axis; a step of 0 leaves its kind out. A
// step beyond the ICP's basin is a translation (sideways, forward) or a turn (a robot turning on
// the spot), and the image alone does not say which. The single steps come first, so that a
// budget spent early has tried every axis.
std::vector<Eigen::Isometry3d> StartOffsets(double shift_m, double turn_rad);

// Whether a tracked frame is aligned again from wide starts (TrackerConfig::wide_starts): its
// start was only a guess (no motion known: the second frame, or the first after a lost one), or
// it paired few of its samples, or far fewer than the newest frame did.
bool WantsWideStarts(const TrackerConfig& config, const TrackerMotionState& state,
                     const IcpResult& result);

}  // namespace sightline::core
