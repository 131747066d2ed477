// `sightline simulate OUT_DIR --scene S --trajectory T [...]`: a simulated dataset folder
// (io/dataset.hpp layout) with depth (+ intensity for the DP200) PNGs, ground truth and
// sensor.json, from the DP200 time-of-flight simulator or a Kinect-class depth camera.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>

#include "clients/cli/commands.hpp"
#include "clients/cli/flags.hpp"
#include "core/sim/depth_camera_simulator.hpp"
#include "core/sim/dp200_simulator.hpp"
#include "core/sim/scenes.hpp"
#include "core/sim/sim_trajectories.hpp"
#include "io/dataset.hpp"

namespace sightline::cli {
namespace {

// 16-bit raw range = metres * 5000: 0.2 mm steps, 13.1 m full scale, above the DP200's 7.49 m
// unambiguous range (c / 2f at 20 MHz) and the depth camera's 4.5 m, so every simulated range
// fits (the TUM RGB-D benchmark stores its Kinect depth at the same scale).
constexpr double kSimDepthScale = 5000;
// Raw intensity = intensity * 100: keeps two decimals; the saturation clamp (400) is raw 40000.
constexpr double kSimIntensityScale = 100;
constexpr int kMaxWidth = 640;
constexpr int kMaxHeight = 480;

constexpr FlagSpec kSimulateFlags[] = {
    {"scene", "S", "room | corridor | wall (required)"},
    {"trajectory", "T", "stationary | lateral | forward | robot-run (required)"},
    {"sensor", "NAME",
     "dp200 (default: time-of-flight, radial range + intensity) | kinect (structured-light "
     "depth camera: z-depth, no intensity, axial noise sigma(z) on a 1/8 px disparity grid, "
     "0.5-4.5 m)"},
    {"width", "W", "image width in pixels, 1..640 (default 64; 640 for kinect)"},
    {"height", "H", "image height in pixels, 1..480 (default 64; 480 for kinect)"},
    {"seed", "N", "noise generator seed, integer >= 0 (default 1)"},
    {"exposure", "E",
     "dp200 only: relative exposure; intensity scales with it (default 3; 1 for the wall, which "
     "is 1 m away)"},
    {"noise-free", "", "exact ranges: no noise and no bias (validity window kept)"},
};

void PrintSimulateUsage(std::FILE* out) {
  std::fprintf(out,
               "usage: sightline simulate OUT_DIR --scene room|corridor|wall --trajectory "
               "stationary|lateral|forward|robot-run\n"
               "                          [--sensor dp200|kinect] [--width W] [--height H] "
               "[--seed N] [--exposure E]\n                          [--noise-free]\n"
               "Simulates a DP200 time-of-flight sensor or a Kinect-class depth camera (core/sim) "
               "and writes a\ndataset folder: depth/ (and for the DP200 intensity/) 16-bit PNGs, "
               "depth.txt, intensity.txt,\ngroundtruth.txt and sensor.json (the DP200: radial "
               "range, the simulator's noise model, 100 raw\nunits per intensity unit; kinect: "
               "z-depth, the Kinect depth noise model; both 5000 raw units per\nmetre). Other "
               "sizes than the sensor's own (64x64, 640x480) keep its field of view (fx, fy,\n"
               "cx, cy scaled per axis).\n\n%s",
               FormatFlagHelp(kSimulateFlags).c_str());
}

// `base` resized to width x height with the same field of view on each axis.
core::CameraModel ScaledCamera(const core::CameraModel& base, int width, int height) {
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
  const std::string sensor_name =
      flags.Has("sensor") ? flags.values.find("sensor")->second : "dp200";
  if (sensor_name != "dp200" && sensor_name != "kinect")
    return report.Usage("--sensor: expected dp200 | kinect, got '" + sensor_name + "'");
  const bool kinect = sensor_name == "kinect";
  if (kinect && flags.Has("exposure"))
    return report.Usage("--exposure sets the DP200's light; the kinect has none to set");
  const core::CameraModel native = kinect ? core::TumKinectCamera() : core::CameraModel{};
  int width = 0, height = 0, seed = 0;
  for (const std::string& error : {GetInt(flags, "width", native.width, 1, kMaxWidth, &width),
                                   GetInt(flags, "height", native.height, 1, kMaxHeight, &height),
                                   GetInt(flags, "seed", 1, 0, 2147483647, &seed)})
    if (!error.empty()) return report.Usage(error);
  // The wall is 1 m away: at the room's exposure it saturates every pixel (no frame usable).
  const FlagNumber exposure = GetDouble(flags, "exposure", scene_name == "wall" ? 1.0 : 3.0);
  if (!exposure.ok()) return report.Usage(exposure.error);
  if (!(exposure.value > 0)) return report.Usage("--exposure: must be positive");

  io::SensorDescription sensor;
  sensor.camera = ScaledCamera(native, width, height);
  sensor.depth_scale = kSimDepthScale;
  sensor.invalid_raw_values = {0};
  const bool with_noise = !flags.Has("noise-free");
  // One of the two simulators, behind one capture call.
  std::optional<core::sim::Dp200Simulator> dp200;
  std::optional<core::sim::DepthCameraSimulator> depth_camera;
  if (kinect) {
    core::sim::DepthCameraConfig config;
    config.camera = sensor.camera;
    config.with_noise = with_noise;
    config.seed = static_cast<uint64_t>(seed);
    sensor.name = "kinect-sim";
    sensor.intensity_scale = 1;
    sensor.noise = config.noise;
    depth_camera.emplace(config);
  } else {
    core::sim::Dp200Config config;
    config.camera = sensor.camera;
    config.exposure = exposure.value;
    config.with_noise = with_noise;
    config.seed = static_cast<uint64_t>(seed);
    sensor.name = "dp200-sim";
    sensor.intensity_scale = kSimIntensityScale;
    sensor.noise = config.noise;
    // Noise-free frames carry no bias either: a sensor file that promised one would make `track`
    // subtract a bias that is not there.
    if (!config.with_noise) sensor.noise.bias_of_intensity = core::CubicSpline();
    dp200.emplace(config);
  }
  auto capture = [&](const Eigen::Isometry3d& T_world_sensor) {
    return dp200 ? dp200->Capture(*scene, T_world_sensor)
                 : depth_camera->Capture(*scene, T_world_sensor);
  };

  const std::string& out_dir = flags.positional[0];
  io::DatasetCreateResult created = io::DatasetWriter::Create(out_dir, sensor);
  if (!created.ok()) {
    std::fprintf(stderr, "sightline simulate: %s\n", created.error.c_str());
    return kExitFailure;
  }
  io::DatasetWriter& writer = *created.writer;

  const int frames = static_cast<int>(trajectory->size());
  const int progress_every = std::max(1, frames / 10);
  const auto start = std::chrono::steady_clock::now();
  int64_t valid_pixels = 0;
  for (int i = 0; i < frames; ++i) {
    const core::StampedPose& pose = (*trajectory)[i];
    core::RangeImage image = capture(pose.T_world_sensor);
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
  char light[64];  // the DP200's exposure, or which sensor it was
  std::snprintf(light, sizeof light, kinect ? "kinect" : "exposure %g", exposure.value);
  std::printf("simulate: %d frames (%s, %s, %dx%d, %s%s), %.1f%% valid pixels -> %s\n", frames,
              scene_name.c_str(), trajectory_name.c_str(), width, height, light,
              with_noise ? "" : ", noise-free", valid_percent, out_dir.c_str());
  if (valid_percent < 10)
    std::fprintf(stderr, "simulate: warning: only %.1f%% of the pixels are valid (%s)\n",
                 valid_percent,
                 kinect ? "the scene lies mostly outside the camera's 0.5-4.5 m"
                        : "too dark or saturated: try another --exposure");
  return kExitOk;
}

}  // namespace sightline::cli
