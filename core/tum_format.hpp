#pragma once
// TUM RGB-D trajectory text format: one pose a line, "timestamp tx ty tz qx qy qz qw"
// (seconds, metres, unit quaternion of T_world_sensor), '#' comments and blank lines ignored.
#include <iosfwd>
#include <string>

#include "core/trajectory.hpp"

namespace sightline::core {

// Either a trajectory or, when `error` is non-empty, what was wrong and on which line.
struct TumReadResult {
  Trajectory trajectory;  // sorted by t_s (stable: equal stamps keep file order)
  std::string error;      // empty on success, e.g. "line 7: expected 8 numbers, got 5"
  bool ok() const { return error.empty(); }
};

// Parses TUM text. Commas count as separators (as in the reference evaluate_traj.py); fields
// past the eighth are ignored, as the reference tool does. A line with fewer than 8 numbers, a
// non-finite value or a zero quaternion is an error (the tool skips short lines silently; we
// prefer to say so). Quaternions are normalised. No poses at all is an error.
TumReadResult ReadTum(std::istream& in);

// Writes a '#' header and one line per pose: time with %.9f, translation and quaternion with
// 15 significant digits (%.15g), quaternion sign chosen so that qw >= 0.
void WriteTum(std::ostream& out, const Trajectory& trajectory);

}  // namespace sightline::core
