// The paper's speed-limit experiment (Figs. 10-13) on the DP200 simulator: two frames of the
// furnished room a sideways or forward step apart, 150 ms sampling (speed = step / 0.15 s),
// registered by the tracker; per step, the mean ICP iterations and the translation error over five
// noise seeds. The speed limit is the largest speed up to which every seed of every step converged
// with an error below 1 cm. Prints tables; takes no arguments.
#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "bench/bench_frames.hpp"
#include "core/tracker.hpp"
#include "io/frame_memory.hpp"

namespace sightline::bench {
namespace {

constexpr double kSamplingS = 0.15;  // the paper's 150 ms between frames
constexpr double kMaxErrorM = 0.01;  // per-frame accuracy the paper's limit is judged by
constexpr int kSeeds = 5;

struct StepResult {
  double step_m = 0;
  double mean_iterations = 0;
  double mean_error_m = 0;
  double max_error_m = 0;
  int converged = 0;  // seeds that converged
  int good = 0;       // seeds that converged with error < kMaxErrorM
};

StepResult RunStep(const core::CameraModel& camera, const core::TrackerConfig& config,
                   const Eigen::Vector3d& step_m) {
  StepResult out;
  out.step_m = step_m.norm();
  for (int seed = 1; seed <= kSeeds; ++seed) {
    const core::sim::Dp200Config sensor = SensorConfig(camera, static_cast<uint64_t>(seed));
    const std::vector<core::RangeImage> frames =
        RenderRoom(sensor, {Translation(0, 0, 0), Translation(step_m.x(), step_m.y(), step_m.z())});
    core::Tracker tracker(camera, sensor.noise, config);
    tracker.Track(frames[0]);
    const core::TrackedFrame f = tracker.Track(frames[1]);
    const double error_m = (f.T_world_sensor.translation() - step_m).norm();
    out.mean_iterations += f.icp.iterations;
    out.mean_error_m += error_m;
    out.max_error_m = std::max(out.max_error_m, error_m);
    out.converged += f.tracked ? 1 : 0;
    out.good += (f.tracked && error_m < kMaxErrorM) ? 1 : 0;
  }
  out.mean_iterations /= kSeeds;
  out.mean_error_m /= kSeeds;
  return out;
}

struct Limit {
  double contiguous_speed_cm_s = 0;  // every step up to this one passed
  double largest_pass_cm_s = 0;      // largest step that passed at all (may be past a failure)
};

// Runs the steps along `direction` and prints one table; returns the speed limits.
Limit RunDirection(const char* label, const core::CameraModel& camera,
                   const core::TrackerConfig& config, const Eigen::Vector3d& direction,
                   const std::vector<double>& steps_cm) {
  std::printf("  %s\n", label);
  std::printf("  %8s %10s %10s %9s %12s %11s\n", "step cm", "speed cm/s", "iterations", "converged",
              "mean err cm", "max err cm");
  Limit limit;
  bool contiguous = true;
  for (double step_cm : steps_cm) {
    const StepResult r = RunStep(camera, config, direction * (step_cm / 100));
    const double speed_cm_s = step_cm / kSamplingS;
    const bool pass = r.good == kSeeds;
    if (pass && contiguous) limit.contiguous_speed_cm_s = speed_cm_s;
    if (pass) limit.largest_pass_cm_s = speed_cm_s;
    if (!pass) contiguous = false;
    std::printf("  %8.1f %10.1f %10.1f %7d/%d %12.2f %11.2f%s\n", step_cm, speed_cm_s,
                r.mean_iterations, r.converged, kSeeds, 100 * r.mean_error_m, 100 * r.max_error_m,
                pass ? "" : "  x");
    std::fflush(stdout);
  }
  return limit;
}

struct Variant {
  std::string name;
  int width, height;
  core::TrackerConfig config;
};

}  // namespace
}  // namespace sightline::bench

int main() {
  sightline::io::KeepFrameBuffersMapped();
  using namespace sightline;
  using namespace sightline::bench;
  std::vector<double> sideways_cm, forward_cm;
  // The paper's ranges are 0.5..9 cm sideways and 1..30 cm forward; both are extended (to 15 and
  // 45 cm) so that a limit beyond the paper's range is still found.
  // Sideways further, in 1 cm steps past 15 cm, to 30 cm (200 cm/s): the issue-5 target is
  // 150 cm/s sideways and 280 cm/s forward.
  for (double s = 0.5; s <= 15.0 + 1e-9; s += 0.5) sideways_cm.push_back(s);
  for (double s = 16.0; s <= 30.0 + 1e-9; s += 1.0) sideways_cm.push_back(s);
  for (double s = 1.0; s <= 45.0 + 1e-9; s += 1.0) forward_cm.push_back(s);

  const core::TrackerConfig paper;  // one level, zero-motion start at the previous pose
  core::TrackerConfig pyramid;
  pyramid.pyramid_levels = 3;
  // The default tracker (core::DefaultTrackerConfig): pyramid, prior, keyframes, inv-var, Huber,
  // degeneracy freeze, recovery. With two frames the prior has no motion to extrapolate yet, so
  // this measures what the rest adds to a step from rest.
  const core::TrackerConfig best = core::DefaultTrackerConfig();
  const std::vector<Variant> variants = {
      {"paper (1 level)", 64, 64, paper},
      {"pyramid_levels=3", 64, 64, pyramid},
      {"default", 64, 64, best},
      {"paper (1 level)", 160, 120, paper},
      {"pyramid_levels=3", 160, 120, pyramid},
      {"default", 160, 120, best},
  };

  std::printf(
      "Speed limits on the DP200 simulator: FurnishedRoom, exposure 3, noise on, %d seeds,"
      " %.0f ms sampling;\n'x' = not every seed converged with error < %.0f cm\n\n",
      kSeeds, 1000 * kSamplingS, 100 * kMaxErrorM);
  struct Row {
    std::string name;
    int width, height;
    Limit sideways, forward;
  };
  std::vector<Row> rows;
  for (const Variant& v : variants) {
    const core::CameraModel camera = ScaledCamera(v.width, v.height);
    std::printf("== %s, %dx%d\n", v.name.c_str(), v.width, v.height);
    Row row{v.name, v.width, v.height, {}, {}};
    row.sideways =
        RunDirection("sideways (x)", camera, v.config, Eigen::Vector3d::UnitX(), sideways_cm);
    row.forward =
        RunDirection("forward (z)", camera, v.config, Eigen::Vector3d::UnitZ(), forward_cm);
    rows.push_back(row);
    std::printf("\n");
  }
  std::printf(
      "Summary: speed limit, cm/s (every step up to it passed; in brackets the largest"
      " passing step if a failure came first; '>=' = no failure within the range)\n");
  std::printf("%-18s %9s %14s %14s\n", "config", "res", "sideways", "forward");
  std::printf("%-18s %9s %14s %14s\n", "paper (DP200)", "64x64", "30", "140");
  const double max_sideways_cm_s = sideways_cm.back() / kSamplingS;
  const double max_forward_cm_s = forward_cm.back() / kSamplingS;
  for (Row& r : rows) {
    char res[32], side[48], fwd[48];
    std::snprintf(res, sizeof res, "%dx%d", r.width, r.height);
    std::snprintf(side, sizeof side,
                  r.sideways.largest_pass_cm_s > r.sideways.contiguous_speed_cm_s ? "%.1f [%.1f]"
                  : r.sideways.contiguous_speed_cm_s >= max_sideways_cm_s - 1e-6  ? ">=%.1f"
                                                                                  : "%.1f",
                  r.sideways.contiguous_speed_cm_s, r.sideways.largest_pass_cm_s);
    std::snprintf(fwd, sizeof fwd,
                  r.forward.largest_pass_cm_s > r.forward.contiguous_speed_cm_s ? "%.1f [%.1f]"
                  : r.forward.contiguous_speed_cm_s >= max_forward_cm_s - 1e-6  ? ">=%.1f"
                                                                                : "%.1f",
                  r.forward.contiguous_speed_cm_s, r.forward.largest_pass_cm_s);
    std::printf("%-18s %9s %14s %14s\n", r.name.c_str(), res, side, fwd);
  }
  return 0;
}
