#pragma once
// 7-Scenes' own sequence folders (e.g. redkitchen/seq-01), read without index files:
//   frame-000000.depth.png  16-bit depth, millimetres (the `7scenes` sensor preset)
//   frame-000000.pose.txt   optional: the 4x4 camera-to-world matrix (T_world_sensor), row-major
//   frame-000000.color.png  (not read)
// Frames are numbered from 0 at the Kinect's 30 Hz; a frame's time is its number / 30 s.
#include <string>
#include <string_view>
#include <vector>

#include "core/trajectory.hpp"

namespace sightline::io {

inline constexpr double kSevenScenesFrameRateHz = 30;

struct SevenScenesIndex {
  std::vector<double> t_s;               // ascending
  std::vector<std::string> depth_paths;  // folder-joined, one per stamp
  core::Trajectory ground_truth;         // the frames with a pose.txt
  std::string error;                     // names the file
  bool ok() const { return error.empty(); }
};

// The frames of `folder`; none (and no error) when it holds no frame-NNNNNN.depth.png.
SevenScenesIndex IndexSevenScenesFolder(const std::string& folder);

struct PoseParseResult {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  std::string error;
  bool ok() const { return error.empty(); }
};

// A pose.txt's text: 16 numbers, the last row 0 0 0 1 and a rotation orthonormal to within
// 1e-3 (re-orthonormalised exactly), else an error.
PoseParseResult ParseSevenScenesPose(std::string_view text);

}  // namespace sightline::io
