#pragma once
// core::TrackerMotionState as a session stores it (sessions.tracker_state): a fixed-size blob,
// so that a restarted server continues each session's tracker where it stopped.
#include <string>

#include "core/tracker.hpp"

namespace sightline::server {

std::string SaveMotionState(const core::TrackerMotionState& state);
// False for a blob of no size this server ever wrote, or with a rebuild point that no state can
// have; *state is then partly written and must not be used.
bool LoadMotionState(const std::string& blob, core::TrackerMotionState* state);

}  // namespace sightline::server
