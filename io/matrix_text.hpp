#pragma once
// Small matrices written as text, as datasets ship them (7-Scenes' camera-intrinsics.txt and
// frame-NNNNNN.pose.txt): numbers separated by white space or commas, '#' to the end of a line
// a comment, rows by position only.
#include <string>
#include <string_view>
#include <vector>

namespace sightline::io {

// `count` finite numbers in reading order or, when `error` is non-empty, what was wrong.
struct MatrixTextResult {
  std::vector<double> values;
  std::string error;
  bool ok() const { return error.empty(); }
};

// `what` names the matrix in the count error, e.g. "a 3x3 camera matrix".
MatrixTextResult ParseMatrixText(std::string_view text, size_t count, std::string_view what);

// The same for a file no larger than 64 KiB; errors start with the path.
MatrixTextResult LoadMatrixTextFile(const std::string& path, size_t count, std::string_view what);

}  // namespace sightline::io
