#pragma once
// The `sightline` subcommands: one file per command (cmd_<name>.cpp), one row per command here.
//
// To add a command, e.g. `sightline track`:
//   1. write clients/cli/cmd_track.cpp defining `int RunTrack(std::span<const std::string> args)`
//      (args are what follows the command name; parse them with flags.hpp, handle --help, print
//      one clear line on stderr and return kExitUsage / kExitFailure on error);
//   2. declare it below and add {"track", "<one-line summary>", RunTrack} to kCommands.
// The CMake glob picks up the new file; main.cpp needs no change.
#include <cstdio>
#include <span>
#include <string>
#include <string_view>

namespace sightline::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;  // the command ran and failed (bad file, too few poses)
inline constexpr int kExitUsage = 2;    // the command line itself was wrong

// A subcommand's one-line errors on stderr ("sightline NAME: message"), returning the exit code.
struct CommandErrors {
  std::string_view command;
  int Usage(const std::string& message) const { return Report(message, kExitUsage); }
  int Failure(const std::string& message) const { return Report(message, kExitFailure); }
  int Report(const std::string& message, int exit_code) const {
    std::fprintf(stderr, "sightline %.*s: %s\n", static_cast<int>(command.size()), command.data(),
                 message.c_str());
    return exit_code;
  }
};

using CommandFunction = int (*)(std::span<const std::string> args);

struct Command {
  std::string_view name;     // what follows `sightline`
  std::string_view summary;  // one line for `sightline --help`
  CommandFunction run;       // receives the arguments after the name; returns the exit code
};

// Trajectory error of an estimate against ground truth (TUM files), as evaluate_traj.py.
int RunEvaluate(std::span<const std::string> args);
// A simulated DP200 dataset folder (core/sim): depth + intensity PNGs, ground truth, sensor.json.
int RunSimulate(std::span<const std::string> args);
// Line-of-sight ICP tracking of a dataset folder -> TUM trajectory (and optional PLY mesh).
int RunTrack(std::span<const std::string> args);
// Noise-model calibration from captures of a plane at a known distance -> noise model JSON.
int RunCalibrate(std::span<const std::string> args);
// Service commands, against a running sightline-server (--server, $SIGHTLINE_SERVER).
// Sessions: list, show NAME, close NAME.
int RunSessions(std::span<const std::string> args);
// Maps.GetTrajectory -> a TUM, KITTI or CSV file.
int RunTrajectory(std::span<const std::string> args);
// Maps.GetMesh -> one PLY file.
int RunMesh(std::span<const std::string> args);
// Maps.GetPoseAt: the interpolated pose at a capture time.
int RunPose(std::span<const std::string> args);
// Poses.Subscribe: new poses as they are committed, one line each.
int RunWatch(std::span<const std::string> args);
// Trajectory over the map's footprint, from above -> PNG.
int RunPlot(std::span<const std::string> args);
// The map mesh in perspective -> PNG.
int RunRender(std::span<const std::string> args);

inline constexpr Command kCommands[] = {
    {"evaluate", "ATE/RPE of an estimated trajectory against ground truth (TUM files)",
     RunEvaluate},
    {"simulate", "simulated DP200 dataset (scene x trajectory) with ground truth", RunSimulate},
    {"track", "track a dataset with line-of-sight ICP -> TUM trajectory (+ PLY mesh)", RunTrack},
    {"calibrate", "noise model sigma(I), bias(I) from captures of a plane at a known distance",
     RunCalibrate},
    {"sessions", "list, show or close the sessions of a running server", RunSessions},
    {"trajectory", "a session's trajectory from the server -> TUM, KITTI or CSV file",
     RunTrajectory},
    {"mesh", "a session's map mesh from the server -> PLY file", RunMesh},
    {"pose", "a session's pose at a capture time (interpolated)", RunPose},
    {"watch", "follow a session's poses live, one line each", RunWatch},
    {"plot", "a session's trajectory from above over its map's footprint -> PNG", RunPlot},
    {"render", "an image of a session's map mesh -> PNG", RunRender},
};

}  // namespace sightline::cli
