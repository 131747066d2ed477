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
#include <sstream>
#include <string>
#include <vector>

#include "clients/cli/commands.hpp"
#include "clients/cli/flags.hpp"
#include "clients/cli/frame_pipeline.hpp"
#include "clients/cli/thread_clock.hpp"
#include "core/map_refinement.hpp"
#include "core/median_filter.hpp"
#include "core/ply_writer.hpp"
#include "core/surface_extraction.hpp"
#include "core/tracking_pipeline.hpp"
#include "core/trajectory_metrics.hpp"
#include "core/tum_format.hpp"
#include "io/dataset.hpp"
#include "io/sensor_file.hpp"
#include "proto/wire/tracker_parameters.hpp"

namespace sightline::cli {
namespace {

constexpr FlagSpec kTrackFlags[] = {
    {"o", "FILE", "output TUM trajectory (required)"},
    {"mesh", "FILE",
     "also write a PLY mesh map: the fused surface of every tracked frame (marching cubes over "
     "a TSDF of them at the tracked width, the tracker's voxel size), or see --mesh-kind"},
    {"mesh-kind", "K",
     "fused | keyframes: the fused surface (default), or each meshed frame's range mesh placed "
     "at its pose (the mesh policy's frames: every keyframe by default; the config's "
     "mesh_every and mesh_width)"},
    {"ascii-ply", "", "write the mesh as ASCII PLY (default binary little-endian)"},
    {"sensor", "FILE|NAME",
     "sensor.json path or preset (tum | 7scenes; a preset takes DATASET_DIR/camera-intrinsics.txt "
     "when there is one); default DATASET_DIR's sensor.json"},
    {"method", "M",
     "default | paper: the measured best tracker (coarse-to-fine, motion prior, keyframes, "
     "loss recovery, frame-to-model; docs/tracker-config.md) or the paper's (one level, "
     "previous pose, previous frame, every pixel)"},
    {"config", "FILE",
     "every tracker parameter from a JSON file, the schema a server session stores "
     "(TrackerParameters; docs/tracker-config.md): parameters it leaves out are its method's. "
     "Instead of --method"},
    {"print-config", "",
     "print the tracker parameters this run would use as such a file (--method or --config "
     "applied) and exit; DATASET_DIR may then be left out"},
    {"model", "", "frame-to-model: track against a TSDF map (the default's choice)"},
    {"no-model", "", "no map: align to raw keyframes (the paper: to raw frames)"},
    {"median", "XxYxT", "spatio-temporal median filter, odd sizes, e.g. 3x3x3 (default off)"},
    {"max-frames", "N", "track only the first N frames (default all)"},
    {"strict", "",
     "stop at the first frame that cannot be read (default: skip it with a warning and go on)"},
    {"refine", "N",
     "after tracking, N passes of refinement against the map of all frames: each fuses every "
     "tracked frame at its current pose into a fresh map and re-aligns each frame to it "
     "(default 0 = off). Keeps every frame at the tracked width in memory "
     "(~0.3 MB per 320x240 frame, twice that with intensity)"},
    {"stats-json", "FILE",
     "also write a JSON summary: counts, ms/frame (median, p95, max), per frame"},
    {"threads", "N",
     "1 | 2: with 2, the next frame is corrected, filtered and prepared on a second thread while "
     "this one registers, and the map fuses each frame while the next registers (the same "
     "results; default 1)"},
};

void PrintTrackUsage(std::FILE* out) {
  std::fprintf(
      out,
      "usage: sightline track DATASET_DIR -o TRAJECTORY.tum [--mesh MAP.ply [--mesh-kind K]] "
      "[--ascii-ply]\n"
      "                       [--sensor FILE|tum|7scenes] [--method default|paper | --config "
      "FILE] [--print-config]\n"
      "                       [--[no-]model] [--median XxYxT] [--max-frames N] [--strict] "
      "[--threads 1|2] [--refine N] [--stats-json FILE]\n"
      "Tracks a dataset folder (depth.txt + 16-bit PNGs, optional intensity.txt, "
      "groundtruth.txt, sensor.json,\ncamera-intrinsics.txt; or 7-Scenes' frame-NNNNNN.depth.png "
      "+ .pose.txt) with line-of-sight ICP, the steps a\nserver session runs: per frame range "
      "correction (validity window + bias, intensity noise models only), the\noptional median "
      "filter, registration and the mesh policy (and with --refine N, N passes against the map "
      "of\nall frames). With ground truth the output starts at ground truth's first pose and "
      "ATE/RPE are printed.\n\n%s",
      FormatFlagHelp(kTrackFlags).c_str());
}

// A parameter error, with the file it came from.
std::string ConfigError(const ParsedFlags& flags, const std::string& error) {
  return flags.Has("config") ? "--config " + flags.values.find("config")->second + ": " + error
                             : error;
}

// The tracker parameters the flags ask for (--method or --config, then --[no-]model); empty
// when usable, else what is wrong.
std::string TrackerParametersOf(const ParsedFlags& flags, v1::TrackerParameters* out) {
  v1::TrackerParameters parameters;
  if (flags.Has("config")) {
    if (flags.Has("method")) return "--config FILE names its own method; --method contradicts it";
    const std::string& path = flags.values.find("config")->second;
    std::ifstream in(path);
    if (!in) return "--config " + path + ": cannot read it";
    std::stringstream text;
    text << in.rdbuf();
    const std::string error = wire::TrackerParametersFromJson(text.str(), &parameters);
    if (!error.empty()) return "--config " + path + ": " + error;
  } else {
    const std::string method =
        flags.Has("method") ? flags.values.find("method")->second : "default";
    if (method != "default" && method != "paper")
      return "--method: expected default | paper, got '" + method + "'";
    parameters.set_method(method == "paper" ? v1::TRACKING_METHOD_PAPER
                                            : v1::TRACKING_METHOD_UNSPECIFIED);
  }
  if (flags.Has("model") && flags.Has("no-model"))
    return "--model and --no-model contradict each other";
  if (flags.Has("model")) parameters.set_model(true);
  if (flags.Has("no-model")) parameters.set_model(false);
  *out = parameters;
  return "";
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
  v1::TrackerParameters parameters;
  if (const std::string error = TrackerParametersOf(flags, &parameters); !error.empty())
    return report.Usage(error);
  if (flags.Has("print-config")) {
    if (flags.positional.size() > 1) return report.Usage("--print-config takes no DATASET_DIR");
    core::PipelineConfig config;
    if (const std::string error = wire::FromProto(parameters, core::CameraModel{}, &config);
        !error.empty())
      return report.Usage(ConfigError(flags, error));
    std::printf("%s\n", wire::TrackerParametersToJson(wire::ToProto(config)).c_str());
    return kExitOk;
  }
  if (flags.positional.size() != 1)
    return report.Usage("expected one DATASET_DIR, got " + std::to_string(flags.positional.size()) +
                        " arguments (see --help)");
  if (!flags.Has("o")) return report.Usage("-o TRAJECTORY.tum is required");
  const std::string& dataset_dir = flags.positional[0];
  const std::string& trajectory_path = flags.values.find("o")->second;
  const std::string mesh_path = flags.Has("mesh") ? flags.values.find("mesh")->second : "";
  const std::string mesh_kind =
      flags.Has("mesh-kind") ? flags.values.find("mesh-kind")->second : "fused";
  if (mesh_kind != "fused" && mesh_kind != "keyframes")
    return report.Usage("--mesh-kind: expected fused or keyframes, got '" + mesh_kind + "'");
  if (flags.Has("mesh-kind") && mesh_path.empty())
    return report.Usage("--mesh-kind goes with --mesh FILE");
  const bool fused_mesh = !mesh_path.empty() && mesh_kind == "fused";
  const bool keyframe_mesh = !mesh_path.empty() && mesh_kind == "keyframes";
  const std::string method = parameters.method() == v1::TRACKING_METHOD_PAPER    ? "paper"
                             : parameters.method() == v1::TRACKING_METHOD_CUSTOM ? "custom"
                                                                                 : "default";
  int max_frames = 0, threads = 1, refine_passes = 0;
  for (const std::string& error : {GetInt(flags, "max-frames", 0, 1, kNoMax, &max_frames),
                                   GetInt(flags, "threads", 1, 1, 2, &threads),
                                   GetInt(flags, "refine", 0, 0, 100, &refine_passes)})
    if (!error.empty()) return report.Usage(error);
  core::FrameFilterConfig filter;
  if (flags.Has("median")) {
    const std::string& text = flags.values.find("median")->second;
    const std::optional<core::MedianConfig> median_config = core::ParseMedianConfig(text);
    if (!median_config)
      return report.Usage("--median: expected XxYxT (three positive integers), got '" + text + "'");
    const std::string invalid = median_config->Validate();
    if (!invalid.empty()) return report.Usage("--median " + text + ": " + invalid);
    filter.median = *median_config;
  }

  io::DatasetOpenResult opened = io::OpenDataset(
      dataset_dir, flags.Has("sensor") ? flags.values.find("sensor")->second : std::string());
  if (!opened.ok()) return report.Failure(opened.error);
  for (const std::string& note : opened.notes) std::fprintf(stderr, "track: %s\n", note.c_str());
  const io::DatasetReader& reader = *opened.reader;
  const io::SensorDescription& sensor_used = reader.Sensor();
  core::PipelineConfig pipeline_config;
  if (const std::string error = wire::FromProto(parameters, sensor_used.camera, &pipeline_config);
      !error.empty())
    return report.Usage(ConfigError(flags, error));
  pipeline_config.filter = filter;
  const core::TrackerConfig& config = pipeline_config.tracker;
  const int frames =
      max_frames > 0 ? std::min(max_frames, reader.FrameCount()) : reader.FrameCount();
  if (frames == 0) return report.Failure(dataset_dir + ": no frames in depth.txt");
  // With ground truth the estimate starts at its first pose: T_world_est_i = T_gt_0 * T_track_i.
  const std::optional<core::Trajectory>& ground_truth = reader.GroundTruth();
  const bool has_gt = ground_truth && !ground_truth->empty();
  // Set at the first frame that loads (an unreadable first frame is skipped).
  Eigen::Isometry3d T_world_first = Eigen::Isometry3d::Identity();
  const bool strict = flags.Has("strict");

  core::TrackingPipeline pipeline(sensor_used.camera, sensor_used.noise, pipeline_config);
  core::Tracker& tracker = pipeline.tracker();
  tracker.FuseInBackground(threads == 2);
  if (tracker.levels() < config.pyramid_levels)
    std::fprintf(stderr,
                 "track: pyramid_levels %d: using %d level(s), the coarsest of 32x24 px or more\n",
                 config.pyramid_levels, tracker.levels());
  core::Trajectory estimate;
  estimate.reserve(frames);
  core::TriangleMesh mesh;
  // The fused surface's own map: every tracked frame at the tracked width, at its pose (with
  // --refine, fused once the poses are final). Not the tracker's map: that one holds recent
  // surroundings only (max_blocks), and none with --no-model.
  core::TsdfConfig surface_config = config.tsdf;
  surface_config.max_blocks = std::max<size_t>(surface_config.max_blocks, 262144);  // 1 GiB
  std::unique_ptr<core::TsdfVolume> surface_map =
      fused_mesh ? std::make_unique<core::TsdfVolume>(surface_config) : nullptr;
  // --refine: every frame at the tracked width, and the meshed frames' meshes in their sensor
  // frame (placed once the poses are final).
  std::vector<core::RefinementFrame> refinement;
  std::vector<std::pair<int, core::TriangleMesh>> sensor_meshes;
  if (refine_passes > 0) refinement.reserve(frames);
  const float max_jump_m = static_cast<float>(config.surface.continuity.noise_margin_m);
  const auto at_tracked_width = [&](const core::RangeImage& image) {
    core::RangeImage out = image;
    while (out.width > tracker.LastSurface().width()) out = core::Downsample2x(out, max_jump_m);
    return out;
  };
  int tracked = 0, failed = 0, degenerate = 0, aligned = 0, meshed = 0, lost = 0, recovered = 0,
      continued = 0, reanchored = 0;
  std::vector<int> unreadable;  // frames skipped because they could not be read
  long long iterations = 0;
  double track_ms = 0;
  std::vector<FrameStats> per_frame;
  per_frame.reserve(frames);
  const int progress_every = std::max(1, frames / 10);
  FramePipeline frames_in(reader, frames, sensor_used.noise, pipeline_config.filter, tracker,
                          /*background=*/threads == 2);
  const auto run_start = std::chrono::steady_clock::now();
  for (int i = 0; i < frames; ++i) {
    std::optional<PipelineFrame> next = frames_in.Next();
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
    const core::TrackingPipeline::Step step = pipeline.Track(std::move(next->prepared));
    const core::TrackedFrame& frame = step.frame;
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
    if (keyframe_mesh && step.mesh_due) {
      // With --refine the pose is not final yet: meshed in the sensor frame, placed later.
      core::TriangleMesh piece =
          pipeline.Mesh(image, refine_passes > 0 ? Eigen::Isometry3d::Identity() : T_world_sensor);
      if (refine_passes > 0)
        sensor_meshes.emplace_back(static_cast<int>(estimate.size()) - 1, std::move(piece));
      else
        mesh.Append(piece);
      ++meshed;
    }
    if (refine_passes > 0)
      refinement.push_back({at_tracked_width(image), frame.T_world_sensor, frame.tracked});
    else if (surface_map && frame.tracked)
      surface_map->Integrate(at_tracked_width(image).range_m, tracker.LastSurface().camera,
                             T_world_sensor);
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
    if (surface_map)
      for (size_t k = 0; k < estimate.size(); ++k)
        if (refinement[k].use)
          surface_map->Integrate(refinement[k].image.range_m, tracker.LastSurface().camera,
                                 estimate[k].T_world_sensor);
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
  if (surface_map) {
    const auto extract_start = std::chrono::steady_clock::now();
    mesh = core::ExtractSurface(*surface_map);
    std::fprintf(stderr, "track: fused surface of %zu TSDF blocks extracted in %.0f ms\n",
                 surface_map->block_count(), MsSince(extract_start));
  }
  if (!mesh_path.empty()) {
    std::ofstream out(mesh_path, std::ios::binary);
    const bool ok =
        out && core::WritePly(out, mesh,
                              flags.Has("ascii-ply") ? core::PlyFormat::kAscii
                                                     : core::PlyFormat::kBinaryLittleEndian);
    if (!ok)
      return report.Failure(mesh_path + ": cannot write the mesh (trajectory written to " +
                            trajectory_path + ")");
    written_note = ", mesh " + mesh_path + " (" +
                   (surface_map ? std::string("fused surface of ") + std::to_string(tracked) +
                                      " tracked frames, "
                                : std::to_string(meshed) + " keyframe meshes, ") +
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
