#include "core/tum_format.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <istream>
#include <ostream>
#include <string_view>

namespace sightline::core {
namespace {

// Splits on spaces, tabs and commas. from_chars is locale-independent, unlike strtod.
bool ParseNumbers(std::string_view line, double* values, int count, int* found,
                  std::string* bad_token) {
  *found = 0;
  size_t i = 0;
  auto is_sep = [](char c) { return c == ' ' || c == '\t' || c == ',' || c == '\r'; };
  while (i < line.size() && *found < count) {
    while (i < line.size() && is_sep(line[i])) ++i;
    if (i >= line.size()) break;
    size_t j = i;
    while (j < line.size() && !is_sep(line[j])) ++j;
    const std::string_view token = line.substr(i, j - i);
    // from_chars rejects a leading '+', which Python's float() accepts.
    const std::string_view digits = token.front() == '+' ? token.substr(1) : token;
    double v = 0;
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
    if (ec != std::errc() || end != digits.data() + digits.size()) {
      *bad_token = std::string(token);
      return false;
    }
    values[(*found)++] = v;
    i = j;
  }
  return true;
}

}  // namespace

TumReadResult ReadTum(std::istream& in) {
  TumReadResult result;
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    const size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    double v[8];
    int found = 0;
    std::string bad_token;
    const std::string prefix = "line " + std::to_string(line_number) + ": ";
    if (!ParseNumbers(std::string_view(line).substr(first), v, 8, &found, &bad_token)) {
      result.error = prefix + "not a number: '" + bad_token + "'";
      break;
    }
    if (found < 8) {
      result.error = prefix + "expected 8 numbers (timestamp tx ty tz qx qy qz qw), got " +
                     std::to_string(found);
      break;
    }
    if (!std::all_of(v, v + 8, [](double x) { return std::isfinite(x); })) {
      result.error = prefix + "non-finite value";
      break;
    }
    Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);  // Eigen's constructor order is (w, x, y, z)
    if (!(q.norm() > 1e-12)) {
      result.error = prefix + "zero quaternion";
      break;
    }
    StampedPose pose;
    pose.t_s = v[0];
    pose.T_world_sensor.linear() = q.normalized().toRotationMatrix();
    pose.T_world_sensor.translation() = Eigen::Vector3d(v[1], v[2], v[3]);
    result.trajectory.push_back(pose);
  }
  if (result.ok() && result.trajectory.empty()) result.error = "no poses";
  if (!result.ok()) {
    result.trajectory.clear();
    return result;
  }
  std::stable_sort(result.trajectory.begin(), result.trajectory.end(),
                   [](const StampedPose& a, const StampedPose& b) { return a.t_s < b.t_s; });
  return result;
}

void WriteTum(std::ostream& out, const Trajectory& trajectory) {
  out << "# timestamp tx ty tz qx qy qz qw\n";
  char buffer[512];
  for (const StampedPose& pose : trajectory) {
    Eigen::Quaterniond q(pose.T_world_sensor.linear());
    if (q.w() < 0) q.coeffs() = -q.coeffs();  // same rotation; a canonical sign diffs cleanly
    const Eigen::Vector3d& t = pose.T_world_sensor.translation();
    std::snprintf(buffer, sizeof(buffer), "%.9f %.15g %.15g %.15g %.15g %.15g %.15g %.15g\n",
                  pose.t_s, t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
    out << buffer;
  }
}

}  // namespace sightline::core
