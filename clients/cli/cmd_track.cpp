// `sightline track DATASET_DIR -o trajectory.tum [...]`: the offline pipeline of the paper on a
// dataset folder: range correction (§2.2) -> optional spatio-temporal median (§2.3) -> sequential
// line-of-sight ICP tracking (§3), optionally refined against the map of all frames
// (core/map_refinement.hpp); writes the TUM trajectory and optionally a PLY mesh map.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "clients/cli/commands.hpp"
#include "clients/cli/flags.hpp"
#include "clients/cli/frame_pipeline.hpp"
#include "clients/cli/thread_clock.hpp"
#include "core/map_refinement.hpp"
#include "core/median_filter.hpp"
#include "core/ply_writer.hpp"
#include "core/range_correction.hpp"
#include "core/range_meshing.hpp"
#include "core/tracker.hpp"
#include "core/trajectory_metrics.hpp"
#include "core/tum_format.hpp"
#include "io/dataset.hpp"
#include "io/sensor_file.hpp"

namespace sightline::cli {
namespace {

constexpr FlagSpec kTrackFlags[] = {
    {"o", "FILE", "output TUM trajectory (required)"},
    {"mesh", "FILE", "also write a PLY mesh map of every --mesh-every'th tracked frame"},
    {"mesh-every", "N", "mesh every N-th tracked frame (default 5)"},
    {"mesh-width", "W",
     "mesh each frame halved until at most W pixels wide (default 160; "
     "0 = full resolution)"},
    {"ascii-ply", "", "write the mesh as ASCII PLY (default binary little-endian)"},
    {"sensor", "FILE|NAME",
     "sensor.json path or preset (tum | 7scenes; a preset takes DATASET_DIR/camera-intrinsics.txt "
     "when there is one); default DATASET_DIR's sensor.json"},
    {"method", "M",
     "default | paper: the measured best tracker (pyramid 3, motion prior, keyframes, inv-var, "
     "huber, degeneracy freeze, recovery, continued unconverged alignments, wide starts, "
     "frame-to-model, a budget of 19200 sensor "
     "pixels, at most 320 px wide) or the paper's (1 level, previous pose, previous frame, "
     "inv-sigma, every pixel); the flags below change either"},
    {"weighting", "W", "none | inv-sigma | inv-var"},
    {"kernel", "K", "robust kernel on top of the weights: none | huber | tukey | cauchy"},
    {"kernel-scale", "S", "kernel threshold in noise sigmas of each pixel (default 3)"},
    {"incidence-sigma", "C|auto",
     "a pair's sigma is the range sigma times the |cos| of the angle between its normal and "
     "line of sight, at least C (0.05-1; 1 = the range sigma as it is); auto (the default) = "
     "cos 80 deg (the steepest surface kept) for depth-only noise models (tum, 7scenes: a depth "
     "camera's axial noise), 1 for intensity (time-of-flight) models, whose simulated runs "
     "tracked worse with it; the paper's variant: 1"},
    {"aligned-normals", "PX|auto",
     "tangent baseline of the normals a new frame's errors are measured along at the finest "
     "level: auto (the default) = per frame, the narrowest up to the scenes' whose normals' "
     "noise, judged from the frame's pixel-to-pixel range noise, stays within 0.1 rad (3 px "
     "for 7-Scenes' Kinect frames at 320 px, the scenes' for the DP200); PX = that many "
     "pixels; 0 = the scenes' width / 32 (the paper's variant)"},
    {"median", "XxYxT", "spatio-temporal median filter, odd sizes, e.g. 3x3x3 (default off)"},
    {"pyramid", "L", "coarse-to-fine levels, 1 = full resolution only as the paper"},
    {"max-width", "W", "track the image halved until at most W px wide (0 = full resolution)"},
    {"motion-prior", "", "start each frame at a constant-velocity prediction"},
    {"no-motion-prior", "", "start each frame at the previous pose (the paper)"},
    {"keyframes", "", "align to the last keyframe instead of the previous frame"},
    {"no-keyframes", "", "align to the previous frame (the paper)"},
    {"keyframe-distance", "M",
     "new keyframe after moving this far from the last, m (default 0.15)"},
    {"keyframe-angle", "DEG", "or after turning this much, degrees (default 8.6 = 0.15 rad)"},
    {"freeze-degenerate", "", "directions the geometry does not constrain keep the prior"},
    {"no-freeze-degenerate", "", "solve all six directions (the paper)"},
    {"recovery", "", "detect tracking loss and re-align to recent keyframes"},
    {"no-recovery", "", "accept any converged ICP (the paper)"},
    {"continue-unconverged", "",
     "an alignment that ran out of iterations with healthy pairs is continued once before the "
     "frame counts as lost"},
    {"no-continue-unconverged", "", "such a frame goes straight to recovery (or fails)"},
    {"wide-starts", "",
     "when no motion is known yet or a frame pairs under half its samples, align it again from "
     "starts 10 and 20 cm along and 0.15 and 0.3 rad about each axis and keep the one that pairs "
     "clearly more"},
    {"no-wide-starts", "", "one alignment from the start pose (the paper)"},
    {"model", "",
     "frame-to-model: fuse tracked frames into a TSDF map and align to the map rendered at the "
     "reference pose (the default, except with --method paper)"},
    {"no-model", "", "align to raw keyframes, without a map (the paper: to raw frames)"},
    {"voxel", "M", "the map's voxel size, m (default 0.015)"},
    {"truncation", "M", "the map's truncation distance, m (default 0.06)"},
    {"stride", "N", "use every N-th model pixel in u and v (default 1)"},
    {"max-samples", "N",
     "the ICP's sample budget in sensor pixels: the stride widens until the finest level uses "
     "at most ~N, a pixel of a frame halved for --max-width counting as the 4 it averages "
     "(0 = every pixel). The default's 19200: every pixel of 160x120, 4800 of 640x480 tracked "
     "at 320x240"},
    {"max-frames", "N", "track only the first N frames (default all)"},
    {"strict", "",
     "stop at the first frame that cannot be read (default: skip it with a warning and go on)"},
    {"refine", "N",
     "after tracking, N passes of refinement against the map of all frames: each fuses every "
     "tracked frame at its current pose into a fresh map and re-aligns each frame to it "
     "(default 0 = off; 6 was best on 7-Scenes, while on 64x64 simulated runs passes after "
     "the first can make it worse). Keeps every frame at the tracked width in memory "
     "(~0.3 MB per 320x240 frame, twice that with intensity)"},
    {"stats-json", "FILE", "also write a JSON summary: counts, ms/frame (median, p95), per frame"},
    {"threads", "N",
     "1 | 2: with 2, the next frame is corrected, filtered and prepared on a second thread while "
     "this one registers, and --model fuses each frame into the map while the next registers "
     "and renders each keyframe's reference on both threads (the same results; default 1)"},
};

void PrintTrackUsage(std::FILE* out) {
  std::fprintf(
      out,
      "usage: sightline track DATASET_DIR -o TRAJECTORY.tum [--mesh MAP.ply] "
      "[--mesh-every N] [--mesh-width W] [--ascii-ply]\n"
      "                       [--sensor FILE|tum|7scenes] [--method default|paper] "
      "[--weighting none|inv-sigma|inv-var]\n"
      "                       [--kernel none|huber|tukey|cauchy] [--kernel-scale S] "
      "[--incidence-sigma C|auto] [--aligned-normals PX|auto] "
      "[--median XxYxT] [--pyramid L] [--max-width W]\n"
      "                       [--[no-]motion-prior] [--[no-]keyframes] "
      "[--[no-]freeze-degenerate] [--[no-]recovery] [--[no-]continue-unconverged]\n"
      "                       [--[no-]wide-starts] "
      "[--keyframe-distance M] [--keyframe-angle DEG] [--[no-]model] "
      "[--voxel M] [--truncation M]\n"
      "                       [--stride N] [--max-samples N] [--max-frames N] [--strict] "
      "[--threads 1|2] "
      "[--refine N] [--stats-json FILE]\n"
      "Tracks a dataset folder (depth.txt + 16-bit PNGs, optional intensity.txt, "
      "groundtruth.txt, sensor.json,\ncamera-intrinsics.txt; or 7-Scenes' frame-NNNNNN.depth.png "
      "+ .pose.txt) with line-of-sight ICP: per frame range\n"
      "correction (validity window + bias, intensity noise models\nonly), the "
      "optional median filter, then registration (and with --refine N, N passes against the "
      "map of all\nframes). With ground truth "
      "the output\nstarts at ground truth's first pose and ATE/RPE are printed.\n\n%s",
      FormatFlagHelp(kTrackFlags).c_str());
}

std::optional<core::Weighting> ParseWeighting(std::string_view text) {
  if (text == "none") return core::Weighting::kNone;
  if (text == "inv-sigma") return core::Weighting::kInverseSigma;
  if (text == "inv-var") return core::Weighting::kInverseVariance;
  return std::nullopt;
}

std::optional<core::RobustKernel> ParseKernel(std::string_view text) {
  if (text == "none") return core::RobustKernel::kNone;
  if (text == "huber") return core::RobustKernel::kHuber;
  if (text == "tukey") return core::RobustKernel::kTukey;
  if (text == "cauchy") return core::RobustKernel::kCauchy;
  return std::nullopt;
}

// Ground truth's pose nearest in time to t_s (the trajectory is sorted; non-empty).
Eigen::Isometry3d NearestPose(const core::Trajectory& trajectory, double t_s) {
  const core::StampedPose* best = &trajectory.front();
  for (const core::StampedPose& p : trajectory)
    if (std::abs(p.t_s - t_s) < std::abs(best->t_s - t_s)) best = &p;
  return best->T_world_sensor;
}

// One frame's line in the --stats-json file.
struct FrameStats {
  double t_s;
  bool tracked;
  bool keyframe;
  bool lost;
  bool recovered;
  bool continued;
  bool reanchored;
  int iterations;
  int inliers;
  double rms_residual_m;
  double rms_residual_sigmas;
  double residual_scale_sigmas;
  int degenerate_directions;
  double min_eigen_ratio;
  double ms;
  double cpu_ms;  // this thread's CPU time: what the frame cost, without waiting for a core
};

// Value at fraction q of the sorted values (nearest rank); 0 for none.
double Quantile(std::vector<double> values, double q) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const size_t k = std::min(values.size() - 1, static_cast<size_t>(q * (values.size() - 1) + 0.5));
  return values[k];
}

// The machine-readable summary of a run; nan values are written as null.
bool WriteStatsJson(const std::string& path, const std::vector<FrameStats>& per_frame,
                    const std::string& counts_json,
                    const std::optional<core::TrajectoryErrors>& errors) {
  std::FILE* out = std::fopen(path.c_str(), "w");
  if (!out) return false;
  std::vector<double> ms;
  std::vector<double> cpu_ms;
  for (const FrameStats& f : per_frame) ms.push_back(f.ms);
  for (const FrameStats& f : per_frame) cpu_ms.push_back(f.cpu_ms);
  auto number = [](double v) {
    char buffer[64];
    if (!std::isfinite(v)) return std::string("null");
    std::snprintf(buffer, sizeof buffer, "%.9g", v);
    return std::string(buffer);
  };
  // Capture times in full: 9 digits leave a 2011 TUM stamp (1.3e9 s) at whole seconds.
  auto time_s = [](double v) {
    char buffer[64];
    if (!std::isfinite(v)) return std::string("null");
    std::snprintf(buffer, sizeof buffer, "%.17g", v);
    return std::string(buffer);
  };
  std::fprintf(out, "{\n  %s,\n", counts_json.c_str());
  std::fprintf(out, "  \"registration_ms\": {\"median\": %s, \"p95\": %s, \"max\": %s},\n",
               number(Quantile(ms, 0.5)).c_str(), number(Quantile(ms, 0.95)).c_str(),
               number(Quantile(ms, 1.0)).c_str());
  std::fprintf(out, "  \"registration_cpu_ms\": {\"median\": %s, \"p95\": %s, \"max\": %s},\n",
               number(Quantile(cpu_ms, 0.5)).c_str(), number(Quantile(cpu_ms, 0.95)).c_str(),
               number(Quantile(cpu_ms, 1.0)).c_str());
  if (errors)
    std::fprintf(out,
                 "  \"ate_rmse_m\": %s, \"rpe_trans_rmse_m_per_s\": %s, "
                 "\"rpe_rot_rmse_deg_per_s\": %s,\n",
                 number(errors->ate_rmse_m).c_str(),
                 number(errors->rpe_trans_rmse_m_per_delta).c_str(),
                 number(errors->rpe_rot_rmse_deg_per_delta).c_str());
  std::fprintf(out, "  \"per_frame\": [\n");
  for (size_t i = 0; i < per_frame.size(); ++i) {
    const FrameStats& f = per_frame[i];
    std::fprintf(out,
                 "    {\"t_s\": %s, \"tracked\": %s, \"keyframe\": %s, \"lost\": %s, "
                 "\"recovered\": %s, \"continued\": %s, \"reanchored\": %s, \"iterations\": %d, "
                 "\"inliers\": %d, \"rms_residual_m\": %s, \"rms_residual_sigmas\": %s, "
                 "\"residual_scale_sigmas\": %s, \"degenerate_directions\": %d, "
                 "\"min_eigen_ratio\": %s, \"ms\": %s}%s\n",
                 time_s(f.t_s).c_str(), f.tracked ? "true" : "false", f.keyframe ? "true" : "false",
                 f.lost ? "true" : "false", f.recovered ? "true" : "false",
                 f.continued ? "true" : "false", f.reanchored ? "true" : "false", f.iterations,
                 f.inliers, number(f.rms_residual_m).c_str(), number(f.rms_residual_sigmas).c_str(),
                 number(f.residual_scale_sigmas).c_str(), f.degenerate_directions,
                 number(f.min_eigen_ratio).c_str(), number(f.ms).c_str(),
                 i + 1 < per_frame.size() ? "," : "");
  }
  std::fprintf(out, "  ]\n}\n");
  return std::fclose(out) == 0;
}

constexpr int kNoMax = std::numeric_limits<int>::max();

}  // namespace

int RunTrack(std::span<const std::string> args) {
  const ParsedFlags flags = ParseFlags(args, kTrackFlags);
  if (flags.help) {
    PrintTrackUsage(stdout);
    return kExitOk;
  }
  const CommandErrors report{"track"};
  if (!flags.ok()) return report.Usage(flags.error);
  if (flags.positional.size() != 1)
    return report.Usage("expected one DATASET_DIR, got " + std::to_string(flags.positional.size()) +
                        " arguments (see --help)");
  if (!flags.Has("o")) return report.Usage("-o TRAJECTORY.tum is required");
  const std::string& dataset_dir = flags.positional[0];
  const std::string& trajectory_path = flags.values.find("o")->second;
  const std::string mesh_path = flags.Has("mesh") ? flags.values.find("mesh")->second : "";

  const std::string method = flags.Has("method") ? flags.values.find("method")->second : "default";
  if (method != "default" && method != "paper")
    return report.Usage("--method: expected default | paper, got '" + method + "'");
  core::TrackerConfig config =
      method == "paper" ? core::PaperTrackerConfig() : core::DefaultTrackerConfig();
  int mesh_every = 5, mesh_width = 160, max_frames = 0, threads = 1, refine_passes = 0;
  for (const std::string& error :
       {GetInt(flags, "mesh-every", 5, 1, kNoMax, &mesh_every),
        GetInt(flags, "mesh-width", 160, 0, kNoMax, &mesh_width),
        GetInt(flags, "pyramid", config.pyramid_levels, 1, 8, &config.pyramid_levels),
        GetInt(flags, "max-width", config.max_width_px, 0, kNoMax, &config.max_width_px),
        GetInt(flags, "stride", config.icp.model_stride, 1, kNoMax, &config.icp.model_stride),
        GetInt(flags, "max-frames", 0, 1, kNoMax, &max_frames),
        GetInt(flags, "max-samples", config.icp.max_samples, 0, kNoMax, &config.icp.max_samples),
        GetInt(flags, "threads", 1, 1, 2, &threads),
        GetInt(flags, "refine", 0, 0, 100, &refine_passes)})
    if (!error.empty()) return report.Usage(error);
  for (const auto& [name, field] :
       {std::pair{"motion-prior", &config.constant_velocity},
        std::pair{"keyframes", &config.keyframes},
        std::pair{"freeze-degenerate", &config.icp.freeze_degenerate},
        std::pair{"recovery", &config.recovery},
        std::pair{"continue-unconverged", &config.continue_unconverged},
        std::pair{"wide-starts", &config.wide_starts}, std::pair{"model", &config.model}}) {
    const std::string off = std::string("no-") + name;
    if (flags.Has(name) && flags.Has(off))
      return report.Usage(std::string("--") + name + " and --" + off + " contradict each other");
    if (flags.Has(name)) *field = true;
    if (flags.Has(off)) *field = false;
  }
  if (flags.Has("kernel")) {
    const std::string& text = flags.values.find("kernel")->second;
    const std::optional<core::RobustKernel> kernel = ParseKernel(text);
    if (!kernel)
      return report.Usage("--kernel: expected none | huber | tukey | cauchy, got '" + text + "'");
    config.icp.kernel = *kernel;
  }
  const FlagNumber keyframe_m =
      GetDouble(flags, "keyframe-distance", config.keyframe_translation_m);
  const FlagNumber keyframe_deg =
      GetDouble(flags, "keyframe-angle", config.keyframe_rotation_rad * 180 / M_PI);
  for (const FlagNumber* n : {&keyframe_m, &keyframe_deg})
    if (!n->ok()) return report.Usage(n->error);
  if (!(keyframe_m.value > 0) || !(keyframe_deg.value > 0))
    return report.Usage("--keyframe-distance and --keyframe-angle must be positive");
  config.keyframe_translation_m = keyframe_m.value;
  config.keyframe_rotation_rad = keyframe_deg.value * M_PI / 180;
  if ((flags.Has("voxel") || flags.Has("truncation")) && !config.model)
    return report.Usage("--voxel and --truncation set the map of --model, which is off here");
  const FlagNumber voxel_m = GetDouble(flags, "voxel", config.tsdf.voxel_m);
  const FlagNumber truncation_m = GetDouble(flags, "truncation", config.tsdf.truncation_m);
  for (const FlagNumber* n : {&voxel_m, &truncation_m})
    if (!n->ok()) return report.Usage(n->error);
  if (!(voxel_m.value >= 0.002 && voxel_m.value <= 0.5))
    return report.Usage("--voxel must be within 0.002-0.5 m");
  if (!(truncation_m.value >= 2 * voxel_m.value && truncation_m.value <= 2))
    return report.Usage("--truncation must be at least twice --voxel and at most 2 m");
  config.tsdf.voxel_m = voxel_m.value;
  config.tsdf.truncation_m = truncation_m.value;
  const FlagNumber kernel_scale = GetDouble(flags, "kernel-scale", config.icp.kernel_scale_sigmas);
  if (!kernel_scale.ok()) return report.Usage(kernel_scale.error);
  if (!(kernel_scale.value > 0)) return report.Usage("--kernel-scale must be positive");
  config.icp.kernel_scale_sigmas = kernel_scale.value;
  if (flags.Has("aligned-normals")) {
    const std::string& text = flags.values.find("aligned-normals")->second;
    if (text == "auto") {
      config.aligned_normal_radius_px = core::kAlignedNormalsFromNoise;
    } else {
      const std::string error =
          GetInt(flags, "aligned-normals", 0, 0, 64, &config.aligned_normal_radius_px);
      if (!error.empty()) return report.Usage(error + " (or auto)");
    }
  }
  if (flags.Has("incidence-sigma")) {
    if (flags.values.find("incidence-sigma")->second == "auto") {
      config.incidence_sigma_from_noise = true;
    } else {
      const FlagNumber incidence = GetDouble(flags, "incidence-sigma", 1);
      if (!incidence.ok()) return report.Usage(incidence.error + " (or auto)");
      if (!(incidence.value >= 0.05 && incidence.value <= 1))
        return report.Usage("--incidence-sigma must be within 0.05-1 (or auto)");
      config.incidence_sigma_from_noise = false;
      config.icp.min_incidence_cos = incidence.value;
    }
  }
  if (flags.Has("weighting")) {
    const std::string& text = flags.values.find("weighting")->second;
    const std::optional<core::Weighting> weighting = ParseWeighting(text);
    if (!weighting)
      return report.Usage("--weighting: expected none | inv-sigma | inv-var, got '" + text + "'");
    config.icp.weighting = *weighting;
  }
  std::optional<core::SpatioTemporalMedianFilter> median;
  if (flags.Has("median")) {
    const std::string& text = flags.values.find("median")->second;
    const std::optional<core::MedianConfig> median_config = core::ParseMedianConfig(text);
    if (!median_config)
      return report.Usage("--median: expected XxYxT (three positive integers), got '" + text + "'");
    const std::string invalid = median_config->Validate();
    if (!invalid.empty()) return report.Usage("--median " + text + ": " + invalid);
    median.emplace(*median_config);
  }

  io::DatasetOpenResult opened = io::OpenDataset(
      dataset_dir, flags.Has("sensor") ? flags.values.find("sensor")->second : std::string());
  if (!opened.ok()) return report.Failure(opened.error);
  for (const std::string& note : opened.notes) std::fprintf(stderr, "track: %s\n", note.c_str());
  const io::DatasetReader& reader = *opened.reader;
  const io::SensorDescription& sensor_used = reader.Sensor();
  const int frames =
      max_frames > 0 ? std::min(max_frames, reader.FrameCount()) : reader.FrameCount();
  if (frames == 0) return report.Failure(dataset_dir + ": no frames in depth.txt");
  // With ground truth the estimate starts at its first pose: T_world_est_i = T_gt_0 * T_track_i.
  const std::optional<core::Trajectory>& ground_truth = reader.GroundTruth();
  const bool has_gt = ground_truth && !ground_truth->empty();
  // Set at the first frame that loads (an unreadable first frame is skipped).
  Eigen::Isometry3d T_world_first = Eigen::Isometry3d::Identity();
  const bool strict = flags.Has("strict");

  core::Tracker tracker(sensor_used.camera, sensor_used.noise, config);
  tracker.FuseInBackground(threads == 2);
  if (tracker.levels() < config.pyramid_levels)
    std::fprintf(stderr,
                 "track: --pyramid %d: using %d level(s), the coarsest of 32x24 px or more\n",
                 config.pyramid_levels, tracker.levels());
  core::Trajectory estimate;
  estimate.reserve(frames);
  core::TriangleMesh mesh;
  // --refine: every frame at the tracked width, and the meshed frames' meshes in their sensor
  // frame (placed once the poses are final).
  std::vector<core::RefinementFrame> refinement;
  std::vector<std::pair<int, core::TriangleMesh>> sensor_meshes;
  if (refine_passes > 0) refinement.reserve(frames);
  const float max_jump_m = static_cast<float>(config.surface.continuity.noise_margin_m);
  int tracked = 0, failed = 0, degenerate = 0, aligned = 0, meshed = 0, lost = 0, recovered = 0,
      continued = 0, reanchored = 0;
  std::vector<int> unreadable;  // frames skipped because they could not be read
  long long iterations = 0;
  double track_ms = 0;
  std::vector<FrameStats> per_frame;
  per_frame.reserve(frames);
  const int progress_every = std::max(1, frames / 10);
  FramePipeline pipeline(reader, frames, sensor_used.noise, std::move(median), tracker,
                         /*background=*/threads == 2);
  const auto run_start = std::chrono::steady_clock::now();
  for (int i = 0; i < frames; ++i) {
    std::optional<PipelineFrame> next = pipeline.Next();
    if (!next) return report.Failure("frame " + std::to_string(i) + " missing (nothing written)");
    if (!next->error.empty()) {
      const std::string where = "frame " + std::to_string(i) + " of " + std::to_string(frames);
      if (strict) return report.Failure(next->error + " (" + where + "; nothing written)");
      // One damaged file should not cost the whole run: the tracker never sees the frame, as
      // if the sensor had dropped it (the motion prior spans the longer interval).
      std::fprintf(stderr, "track: %s skipped: %s\n", where.c_str(), next->error.c_str());
      unreadable.push_back(i);
      continue;
    }
    if (estimate.empty() && has_gt)
      T_world_first = NearestPose(*ground_truth, reader.TimestampsS()[i]);
    const core::RangeImage& image = next->image;
    // Per frame: correction, filter and preparation (on whichever thread) plus registration.
    const auto start = std::chrono::steady_clock::now();
    const double cpu_start_ms = ThreadCpuMs();
    const core::TrackedFrame frame = tracker.Track(std::move(next->prepared));
    const double frame_ms = next->prepare_ms + MsSince(start);
    const double frame_cpu_ms = next->prepare_cpu_ms + ThreadCpuMs() - cpu_start_ms;
    track_ms += frame_ms;
    per_frame.push_back({reader.TimestampsS()[i], frame.tracked, frame.keyframe, frame.lost,
                         frame.recovered, frame.continued, frame.reanchored, frame.icp.iterations,
                         frame.icp.inliers, frame.icp.rms_residual_m, frame.icp.rms_residual_sigmas,
                         frame.icp.residual_scale_sigmas,
                         frame.icp.degeneracy.degenerate_directions,
                         frame.icp.degeneracy.min_eigen_ratio, frame_ms, frame_cpu_ms});
    lost += frame.lost ? 1 : 0;
    recovered += frame.recovered ? 1 : 0;
    continued += frame.continued ? 1 : 0;
    reanchored += frame.reanchored ? 1 : 0;

    if (frame.tracked) ++tracked;
    if (i > 0) {
      ++aligned;
      iterations += frame.icp.iterations;
      if (!frame.tracked) ++failed;
      if (frame.icp.degeneracy.degenerate) ++degenerate;
    }
    const Eigen::Isometry3d T_world_sensor = T_world_first * frame.T_world_sensor;
    estimate.push_back({reader.TimestampsS()[i], T_world_sensor});
    if (!mesh_path.empty() && frame.tracked && (tracked - 1) % mesh_every == 0) {
      // With --refine the pose is not final yet: meshed in the sensor frame, placed later.
      core::TriangleMesh piece = core::MeshRangeImageInWorld(
          image, sensor_used.camera, sensor_used.noise,
          refine_passes > 0 ? Eigen::Isometry3d::Identity() : T_world_sensor, mesh_width,
          config.surface);
      if (refine_passes > 0)
        sensor_meshes.emplace_back(static_cast<int>(estimate.size()) - 1, std::move(piece));
      else
        mesh.Append(piece);
      ++meshed;
    }
    if (refine_passes > 0) {
      core::RangeImage at_tracked_width = image;
      while (at_tracked_width.width > tracker.LastSurface().width())
        at_tracked_width = core::Downsample2x(at_tracked_width, max_jump_m);
      refinement.push_back({std::move(at_tracked_width), frame.T_world_sensor, frame.tracked});
    }
    if ((i + 1) % progress_every == 0 && i + 1 < frames)
      std::fprintf(stderr, "track: %d/%d frames, %.1f ms/frame\n", i + 1, frames,
                   track_ms / static_cast<double>(std::max<size_t>(1, estimate.size())));
  }

  const double run_ms = MsSince(run_start);
  const int read = frames - static_cast<int>(unreadable.size());
  if (read == 0)
    return report.Failure("none of the " + std::to_string(frames) +
                          " frames could be read (nothing written)");
  std::string refine_json;
  if (refine_passes > 0) {
    core::MapRefinementConfig refine_config =
        core::MapRefinementConfigFor(config, tracker.camera(), sensor_used.noise);
    refine_config.passes = refine_passes;
    refine_config.threads = threads;
    std::fprintf(stderr,
                 "track: refining %d frames against the map of all frames, %d pass(es) "
                 "(about one more for the frames' own offsets first)\n",
                 read, refine_passes);
    const auto refine_start = std::chrono::steady_clock::now();
    std::string passes_json;
    const core::MapRefinementResult refined = core::RefineAgainstMap(
        tracker.LastSurface().camera, sensor_used.noise, refine_config, &refinement,
        [&](int pass, const core::MapRefinementPass& p) {
          std::fprintf(stderr,
                       "track: refine pass %d/%d: %d frames moved (%d refused), correction "
                       "RMS %.2f mm / %.3f deg, max %.2f mm, map %.0f MiB, %.1f s so far\n",
                       pass + 1, refine_passes, p.realigned, p.refused, 1000 * p.rms_correction_m,
                       p.rms_correction_rad * 180 / M_PI, 1000 * p.max_correction_m,
                       p.map_bytes / 1048576.0, MsSince(refine_start) / 1000);
          char line[256];
          std::snprintf(line, sizeof line,
                        "%s{\"moved\": %d, \"refused\": %d, \"rms_correction_m\": %.9g, "
                        "\"rms_correction_deg\": %.9g, \"max_correction_m\": %.9g}",
                        passes_json.empty() ? "" : ", ", p.realigned, p.refused, p.rms_correction_m,
                        p.rms_correction_rad * 180 / M_PI, p.max_correction_m);
          passes_json += line;
        });
    if (!refined.ok()) return report.Failure("--refine: " + refined.error + " (nothing written)");
    const double refine_ms = MsSince(refine_start);
    for (size_t k = 0; k < estimate.size(); ++k)
      estimate[k].T_world_sensor = T_world_first * refinement[k].T_world_sensor;
    for (auto& [index, piece] : sensor_meshes) {
      piece.Transform(estimate[index].T_world_sensor);
      mesh.Append(piece);
    }
    std::printf("track: refined against the map of all frames: %d pass(es) in %.1f s\n",
                static_cast<int>(refined.passes.size()), refine_ms / 1000);
    refine_json = ",\n  \"refine\": {\"passes\": " + std::to_string(refined.passes.size()) +
                  ", \"ms\": " + std::to_string(refine_ms) + ", \"per_pass\": [" + passes_json +
                  "]}";
  }
  {
    std::ofstream out(trajectory_path);
    if (out) core::WriteTum(out, estimate);
    if (!out) return report.Failure(trajectory_path + ": cannot write (nothing written)");
  }
  std::string written_note;
  if (!mesh_path.empty()) {
    std::ofstream out(mesh_path, std::ios::binary);
    const bool ok =
        out && core::WritePly(out, mesh,
                              flags.Has("ascii-ply") ? core::PlyFormat::kAscii
                                                     : core::PlyFormat::kBinaryLittleEndian);
    if (!ok)
      return report.Failure(mesh_path + ": cannot write the mesh (trajectory written to " +
                            trajectory_path + ")");
    written_note = ", mesh " + mesh_path + " (" + std::to_string(meshed) + " frames, " +
                   std::to_string(mesh.vertices.size()) + " vertices, " +
                   std::to_string(mesh.triangles.size()) + " triangles)";
  }

  std::string skipped_note;
  if (!unreadable.empty())
    skipped_note = ", " + std::to_string(unreadable.size()) + " unreadable (skipped)";
  std::printf(
      "track: %d frames, %d tracked, %d failed, %d degenerate, %d lost (%d recovered, %d "
      "re-anchored), %d continued, %.1f mean iterations, %.1f ms/frame%s\n",
      read, tracked, failed, degenerate, lost, recovered, reanchored, continued,
      aligned > 0 ? static_cast<double>(iterations) / aligned : 0.0, track_ms / read,
      skipped_note.c_str());
  if (threads == 2)
    std::printf("track: 2 threads: %.1f ms/frame wall over the run (loading included)\n",
                run_ms / read);
  std::optional<core::TrajectoryErrors> errors;
  if (has_gt) {
    const core::TrajectoryEvaluation evaluation = core::EvaluateTrajectory(*ground_truth, estimate);
    if (evaluation.ok()) errors = evaluation.errors;
    if (evaluation.ok())
      std::printf("track: ATE %.4f m, RPE %.4f m / %.3f deg per 1 s (%d poses vs ground truth)\n",
                  evaluation.errors.ate_rmse_m, evaluation.errors.rpe_trans_rmse_m_per_delta,
                  evaluation.errors.rpe_rot_rmse_deg_per_delta, evaluation.errors.pairs);
    else
      std::printf("track: no ATE/RPE: %s\n", evaluation.error.c_str());
  }
  if (flags.Has("stats-json")) {
    const std::string& stats_path = flags.values.find("stats-json")->second;
    char counts[256];
    std::snprintf(counts, sizeof counts,
                  "\"method\": \"%s\", \"frames\": %d, \"tracked\": %d, \"failed\": %d, "
                  "\"degenerate\": %d, \"lost\": %d, \"recovered\": %d, \"reanchored\": %d, "
                  "\"continued\": %d",
                  method.c_str(), read, tracked, failed, degenerate, lost, recovered, reanchored,
                  continued);
    std::string unreadable_json = ", \"unreadable_frames\": [";
    for (size_t k = 0; k < unreadable.size(); ++k)
      unreadable_json += (k ? ", " : "") + std::to_string(unreadable[k]);
    unreadable_json += "]";
    if (!WriteStatsJson(stats_path, per_frame, counts + unreadable_json + refine_json, errors))
      return report.Failure(stats_path + ": cannot write the statistics (trajectory written to " +
                            trajectory_path + ")");
    written_note += ", statistics " + stats_path;
  }
  std::printf("track: wrote trajectory %s%s\n", trajectory_path.c_str(), written_note.c_str());
  return kExitOk;
}

}  // namespace sightline::cli
