// `sightline simulate OUT_DIR --scene S --trajectory T [...]`: a simulated DP200 dataset folder
// (io/dataset.hpp layout) with depth + intensity PNGs, ground truth and sensor.json.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>

#include "clients/cli/commands.hpp"
#include "clients/cli/flags.hpp"
#include "core/sim/dp200_simulator.hpp"
#include "core/sim/scenes.hpp"
#include "core/sim/sim_trajectories.hpp"
#include "io/dataset.hpp"

namespace sightline::cli {
namespace {

// 16-bit raw range = metres * 5000: 0.2 mm steps, 13.1 m full scale, above the DP200's 7.49 m
// unambiguous range (c / 2f at 20 MHz), so every simulated range fits.
constexpr double kSimDepthScale = 5000;
// Raw intensity = intensity * 100: keeps two decimals; the saturation clamp (400) is raw 40000.
constexpr double kSimIntensityScale = 100;
constexpr int kMaxWidth = 640;
constexpr int kMaxHeight = 480;

constexpr FlagSpec kSimulateFlags[] = {
    {"scene", "S", "room | corridor | wall (required)"},
    {"trajectory", "T", "stationary | lateral | forward | robot-run (required)"},
    {"width", "W", "image width in pixels, 1..640 (default 64)"},
    {"height", "H", "image height in pixels, 1..480 (default 64)"},
    {"seed", "N", "noise generator seed, integer >= 0 (default 1)"},
    {"exposure", "E",
     "relative exposure; intensity scales with it (default 3; 1 for the wall, which is 1 m away)"},
    {"noise-free", "", "exact ranges: no noise and no bias (validity window kept)"},
};

void PrintSimulateUsage(std::FILE* out) {
  std::fprintf(out,
               "usage: sightline simulate OUT_DIR --scene room|corridor|wall --trajectory "
               "stationary|lateral|forward|robot-run\n"
               "                          [--width W] [--height H] [--seed N] [--exposure E] "
               "[--noise-free]\n"
               "Simulates a DP200 time-of-flight sensor (core/sim) and writes a dataset folder: "
               "depth/ and intensity/\n16-bit PNGs, depth.txt, intensity.txt, groundtruth.txt "
               "and sensor.json (radial range, the simulator's\nnoise model, 5000 raw units per "
               "metre, 100 raw units per intensity unit). Other sizes than 64x64\nkeep the "
               "DP200's field of view (fx, fy, cx, cy scaled per axis).\n\n%s",
               FormatFlagHelp(kSimulateFlags).c_str());
}

// The default DP200 camera resized to width x height with the same field of view on each axis.
core::CameraModel ScaledCamera(int width, int height) {
  const core::CameraModel base;  // the DP200: 64x64
  core::CameraModel camera = base;
  const double sx = static_cast<double>(width) / base.width;
  const double sy = static_cast<double>(height) / base.height;
  camera.width = width;
  camera.height = height;
  camera.fx = base.fx * sx;
  camera.fy = base.fy * sy;
  // Pixel centres at integers: the image edge is at -0.5, so scale about it.
  camera.cx = (base.cx + 0.5) * sx - 0.5;
  camera.cy = (base.cy + 0.5) * sy - 0.5;
  return camera;
}

}  // namespace

int RunSimulate(std::span<const std::string> args) {
  const ParsedFlags flags = ParseFlags(args, kSimulateFlags);
  if (flags.help) {
    PrintSimulateUsage(stdout);
    return kExitOk;
  }
  const CommandErrors report{"simulate"};
  if (!flags.ok()) return report.Usage(flags.error);
  if (flags.positional.size() != 1)
    return report.Usage("expected one OUT_DIR, got " + std::to_string(flags.positional.size()) +
                        " arguments (see --help)");
  if (!flags.Has("scene")) return report.Usage("--scene is required (room | corridor | wall)");
  if (!flags.Has("trajectory"))
    return report.Usage("--trajectory is required (stationary | lateral | forward | robot-run)");
  const std::string& scene_name = flags.values.find("scene")->second;
  const std::string& trajectory_name = flags.values.find("trajectory")->second;
  const std::optional<core::sim::Scene> scene = core::sim::SceneByName(scene_name);
  if (!scene)
    return report.Usage("--scene: unknown scene '" + scene_name + "' (room | corridor | wall)");
  const std::optional<core::Trajectory> trajectory = core::sim::TrajectoryByName(trajectory_name);
  if (!trajectory)
    return report.Usage("--trajectory: unknown trajectory '" + trajectory_name +
                        "' (stationary | lateral | forward | robot-run)");
  int width = 0, height = 0, seed = 0;
  for (const std::string& error : {GetInt(flags, "width", 64, 1, kMaxWidth, &width),
                                   GetInt(flags, "height", 64, 1, kMaxHeight, &height),
                                   GetInt(flags, "seed", 1, 0, 2147483647, &seed)})
    if (!error.empty()) return report.Usage(error);
  // The wall is 1 m away: at the room's exposure it saturates every pixel (no frame usable).
  const FlagNumber exposure = GetDouble(flags, "exposure", scene_name == "wall" ? 1.0 : 3.0);
  if (!exposure.ok()) return report.Usage(exposure.error);
  if (!(exposure.value > 0)) return report.Usage("--exposure: must be positive");

  core::sim::Dp200Config config;
  config.camera = ScaledCamera(width, height);
  config.exposure = exposure.value;
  config.with_noise = !flags.Has("noise-free");
  config.seed = static_cast<uint64_t>(seed);

  io::SensorDescription sensor;
  sensor.name = "dp200-sim";
  sensor.camera = config.camera;
  sensor.depth_scale = kSimDepthScale;
  sensor.intensity_scale = kSimIntensityScale;
  sensor.invalid_raw_values = {0};
  sensor.noise = config.noise;
  // Noise-free frames carry no bias either: a sensor file that promised one would make `track`
  // subtract a bias that is not there.
  if (!config.with_noise) sensor.noise.bias_of_intensity = core::CubicSpline();

  const std::string& out_dir = flags.positional[0];
  io::DatasetCreateResult created = io::DatasetWriter::Create(out_dir, sensor);
  if (!created.ok()) {
    std::fprintf(stderr, "sightline simulate: %s\n", created.error.c_str());
    return kExitFailure;
  }
  io::DatasetWriter& writer = *created.writer;
  core::sim::Dp200Simulator simulator(config);

  const int frames = static_cast<int>(trajectory->size());
  const int progress_every = std::max(1, frames / 10);
  const auto start = std::chrono::steady_clock::now();
  int64_t valid_pixels = 0;
  for (int i = 0; i < frames; ++i) {
    const core::StampedPose& pose = (*trajectory)[i];
    core::RangeImage image = simulator.Capture(*scene, pose.T_world_sensor);
    image.t_capture_ns = std::llround(pose.t_s * 1e9);
    valid_pixels += image.ValidCount();
    const std::string error = writer.WriteFrame(image);
    if (!error.empty()) {
      std::fprintf(stderr, "sightline simulate: %s (%d of %d frames written to %s)\n",
                   error.c_str(), i, frames, out_dir.c_str());
      return kExitFailure;
    }
    if ((i + 1) % progress_every == 0 && i + 1 < frames) {
      const double ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
              .count();
      std::fprintf(stderr, "simulate: %d/%d frames, %.1f ms/frame\n", i + 1, frames, ms / (i + 1));
    }
  }
  const std::string gt_error = writer.WriteGroundTruth(*trajectory);
  if (!gt_error.empty()) {
    std::fprintf(stderr, "sightline simulate: %s (%d frames written to %s, no ground truth)\n",
                 gt_error.c_str(), frames, out_dir.c_str());
    return kExitFailure;
  }
  const double valid_percent =
      frames > 0 ? 100.0 * valid_pixels / (static_cast<double>(frames) * width * height) : 0.0;
  std::printf("simulate: %d frames (%s, %s, %dx%d, exposure %g%s), %.1f%% valid pixels -> %s\n",
              frames, scene_name.c_str(), trajectory_name.c_str(), width, height, exposure.value,
              config.with_noise ? "" : ", noise-free", valid_percent, out_dir.c_str());
  if (valid_percent < 10)
    std::fprintf(stderr,
                 "simulate: warning: only %.1f%% of the pixels are valid (too dark or saturated:"
                 " try another --exposure)\n",
                 valid_percent);
  return kExitOk;
}

}  // namespace sightline::cli
