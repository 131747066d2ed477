#pragma once
// A session's trajectory (Maps.GetTrajectory) as TUM, KITTI or CSV text.
#include <iosfwd>
#include <optional>
#include <string>
#include <string_view>

#include "sightline/v1/maps.pb.h"

namespace sightline::client {

enum class TrajectoryFormat {
  kTum,    // "t tx ty tz qx qy qz qw", t in seconds (what core::ReadTum and evaluate read)
  kKitti,  // the 12 entries of the 3x4 [R | t] of T_world_sensor, row-major, no time
  kCsv,    // one header line; ids, time, pose, health, covariance
};

// "tum" | "kitti" | "csv"; nullopt otherwise.
std::optional<TrajectoryFormat> ParseTrajectoryFormat(std::string_view text);

// One line each, without the newline. Numbers are printed with 15 significant digits, times
// exactly (SecondsText); the TUM quaternion has qw >= 0, as core::WriteTum writes it.
std::string TumLine(const v1::Pose& pose);
std::string KittiLine(const v1::Pose& pose);

// CSV columns: seq, epoch, capture_time_ns, t_s, tx..tz, qx..qw, the PoseHealth fields (bools
// as 0/1), then cov_A_B for the 21 upper-triangle entries (row by row) of the 6x6 covariance
// over [tx ty tz rx ry rz] = [v; w]. The covariance cells are empty when the pose carries no
// information matrix or it is not invertible (CovarianceFromInformation).
std::string CsvHeader();
std::string CsvLine(const v1::Pose& pose);

// The whole file: TUM starts with a '#' comment line, CSV with CsvHeader(), KITTI with nothing;
// then one line per pose in the order given. Returns out.good().
bool WriteTrajectory(std::ostream& out, const v1::Trajectory& trajectory, TrajectoryFormat format);

}  // namespace sightline::client
