// sightline plot: a session's trajectory from above, over its map's footprint, as a PNG.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include "clients/cli/commands.hpp"
#include "clients/cli/flags.hpp"
#include "clients/cli/service_flags.hpp"
#include "clients/client/map_fetch.hpp"
#include "core/map_raster.hpp"
#include "core/tum_format.hpp"
#include "io/png_rgb.hpp"
#include "proto/wire/convert.hpp"

namespace sightline::cli {
namespace {

constexpr FlagSpec kPlotFlags[] = {
    {"o", "FILE", "output PNG file (required)"},
    {"groundtruth", "FILE", "a TUM trajectory to draw too, aligned at the first pose (green)"},
    {"width", "PX", "image width in pixels, 200..8000 (default 900)"},
    kServerFlag,
    kDeadlineFlag,
    kCaFlag,
    kCertFlag,
    kKeyFlag,
    kTokenFileFlag,
    kInsecurePlaintextFlag,
};

void PrintPlotUsage(std::FILE* out) {
  std::fprintf(out,
               "usage: sightline plot NAME -o TRAJ.png [--groundtruth FILE.tum] [--width PX] "
               "[--server HOST:PORT] [--deadline-ms MS]\n"
               "Session NAME seen from above (the world frame's x to the right, z up the page): "
               "the map's footprint in\ngray (darker = more surface), the trajectory in blue with "
               "a dot at its start, the ground truth in\ngreen when given (moved so that its pose "
               "nearest the first estimate coincides with it), and a 1 m\nscale bar.\n\n%s",
               FormatFlagHelp(kPlotFlags).c_str());
}

// The ground truth moved into the estimate's world frame at the estimate's first pose.
core::Trajectory AlignAtFirstPose(const core::Trajectory& truth, const core::Trajectory& estimate) {
  if (truth.empty() || estimate.empty()) return truth;
  const core::StampedPose* nearest = &truth.front();
  for (const core::StampedPose& p : truth)
    if (std::abs(p.t_s - estimate.front().t_s) < std::abs(nearest->t_s - estimate.front().t_s))
      nearest = &p;
  const Eigen::Isometry3d T_est_truth =
      estimate.front().T_world_sensor * nearest->T_world_sensor.inverse();
  core::Trajectory out = truth;
  for (core::StampedPose& p : out) p.T_world_sensor = T_est_truth * p.T_world_sensor;
  return out;
}

}  // namespace

int RunPlot(std::span<const std::string> args) {
  const ParsedFlags flags = ParseFlags(args, kPlotFlags);
  if (flags.help) {
    PrintPlotUsage(stdout);
    return kExitOk;
  }
  const CommandErrors report{"plot"};
  if (!flags.ok()) return report.Usage(flags.error);
  std::string name;
  if (const std::string error = GetSessionName(flags, &name); !error.empty())
    return report.Usage(error);
  if (!flags.Has("o")) return report.Usage("-o FILE is required");
  const std::string& path = flags.values.find("o")->second;
  int width = 900;
  if (const std::string error = GetInt(flags, "width", 900, 200, 8000, &width); !error.empty())
    return report.Usage(error);
  core::Trajectory truth;
  if (flags.Has("groundtruth")) {
    const std::string& gt_path = flags.values.find("groundtruth")->second;
    std::ifstream in(gt_path);
    if (!in) return report.Failure(gt_path + ": cannot open");
    core::TumReadResult read = core::ReadTum(in);
    if (!read.ok()) return report.Failure(gt_path + ": " + read.error);
    truth = std::move(read.trajectory);
  }
  client::CallOptions options;
  if (const std::string error = GetCallOptions(flags, &options); !error.empty())
    return report.Usage(error);

  v1::TrajectoryRequest trajectory_request;
  trajectory_request.set_session(name);
  v1::Trajectory trajectory;
  if (const std::string error = client::FetchTrajectory(options, trajectory_request, &trajectory);
      !error.empty())
    return report.Failure(error);
  v1::MeshRequest mesh_request;
  mesh_request.set_session(name);
  mesh_request.set_decimate(4);  // a footprint needs no full-resolution surface
  core::TriangleMesh mesh;
  int chunks = 0;
  if (const std::string error = client::FetchMesh(options, mesh_request, &mesh, &chunks);
      !error.empty())
    return report.Failure(error);

  core::Trajectory estimate;
  for (const v1::Pose& p : trajectory.poses())
    estimate.push_back({static_cast<double>(p.capture_time_ns()) * 1e-9, wire::FromPose(p)});
  std::vector<core::PlotLine> lines;
  // The ground truth wider and under the estimate, so that both show where they agree.
  if (!truth.empty()) lines.push_back({AlignAtFirstPose(truth, estimate), {60, 180, 80}, 3.5});
  lines.push_back({estimate, {30, 80, 220}, 1.5});
  const core::RgbImage image = core::PlotTopDown(mesh, lines, width);
  if (const std::string error = io::WritePngRgb(path, image); !error.empty())
    return report.Failure(error);
  std::printf("plot: wrote %s (%dx%d px: %zu poses%s over %zu map vertices)\n", path.c_str(),
              image.width, image.height, estimate.size(),
              truth.empty() ? "" : " and the ground truth", mesh.vertices.size());
  return kExitOk;
}

}  // namespace sightline::cli
