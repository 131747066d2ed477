#pragma once
// camera-intrinsics.txt: a dataset folder's 3x3 camera matrix, as 7-Scenes ships it
//   fx 0 cx
//   0 fy cy
//   0  0  1
// (nine numbers separated by white space or commas, '#' comments). Read for a folder tracked with
// a preset sensor, whose own intrinsics are only its camera kind's typical ones.
#include <string>
#include <string_view>

namespace sightline::io {

struct CameraIntrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;  // pixels
};

// A value or, when `error` is non-empty, what was wrong (for a file, starting with its path).
struct CameraIntrinsicsLoadResult {
  CameraIntrinsics intrinsics;
  std::string error;
  bool ok() const { return error.empty(); }
};

// Refused: not exactly nine numbers, focal lengths not positive, a non-zero skew or a bottom
// row other than 0 0 1 (a camera model this reader does not have).
CameraIntrinsicsLoadResult ParseCameraIntrinsics(std::string_view text);
CameraIntrinsicsLoadResult LoadCameraIntrinsicsFile(const std::string& path);

}  // namespace sightline::io
