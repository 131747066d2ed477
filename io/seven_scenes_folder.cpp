#include "io/seven_scenes_folder.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <system_error>

#include "core/se3.hpp"
#include "io/matrix_text.hpp"

namespace sightline::io {
namespace {

namespace fs = std::filesystem;

constexpr char kWhat[] = "a 4x4 pose matrix";

// The frame number of "frame-NNNNNN.depth.png", or -1.
long FrameNumber(const std::string& name) {
  constexpr std::string_view kPrefix = "frame-", kSuffix = ".depth.png";
  if (name.size() <= kPrefix.size() + kSuffix.size() || name.rfind(kPrefix, 0) != 0 ||
      name.compare(name.size() - kSuffix.size(), kSuffix.size(), kSuffix) != 0)
    return -1;
  const char* first = name.data() + kPrefix.size();
  const char* last = name.data() + name.size() - kSuffix.size();
  if (last - first > 9) return -1;  // beyond a billion frames: not a frame number
  long number = -1;
  const auto [end, ec] = std::from_chars(first, last, number);
  return ec == std::errc() && end == last && number >= 0 ? number : -1;
}

// A pose.txt's matrix as a pose, or what is wrong with it.
PoseParseResult PoseFromMatrix(const MatrixTextResult& matrix) {
  PoseParseResult result;
  if (!matrix.ok()) {
    result.error = matrix.error;
    return result;
  }
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = matrix.values[static_cast<size_t>(4 * r + c)];
  if (m.row(3) != Eigen::RowVector4d(0, 0, 0, 1)) {
    result.error = "the matrix's last row must be 0 0 0 1";
    return result;
  }
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-3 ||
      R.determinant() < 0) {
    result.error = "the upper-left 3x3 block is not a rotation";
    return result;
  }
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = R;
  pose.translation() = m.topRightCorner<3, 1>();
  result.pose = core::Orthonormalized(pose);
  return result;
}

}  // namespace

PoseParseResult ParseSevenScenesPose(std::string_view text) {
  return PoseFromMatrix(ParseMatrixText(text, 16, kWhat));
}

SevenScenesIndex IndexSevenScenesFolder(const std::string& folder) {
  SevenScenesIndex index;
  std::vector<std::pair<long, std::string>> frames;
  std::error_code ec;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const long number = FrameNumber(name);
    if (number >= 0) frames.emplace_back(number, it->path().string());
  }
  if (ec) {
    index.error = folder + ": cannot list: " + ec.message();
    return index;
  }
  std::sort(frames.begin(), frames.end());
  for (size_t k = 1; k < frames.size(); ++k)
    if (frames[k].first == frames[k - 1].first) {
      index.error = frames[k - 1].second + " and " + frames[k].second + " are both frame " +
                    std::to_string(frames[k].first);
      return index;
    }
  for (const auto& [number, path] : frames) {
    const double t_s = static_cast<double>(number) / kSevenScenesFrameRateHz;
    index.t_s.push_back(t_s);
    index.depth_paths.push_back(path);
    const std::string pose_path = path.substr(0, path.size() - 9) + "pose.txt";  // ".depth.png"
    if (!fs::exists(pose_path, ec)) continue;
    const MatrixTextResult matrix = LoadMatrixTextFile(pose_path, 16, kWhat);
    const PoseParseResult pose = PoseFromMatrix(matrix);
    if (!pose.ok()) {
      index.error = matrix.ok() ? pose_path + ": " + pose.error : pose.error;
      return index;
    }
    index.ground_truth.push_back({t_s, pose.pose});
  }
  return index;
}

}  // namespace sightline::io
