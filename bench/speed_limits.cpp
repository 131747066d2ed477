// The paper's speed-limit experiment (Figs. 10-13) on the DP200 simulator: two frames of the
// furnished room a sideways or forward step apart, 150 ms sampling (speed = step / 0.15 s),
// registered by the tracker; per step, the mean ICP iterations and the translation error over five
// noise seeds. The speed limit is the largest speed up to which every seed of every step converged
// with an error below 1 cm. Then the same speeds in motion: sequences that accelerate to the speed
// (RunSequence), where the motion prior carries it; and turns on the spot at increasing rates.
// Prints tables.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <string>
#include <vector>

#include "bench/bench_frames.hpp"
#include "core/se3.hpp"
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

// In motion: the robot accelerates from rest at kAccelerationMs2 along `direction` up to
// `speed_m_s` (or turns, at kAngularAccelerationDegS2 up to a rate), then cruises for
// kCruiseFrames frames, one frame every 150 ms. The tracker sees the whole sequence, so its motion
// prior can carry the speed. A speed passes when, for every seed, every frame is tracked and its
// frame-to-frame motion is within 1 cm and 1 deg of the truth.
constexpr double kAccelerationMs2 = 2.0;  // brisk for a wheeled robot: 0.3 m/s more per frame
constexpr double kAngularAccelerationDegS2 = 400;  // 60 deg/s more per frame
constexpr double kMaxRotationErrorDeg = 1.0;
constexpr int kCruiseFrames = 3;
constexpr int kSequenceSeeds = 3;

struct SequenceResult {
  int frames = 0;
  int good_seeds = 0;
  double max_step_error_m = 0;    // worst frame-to-frame translation error over frames and seeds
  double max_step_error_deg = 0;  // and rotation error
  double mean_iterations = 0;
};

double RotationDeg(const Eigen::Matrix3d& R) { return core::RotationAngle(R) * 180.0 / M_PI; }

// The coordinate (m or rad) travelled at each frame: from rest at `acceleration` up to `speed`,
// then kCruiseFrames frames at it.
std::vector<double> AccelerateThenCruise(double speed, double acceleration) {
  std::vector<double> along = {0};
  for (int cruising = 0; cruising < kCruiseFrames;) {
    const double t = static_cast<double>(along.size()) * kSamplingS;
    const double t_top = speed / acceleration;  // when the speed is reached
    along.push_back(t <= t_top ? 0.5 * acceleration * t * t
                               : 0.5 * speed * t_top + speed * (t - t_top));
    if (t > t_top) ++cruising;
  }
  return along;
}

SequenceResult RunSequence(const core::CameraModel& camera, const core::TrackerConfig& config,
                           const std::vector<Eigen::Isometry3d>& truth) {
  SequenceResult out;
  out.frames = static_cast<int>(truth.size());
  int tracked_frames = 0;
  for (int seed = 1; seed <= kSequenceSeeds; ++seed) {
    const core::sim::Dp200Config sensor = SensorConfig(camera, static_cast<uint64_t>(100 + seed));
    const std::vector<core::RangeImage> frames = RenderRoom(sensor, truth);
    core::Tracker tracker(camera, sensor.noise, config);
    Eigen::Isometry3d previous = Eigen::Isometry3d::Identity();
    bool good = true;
    for (size_t k = 0; k < frames.size(); ++k) {
      core::RangeImage frame = frames[k];
      frame.t_capture_ns = static_cast<int64_t>(k) * static_cast<int64_t>(kSamplingS * 1e9);
      const core::TrackedFrame f = tracker.Track(frame);
      if (k > 0) {
        const Eigen::Vector3d step_est = f.T_world_sensor.translation() - previous.translation();
        const Eigen::Vector3d step_true = truth[k].translation() - truth[k - 1].translation();
        const double error_m = (step_est - step_true).norm();
        const double error_deg =
            RotationDeg((previous.linear().transpose() * f.T_world_sensor.linear()).transpose() *
                        truth[k - 1].linear().transpose() * truth[k].linear());
        out.max_step_error_m = std::max(out.max_step_error_m, error_m);
        out.max_step_error_deg = std::max(out.max_step_error_deg, error_deg);
        good = good && f.tracked && error_m < kMaxErrorM && error_deg < kMaxRotationErrorDeg;
        out.mean_iterations += f.icp.iterations;
        ++tracked_frames;
      }
      previous = f.T_world_sensor;
    }
    out.good_seeds += good ? 1 : 0;
  }
  out.mean_iterations /= std::max(tracked_frames, 1);
  return out;
}

// An in-motion sweep over `speeds` (cm/s or deg/s, as `unit` says), the truth of each from
// `poses_at(speed)`; returns the largest speed up to which all passed.
double RunMotionSweep(const char* label, const char* unit, const core::CameraModel& camera,
                      const core::TrackerConfig& config, const std::vector<double>& speeds,
                      const std::function<std::vector<Eigen::Isometry3d>(double)>& poses_at) {
  std::printf("  %s\n", label);
  std::printf("  %5s %-5s %7s %10s %9s %15s %16s\n", "speed", unit, "frames", "iterations",
              "passed", "max step err cm", "max step err deg");
  double limit = 0;
  bool contiguous = true;
  for (double speed : speeds) {
    const SequenceResult r = RunSequence(camera, config, poses_at(speed));
    const bool pass = r.good_seeds == kSequenceSeeds;
    if (pass && contiguous) limit = speed;
    if (!pass) contiguous = false;
    std::printf("  %11.1f %7d %10.1f %7d/%d %15.2f %16.2f%s\n", speed, r.frames, r.mean_iterations,
                r.good_seeds, kSequenceSeeds, 100 * r.max_step_error_m, r.max_step_error_deg,
                pass ? "" : "  x");
    std::fflush(stdout);
  }
  return limit;
}

// Along `direction` from `start_m` at speed_cm_s, accelerating at kAccelerationMs2.
std::vector<Eigen::Isometry3d> StraightRun(const Eigen::Vector3d& start_m,
                                           const Eigen::Vector3d& direction, double speed_cm_s) {
  std::vector<Eigen::Isometry3d> truth;
  for (double d : AccelerateThenCruise(speed_cm_s / 100, kAccelerationMs2)) {
    const Eigen::Vector3d p = start_m + d * direction;
    truth.push_back(Translation(p.x(), p.y(), p.z()));
  }
  return truth;
}

// A turn on the spot at the room's viewpoint about the sensor's vertical axis (y) at rate_deg_s,
// accelerating at kAngularAccelerationDegS2.
std::vector<Eigen::Isometry3d> TurnOnTheSpot(double rate_deg_s) {
  std::vector<Eigen::Isometry3d> truth;
  for (double a :
       AccelerateThenCruise(rate_deg_s * M_PI / 180, kAngularAccelerationDegS2 * M_PI / 180)) {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix();
    truth.push_back(pose);
  }
  return truth;
}

struct Variant {
  std::string name;
  int width, height;
  core::TrackerConfig config;
};

// The in-motion sweeps (RunSequence) of every variant but the plain pyramid, and a summary.
void RunInMotion(const std::vector<Variant>& variants) {
  // In motion (sequences; see RunSequence). Sideways from x = -1.1 m, forward from z = -1.3 m of
  // the room, so the fastest runs still end 1 m short of the furniture and walls.
  const std::vector<double> motion_sideways = {30, 60, 90, 120, 150, 180, 210, 240};
  // Forward beyond 280 cm/s the run reaches the far wall of the room (too near for the sensor).
  const std::vector<double> motion_forward = {70, 140, 210, 280};
  std::printf(
      "\nIn motion: accelerating from rest at %.1f m/s^2 to the speed, then %d frames at it,"
      " %.0f ms sampling, %d seeds;\n'x' = some frame's motion was off by >= %.0f cm or %.0f deg,"
      " or not tracked\n\n",
      kAccelerationMs2, kCruiseFrames, 1000 * kSamplingS, kSequenceSeeds, 100 * kMaxErrorM,
      kMaxRotationErrorDeg);
  struct MotionRow {
    std::string name;
    int width, height;
    double sideways, forward;
  };
  std::vector<MotionRow> motion_rows;
  for (const Variant& v : variants) {
    if (v.name == "pyramid_levels=3") continue;  // the paper's variant and the default suffice
    const core::CameraModel camera = ScaledCamera(v.width, v.height);
    std::printf("== %s, %dx%d\n", v.name.c_str(), v.width, v.height);
    MotionRow row{v.name, v.width, v.height, 0, 0};
    row.sideways =
        RunMotionSweep("sideways (x)", "cm/s", camera, v.config, motion_sideways, [](double speed) {
          return StraightRun({-1.1, 0, 0}, Eigen::Vector3d::UnitX(), speed);
        });
    row.forward =
        RunMotionSweep("forward (z)", "cm/s", camera, v.config, motion_forward, [](double speed) {
          return StraightRun({0, 0, -1.3}, Eigen::Vector3d::UnitZ(), speed);
        });
    motion_rows.push_back(row);
    std::printf("\n");
  }
  std::printf("Summary in motion: speed limit, cm/s (every speed up to it passed)\n");
  std::printf("%-18s %9s %14s %14s\n", "config", "res", "sideways", "forward");
  for (const MotionRow& r : motion_rows) {
    char res[32];
    std::snprintf(res, sizeof res, "%dx%d", r.width, r.height);
    std::printf("%-18s %9s %14.0f %14.0f\n", r.name.c_str(), res, r.sideways, r.forward);
  }
}

// Turning on the spot (TurnOnTheSpot) at increasing rates, and a summary.
void RunTurning(const std::vector<Variant>& variants) {
  const std::vector<double> rates_deg_s = {30, 60, 90, 120, 150, 180};
  std::printf(
      "\nTurning on the spot about the vertical axis: accelerating from rest at %.0f deg/s^2 to"
      " the rate, then %d frames at it, %.0f ms sampling, %d seeds;\n'x' = some frame's motion"
      " was off by >= %.0f cm or %.0f deg, or not tracked\n\n",
      kAngularAccelerationDegS2, kCruiseFrames, 1000 * kSamplingS, kSequenceSeeds, 100 * kMaxErrorM,
      kMaxRotationErrorDeg);
  std::vector<std::pair<const Variant*, double>> limits;
  for (const Variant& v : variants) {
    if (v.name == "pyramid_levels=3") continue;
    const core::CameraModel camera = ScaledCamera(v.width, v.height);
    std::printf("== %s, %dx%d\n", v.name.c_str(), v.width, v.height);
    limits.emplace_back(&v, RunMotionSweep("turning (about y)", "deg/s", camera, v.config,
                                           rates_deg_s, TurnOnTheSpot));
    std::printf("\n");
  }
  std::printf("Summary turning: rate limit, deg/s (every rate up to it passed)\n");
  std::printf("%-18s %9s %14s\n", "config", "res", "turn rate");
  for (const auto& [v, limit] : limits) {
    char res[32];
    std::snprintf(res, sizeof res, "%dx%d", v->width, v->height);
    std::printf("%-18s %9s %14.0f\n", v->name.c_str(), res, limit);
  }
}

}  // namespace
}  // namespace sightline::bench

namespace {

void PrintUsage(std::FILE* to) {
  std::fprintf(to,
               "usage: sightline_bench_speed [--from-rest | --in-motion | --turning]"
               " [--max-samples N]\n"
               "  the speed-limit sweeps (docs/benchmarks.md); all when no sweep is named\n"
               "  --max-samples N  the default's ICP sample budget in sensor pixels (default %d;"
               " 0 = every pixel)\n",
               sightline::core::DefaultTrackerConfig().icp.max_samples);
}

}  // namespace

int main(int argc, char** argv) {
  sightline::io::KeepFrameBuffersMapped();
  std::string mode;
  int max_samples = sightline::core::DefaultTrackerConfig().icp.max_samples;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      PrintUsage(stdout);
      return 0;
    }
    if (arg == "--max-samples") {
      char* end = nullptr;
      const long n = i + 1 < argc ? std::strtol(argv[i + 1], &end, 10) : -1;
      if (i + 1 >= argc || end == argv[i + 1] || *end != '\0' || n < 0 || n > 10'000'000) {
        std::fprintf(stderr, "sightline_bench_speed: --max-samples needs an integer 0..10000000\n");
        return 2;
      }
      max_samples = static_cast<int>(n);
      ++i;
      continue;
    }
    if ((arg == "--from-rest" || arg == "--in-motion" || arg == "--turning") && mode.empty()) {
      mode = arg;
      continue;
    }
    std::fprintf(stderr, "sightline_bench_speed: unexpected argument '%s'\n", arg.c_str());
    PrintUsage(stderr);
    return 2;
  }
  const bool from_rest = mode.empty() || mode == "--from-rest";
  const bool in_motion = mode.empty() || mode == "--in-motion";
  const bool turning = mode.empty() || mode == "--turning";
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
  // degeneracy freeze, recovery, frame-to-model. With two frames the prior has no motion to
  // extrapolate yet, so this measures what the rest adds to a step from rest.
  core::TrackerConfig best = core::DefaultTrackerConfig();
  best.icp.max_samples = max_samples;
  core::TrackerConfig no_model = best;  // `sightline track --no-model`
  no_model.model = false;
  const std::vector<Variant> variants = {
      {"paper (1 level)", 64, 64, paper},
      {"pyramid_levels=3", 64, 64, pyramid},
      {"default", 64, 64, best},
      {"default --no-model", 64, 64, no_model},
      {"paper (1 level)", 160, 120, paper},
      {"pyramid_levels=3", 160, 120, pyramid},
      {"default", 160, 120, best},
      {"default --no-model", 160, 120, no_model},
  };

  if (from_rest) {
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
  }
  if (in_motion) RunInMotion(variants);
  if (turning) RunTurning(variants);
  return 0;
}
