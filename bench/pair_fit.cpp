// How well two frames of a dataset agree under the relative pose each trajectory gives them, by
// the tracker's own measure: frame B's samples carried along frame A's lines of sight
// (core::AlignLineOfSight with no iteration), counted as paired within --within-m, with the RMS of
// the point-to-plane residual over those pairs. A last row aligns the pair from the identity,
// which is what the depth data alone prefers.
//
// A reference trajectory made by another tracker (7-Scenes' KinectFusion poses) can jump where
// the camera did not: at the jump its relative pose pairs far fewer samples than the estimate's
// (bench/peers.sh runs this at each jump bench/reference_steps.py finds). With --gap, the pairs
// are frames G apart all along the run, and a summary compares each trajectory with the first:
// drift of either shows as pairs farther apart that agree less.
//
// Usage: sightline_bench_pair_fit DATASET_DIR [--sensor NAME|FILE] (--pair A:B ... | --gap G
//                                 [--every N]) [--within-m M] TRAJECTORY.tum [TRAJECTORY.tum ...]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "bench/dataset_argument.hpp"
#include "core/line_of_sight_icp.hpp"
#include "core/range_correction.hpp"
#include "core/se3.hpp"
#include "core/surface_frame.hpp"
#include "core/tum_format.hpp"
#include "io/dataset.hpp"

namespace {

using namespace sightline;

constexpr double kMaxStampDiffS = 0.02;  // a pose belongs to the frame within this of its stamp

void Usage(FILE* out) {
  std::fprintf(out,
               "usage: sightline_bench_pair_fit DATASET_DIR [--sensor NAME|FILE]\n"
               "                                (--pair A:B [--pair A:B ...] | --gap G [--every "
               "N])\n"
               "                                [--within-m M] TRAJECTORY.tum [...]\n"
               "  For frames A and B (0-based indices into the dataset), the share of B's "
               "samples that\n"
               "  pair with A along A's lines of sight within M (default 0.01 m) under each "
               "trajectory's\n"
               "  relative pose, and the RMS point-to-plane residual of those pairs; a last row "
               "aligns\n"
               "  the pair from the identity (what the depth alone prefers).\n"
               "  --gap G: the pairs i:i+G for i = 0, N, 2N, ... (--every, default 5) along the "
               "whole run,\n"
               "  then a summary of each trajectory against the first: its mean share, and in "
               "how many\n"
               "  pairs it pairs more or fewer.\n");
}

struct Options {
  std::string dataset;
  const char* sensor = nullptr;
  std::vector<std::pair<int, int>> pairs;
  int gap = 0;  // > 0: pairs i:i+gap, every `every` frames
  int every = 5;
  double within_m = 0.01;
  std::vector<std::string> trajectories;
};

std::optional<std::pair<int, int>> ParsePair(const std::string& text) {
  const size_t colon = text.find(':');
  if (colon == std::string::npos) return std::nullopt;
  char* end = nullptr;
  const long a = std::strtol(text.c_str(), &end, 10);
  if (end != text.c_str() + colon) return std::nullopt;
  const long b = std::strtol(text.c_str() + colon + 1, &end, 10);
  if (*end != '\0' || colon + 1 == text.size() || a < 0 || b < 0 || a == b) return std::nullopt;
  return std::make_pair(static_cast<int>(a), static_cast<int>(b));
}

// Options, or nullopt after printing what is wrong.
std::optional<Options> ParseOptions(int argc, char** argv) {
  Options options;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    if (arg == "--help" || arg == "-h") {
      Usage(stdout);
      std::exit(0);
    } else if (arg == "--sensor" && has_value) {
      options.sensor = argv[++i];
    } else if (arg == "--pair" && has_value) {
      const std::optional<std::pair<int, int>> pair = ParsePair(argv[++i]);
      if (!pair) {
        std::fprintf(stderr,
                     "sightline_bench_pair_fit: --pair wants A:B, two different frame "
                     "indices >= 0, got '%s'\n",
                     argv[i]);
        return std::nullopt;
      }
      options.pairs.push_back(*pair);
    } else if ((arg == "--gap" || arg == "--every") && has_value) {
      char* end = nullptr;
      const long value = std::strtol(argv[++i], &end, 10);
      if (*end != '\0' || value < 1 || value > 1'000'000) {
        std::fprintf(stderr, "sightline_bench_pair_fit: %s wants a frame count >= 1, got '%s'\n",
                     arg.c_str(), argv[i]);
        return std::nullopt;
      }
      (arg == "--gap" ? options.gap : options.every) = static_cast<int>(value);
    } else if (arg == "--within-m" && has_value) {
      char* end = nullptr;
      options.within_m = std::strtod(argv[++i], &end);
      if (*end != '\0' || !(options.within_m > 0)) {
        std::fprintf(stderr, "sightline_bench_pair_fit: --within-m wants metres > 0, got '%s'\n",
                     argv[i]);
        return std::nullopt;
      }
    } else if (!arg.empty() && arg[0] == '-') {
      std::fprintf(stderr, "sightline_bench_pair_fit: unknown option or missing value: %s\n",
                   arg.c_str());
      return std::nullopt;
    } else if (options.dataset.empty()) {
      options.dataset = arg;
    } else {
      options.trajectories.push_back(arg);
    }
  }
  if (options.dataset.empty() || (options.pairs.empty() && options.gap == 0) ||
      options.trajectories.empty()) {
    Usage(stderr);
    return std::nullopt;
  }
  if (!options.pairs.empty() && options.gap > 0) {
    std::fprintf(stderr, "sightline_bench_pair_fit: --pair and --gap exclude each other\n");
    return std::nullopt;
  }
  return options;
}

// The pose of each frame index that a pose of `trajectory` is stamped within kMaxStampDiffS of.
std::map<int, Eigen::Isometry3d> PosesByFrame(const core::Trajectory& trajectory,
                                              const std::vector<double>& frame_stamps_s) {
  std::map<int, Eigen::Isometry3d> poses;
  for (const core::StampedPose& pose : trajectory) {
    int best = -1;
    double best_diff = kMaxStampDiffS;
    for (size_t i = 0; i < frame_stamps_s.size(); ++i) {
      const double diff = std::abs(frame_stamps_s[i] - pose.t_s);
      if (diff <= best_diff) best = static_cast<int>(i), best_diff = diff;
    }
    if (best >= 0) poses[best] = pose.T_world_sensor;
  }
  return poses;
}

std::optional<core::SurfaceFrame> LoadSurface(const io::DatasetReader& dataset, int index) {
  const io::FrameLoadResult frame = dataset.LoadFrame(index);
  if (!frame.ok()) {
    std::fprintf(stderr, "sightline_bench_pair_fit: %s\n", frame.error.c_str());
    return std::nullopt;
  }
  const io::SensorDescription& sensor = dataset.Sensor();
  const core::RangeImage image = core::CorrectRange(frame.image, sensor.noise).image;
  return core::PrepareSurface(image, sensor.camera, sensor.noise);
}

// Prints the row and returns its paired share, %.
double PrintRow(const char* name, const Eigen::Isometry3d& T_a_b, const core::SurfaceFrame& a,
                const core::SurfaceFrame& b, const core::IcpConfig& measure) {
  const core::IcpResult fit = core::AlignLineOfSight(b, a, T_a_b, measure);
  const double turn_deg = core::RotationAngle(T_a_b.linear()) * 180.0 / M_PI;
  const double paired = fit.samples ? 100.0 * fit.inliers / fit.samples : 0.0;
  std::printf("  %-40s %8.1f %8.2f %8.1f %8.2f\n", name, 1000.0 * T_a_b.translation().norm(),
              turn_deg, paired, 1000.0 * fit.rms_residual_m);
  return paired;
}

// Each trajectory against the first over the pairs both have poses for (--gap).
void PrintSummary(const std::vector<std::string>& names,
                  const std::vector<std::vector<std::optional<double>>>& paired) {
  std::printf("summary over %zu pairs, against %s\n", paired.front().size(), names[0].c_str());
  std::printf("  %-40s %8s %8s %8s %12s\n", "trajectory", "pairs", "paired %", "more in",
              "fewer in");
  for (size_t t = 0; t < names.size(); ++t) {
    int pairs = 0, more = 0, fewer = 0;
    double sum = 0;
    for (size_t p = 0; p < paired[t].size(); ++p) {
      if (!paired[t][p] || !paired[0][p]) continue;
      ++pairs;
      sum += *paired[t][p];
      more += *paired[t][p] > *paired[0][p] ? 1 : 0;
      fewer += *paired[t][p] < *paired[0][p] ? 1 : 0;
    }
    std::printf("  %-40s %8d %8.1f %8d %12d\n", names[t].c_str(), pairs, pairs ? sum / pairs : 0.0,
                more, fewer);
  }
}

}  // namespace

int main(int argc, char** argv) {
  const std::optional<Options> options = ParseOptions(argc, argv);
  if (!options) return 2;
  std::string error;
  const std::optional<io::DatasetReader> opened =
      bench::OpenDatasetArgument(options->dataset, options->sensor, &error);
  if (!opened) {
    std::fprintf(stderr, "sightline_bench_pair_fit: %s\n", error.c_str());
    return 1;
  }
  const io::DatasetReader& dataset = *opened;

  std::vector<std::map<int, Eigen::Isometry3d>> poses;
  for (const std::string& path : options->trajectories) {
    std::ifstream in(path);
    if (!in) {
      std::fprintf(stderr, "sightline_bench_pair_fit: cannot read %s\n", path.c_str());
      return 1;
    }
    const core::TumReadResult read = core::ReadTum(in);
    if (!read.ok()) {
      std::fprintf(stderr, "sightline_bench_pair_fit: %s: %s\n", path.c_str(), read.error.c_str());
      return 1;
    }
    poses.push_back(PosesByFrame(read.trajectory, dataset.TimestampsS()));
  }

  // Every valid pixel of B is a sample, all weighted alike: the count is a plain share.
  core::IcpConfig measure;
  measure.max_iterations = 0;
  measure.max_distance_m = options->within_m;
  measure.weighting = core::Weighting::kNone;
  core::IcpConfig align;  // the tracker's single-level defaults, from the identity
  align.max_iterations = 60;

  std::vector<std::pair<int, int>> pairs = options->pairs;
  for (int a = 0; options->gap > 0 && a + options->gap < dataset.FrameCount(); a += options->every)
    pairs.emplace_back(a, a + options->gap);
  if (pairs.empty()) {
    std::fprintf(stderr, "sightline_bench_pair_fit: --gap %d: the dataset has only %d frames\n",
                 options->gap, dataset.FrameCount());
    return 1;
  }
  std::vector<std::string> names;
  for (const std::string& path : options->trajectories)
    names.push_back(std::filesystem::path(path).filename());
  // paired[t][p]: trajectory t's share for pair p, none where it has no pose.
  std::vector<std::vector<std::optional<double>>> paired(names.size());
  for (const auto& [a, b] : pairs) {
    if (a >= dataset.FrameCount() || b >= dataset.FrameCount()) {
      std::fprintf(stderr, "sightline_bench_pair_fit: pair %d:%d: the dataset has %d frames\n", a,
                   b, dataset.FrameCount());
      return 1;
    }
    const std::optional<core::SurfaceFrame> frame_a = LoadSurface(dataset, a);
    const std::optional<core::SurfaceFrame> frame_b = LoadSurface(dataset, b);
    if (!frame_a || !frame_b) return 1;
    std::printf(
        "frames %d -> %d: frame %d's samples along frame %d's lines of sight, paired "
        "within %.1f cm\n",
        b, a, b, a, 100.0 * options->within_m);
    std::printf("  %-40s %8s %8s %8s %8s\n", "relative pose from", "step mm", "turn deg",
                "paired %", "rms mm");
    for (size_t t = 0; t < names.size(); ++t) {
      const auto pose_a = poses[t].find(a), pose_b = poses[t].find(b);
      if (pose_a == poses[t].end() || pose_b == poses[t].end()) {
        std::printf("  %-40s (no pose for frame %d)\n", names[t].c_str(),
                    pose_a == poses[t].end() ? a : b);
        paired[t].push_back(std::nullopt);
        continue;
      }
      paired[t].push_back(PrintRow(names[t].c_str(), pose_a->second.inverse() * pose_b->second,
                                   *frame_a, *frame_b, measure));
    }
    const core::IcpResult free =
        core::AlignLineOfSight(*frame_b, *frame_a, Eigen::Isometry3d::Identity(), align);
    PrintRow(free.converged ? "(ICP from the identity)" : "(ICP from the identity, unconverged)",
             free.T_scene_model, *frame_a, *frame_b, measure);
  }
  if (options->gap > 0) PrintSummary(names, paired);
  return 0;
}
