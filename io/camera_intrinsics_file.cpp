#include "io/camera_intrinsics_file.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <vector>

namespace sightline::io {
namespace {

bool IsSeparator(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == ','; }

// Every number of `text` ('#' to the end of a line is a comment); false at the first token that
// is not a finite number, which *bad then holds.
bool Numbers(std::string_view text, std::vector<double>* out, std::string* bad) {
  size_t i = 0;
  while (i < text.size()) {
    if (text[i] == '#') {
      while (i < text.size() && text[i] != '\n') ++i;
      continue;
    }
    if (IsSeparator(text[i])) {
      ++i;
      continue;
    }
    size_t end = i;
    while (end < text.size() && !IsSeparator(text[end]) && text[end] != '#') ++end;
    double value = 0;
    const auto [stop, ec] = std::from_chars(text.data() + i, text.data() + end, value);
    if (ec != std::errc() || stop != text.data() + end || !std::isfinite(value)) {
      *bad = std::string(text.substr(i, end - i));
      return false;
    }
    out->push_back(value);
    i = end;
  }
  return true;
}

}  // namespace

CameraIntrinsicsLoadResult ParseCameraIntrinsics(std::string_view text) {
  CameraIntrinsicsLoadResult result;
  std::vector<double> k;
  std::string bad;
  if (!Numbers(text, &k, &bad)) {
    bad.resize(std::min<size_t>(bad.size(), 40));
    result.error.append(1, '\'').append(bad).append("' is not a number");
    return result;
  }
  if (k.size() != 9) {
    result.error = "expected a 3x3 camera matrix (9 numbers), found " + std::to_string(k.size());
    return result;
  }
  if (!(k[0] > 0) || !(k[4] > 0)) {
    result.error = "the focal lengths (fx, the 1st number, and fy, the 5th) must be positive";
    return result;
  }
  if (k[1] != 0 || k[3] != 0) {
    result.error = "a skewed camera matrix (the 2nd and 4th numbers must be 0) is not supported";
    return result;
  }
  if (k[6] != 0 || k[7] != 0 || k[8] != 1) {
    result.error = "the matrix's last row must be 0 0 1";
    return result;
  }
  result.intrinsics = {k[0], k[4], k[2], k[5]};
  return result;
}

CameraIntrinsicsLoadResult LoadCameraIntrinsicsFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {{}, path + ": cannot open for reading"};
  // A camera matrix is a few hundred bytes; anything past 64 KiB is not one.
  constexpr size_t kMaxBytes = 64 * 1024;
  std::string text(kMaxBytes + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  text.resize(static_cast<size_t>(in.gcount()));
  if (in.bad()) return {{}, path + ": read error"};
  if (text.size() > kMaxBytes) return {{}, path + ": larger than 64 KiB, not a camera matrix"};
  CameraIntrinsicsLoadResult result = ParseCameraIntrinsics(text);
  if (!result.ok()) result.error = path + ": " + result.error;
  return result;
}

}  // namespace sightline::io
