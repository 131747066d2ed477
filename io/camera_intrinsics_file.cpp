#include "io/camera_intrinsics_file.hpp"

#include "io/matrix_text.hpp"

namespace sightline::io {
namespace {

constexpr char kWhat[] = "a 3x3 camera matrix";

CameraIntrinsicsLoadResult FromMatrix(const MatrixTextResult& matrix) {
  CameraIntrinsicsLoadResult result;
  if (!matrix.ok()) {
    result.error = matrix.error;
    return result;
  }
  const std::vector<double>& k = matrix.values;
  if (!(k[0] > 0) || !(k[4] > 0)) {
    result.error = "the focal lengths (fx, the 1st number, and fy, the 5th) must be positive";
  } else if (k[1] != 0 || k[3] != 0) {
    result.error = "a skewed camera matrix (the 2nd and 4th numbers must be 0) is not supported";
  } else if (k[6] != 0 || k[7] != 0 || k[8] != 1) {
    result.error = "the matrix's last row must be 0 0 1";
  } else {
    result.intrinsics = {k[0], k[4], k[2], k[5]};
  }
  return result;
}

}  // namespace

CameraIntrinsicsLoadResult ParseCameraIntrinsics(std::string_view text) {
  return FromMatrix(ParseMatrixText(text, 9, kWhat));
}

CameraIntrinsicsLoadResult LoadCameraIntrinsicsFile(const std::string& path) {
  const MatrixTextResult matrix = LoadMatrixTextFile(path, 9, kWhat);
  CameraIntrinsicsLoadResult result = FromMatrix(matrix);
  // Load errors name the file already; the camera's own checks do not.
  if (matrix.ok() && !result.ok()) result.error = path + ": " + result.error;
  return result;
}

}  // namespace sightline::io
