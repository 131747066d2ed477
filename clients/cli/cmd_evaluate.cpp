// `sightline evaluate GROUNDTRUTH ESTIMATE [--max-diff S] [--delta S] [--json]`: the numbers of
// ../shared/tools/evaluate_traj.py, computed by core::EvaluateTrajectory.
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include "clients/cli/commands.hpp"
#include "clients/cli/flags.hpp"
#include "core/trajectory_metrics.hpp"
#include "core/tum_format.hpp"

namespace sightline::cli {
namespace {

constexpr FlagSpec kEvaluateFlags[] = {
    {"max-diff", "S", "association window in seconds (default 0.02)"},
    {"delta", "S", "RPE time delta in seconds (default 1.0)"},
    {"json", "", "print one JSON object instead of key: value lines"},
};

void PrintEvaluateUsage(std::FILE* out) {
  std::fprintf(out,
               "usage: sightline evaluate GROUNDTRUTH ESTIMATE [--max-diff S] [--delta S] "
               "[--json]\n"
               "ATE (rigid alignment, no scale) and RPE over --delta of ESTIMATE against "
               "GROUNDTRUTH, both TUM files\n(timestamp tx ty tz qx qy qz qw).\n\n%s",
               FormatFlagHelp(kEvaluateFlags).c_str());
}

bool ReadTrajectoryFile(const std::string& path, core::Trajectory* trajectory) {
  std::ifstream in(path);
  if (!in) {
    std::fprintf(stderr, "sightline evaluate: %s: cannot open\n", path.c_str());
    return false;
  }
  core::TumReadResult read = core::ReadTum(in);
  if (!read.ok()) {
    std::fprintf(stderr, "sightline evaluate: %s: %s\n", path.c_str(), read.error.c_str());
    return false;
  }
  *trajectory = std::move(read.trajectory);
  return true;
}

// Shortest text that reads back to the same double (what Python's repr prints, give or take
// a trailing ".0"); NaN as the tool's text mode prints it, or as JSON null.
std::string FormatNumber(double v, bool json) {
  if (std::isnan(v)) return json ? "null" : "nan";
  char buffer[64];
  const auto [end, ec] = std::to_chars(buffer, buffer + sizeof(buffer), v);
  return std::string(buffer, end);
}

}  // namespace

int RunEvaluate(std::span<const std::string> args) {
  const ParsedFlags flags = ParseFlags(args, kEvaluateFlags);
  if (flags.help) {
    PrintEvaluateUsage(stdout);
    return kExitOk;
  }
  const CommandErrors report{"evaluate"};
  if (!flags.ok()) return report.Usage(flags.error);
  if (flags.positional.size() != 2)
    return report.Usage("expected GROUNDTRUTH and ESTIMATE, got " +
                        std::to_string(flags.positional.size()) + " arguments (see --help)");
  const FlagNumber max_diff = GetDouble(flags, "max-diff", 0.02);
  const FlagNumber delta = GetDouble(flags, "delta", 1.0);
  for (const FlagNumber* n : {&max_diff, &delta}) {
    if (!n->ok()) return report.Usage(n->error);
  }
  if (max_diff.value < 0 || delta.value <= 0)
    return report.Usage("need --max-diff >= 0 and --delta > 0");

  core::Trajectory gt, est;
  if (!ReadTrajectoryFile(flags.positional[0], &gt) ||
      !ReadTrajectoryFile(flags.positional[1], &est))
    return kExitFailure;
  const core::TrajectoryEvaluation evaluation =
      core::EvaluateTrajectory(gt, est, {.max_diff_s = max_diff.value, .delta_s = delta.value});
  if (!evaluation.ok()) return report.Failure(evaluation.error);
  const core::TrajectoryErrors& e = evaluation.errors;
  const bool json = flags.Has("json");
  const std::pair<const char*, std::string> rows[] = {
      {"pairs", std::to_string(e.pairs)},
      {"estimated", std::to_string(e.estimated)},
      {"ate_rmse_m", FormatNumber(e.ate_rmse_m, json)},
      {"rpe_trans_rmse_m_per_delta", FormatNumber(e.rpe_trans_rmse_m_per_delta, json)},
      {"rpe_rot_rmse_deg_per_delta", FormatNumber(e.rpe_rot_rmse_deg_per_delta, json)},
      {"gt_path_length_m", FormatNumber(e.gt_path_length_m, json)},
  };
  if (json) {
    std::string line = "{";
    for (const auto& [key, value] : rows)
      line += (line.size() > 1 ? ", \"" : "\"") + std::string(key) + "\": " + value;
    std::printf("%s}\n", line.c_str());
  } else {
    for (const auto& [key, value] : rows) std::printf("%s: %s\n", key, value.c_str());
  }
  return kExitOk;
}

}  // namespace sightline::cli
