// `sightline trajectory NAME --format tum|kitti|csv -o FILE [--from T] [--to T]`: a session's
// poses (Maps.GetTrajectory) as a file.
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>

#include "clients/cli/commands.hpp"
#include "clients/cli/flags.hpp"
#include "clients/cli/service_flags.hpp"
#include "clients/client/call.hpp"
#include "clients/client/channel.hpp"
#include "clients/client/time_text.hpp"
#include "clients/client/trajectory_formats.hpp"
#include "sightline/v1/maps.grpc.pb.h"

namespace sightline::cli {
namespace {

constexpr FlagSpec kTrajectoryFlags[] = {
    {"format", "F", "tum | kitti | csv (default tum)"},
    {"o", "FILE", "output file (required; - for stdout)"},
    {"from", "T", "first capture time, seconds since the epoch (default the first pose)"},
    {"to", "T", "last capture time, seconds since the epoch (default the newest pose)"},
    kServerFlag,
    kDeadlineFlag,
    kCaFlag,
    kCertFlag,
    kKeyFlag,
    kTokenFileFlag,
    kInsecurePlaintextFlag,
};

void PrintTrajectoryUsage(std::FILE* out) {
  std::fprintf(out,
               "usage: sightline trajectory NAME -o FILE [--format tum|kitti|csv] [--from T] "
               "[--to T] [--server HOST:PORT] [--deadline-ms MS]\n"
               "The poses of session NAME, T_world_sensor in the session's world frame (its "
               "first frame), oldest first:\n"
               "  tum    t tx ty tz qx qy qz qw per line, t in seconds (sightline evaluate reads "
               "it)\n"
               "  kitti  the 12 entries of the 3x4 matrix [R | t] per line, row-major\n"
               "  csv    a header, then seq, epoch, time, pose, registration health and the 21 "
               "upper-triangle\n"
               "         entries of the 6x6 covariance (inverse information; empty when "
               "singular)\n\n%s",
               FormatFlagHelp(kTrajectoryFlags).c_str());
}

}  // namespace

int RunTrajectory(std::span<const std::string> args) {
  const ParsedFlags flags = ParseFlags(args, kTrajectoryFlags);
  if (flags.help) {
    PrintTrajectoryUsage(stdout);
    return kExitOk;
  }
  const CommandErrors report{"trajectory"};
  if (!flags.ok()) return report.Usage(flags.error);
  std::string name;
  if (const std::string error = GetSessionName(flags, &name); !error.empty())
    return report.Usage(error);
  if (!flags.Has("o")) return report.Usage("-o FILE is required (- for stdout)");
  const std::string& path = flags.values.find("o")->second;
  const std::string format_text =
      flags.Has("format") ? flags.values.find("format")->second : std::string("tum");
  const std::optional<client::TrajectoryFormat> format = client::ParseTrajectoryFormat(format_text);
  if (!format)
    return report.Usage("--format: expected tum | kitti | csv, got '" + format_text + "'");
  v1::TrajectoryRequest request;
  request.set_session(name);
  int64_t from_ns = 0, to_ns = 0;
  for (const std::string& error :
       {GetSecondsNs(flags, "from", 0, &from_ns), GetSecondsNs(flags, "to", 0, &to_ns)})
    if (!error.empty()) return report.Usage(error);
  if (flags.Has("from") && flags.Has("to") && from_ns > to_ns)
    return report.Usage("--from must not be after --to");
  request.set_start_time_ns(from_ns);
  request.set_end_time_ns(to_ns);
  request.set_with_information(*format == client::TrajectoryFormat::kCsv);
  client::CallOptions options;
  if (const std::string error = GetCallOptions(flags, &options); !error.empty())
    return report.Usage(error);

  const auto stub = v1::Maps::NewStub(client::MakeChannel(options.server, options.security));
  const auto context = client::MakeCallContext(options.deadline_ms);
  v1::Trajectory trajectory;
  const grpc::Status status = stub->GetTrajectory(context.get(), request, &trajectory);
  if (!status.ok()) return report.Failure(client::DescribeError(status, options));

  // The file is opened only now: a failed query leaves nothing behind.
  const bool to_stdout = path == "-";
  std::ofstream file;
  if (!to_stdout) file.open(path);
  std::ostream& out = to_stdout ? std::cout : file;
  if ((!to_stdout && !file) || !client::WriteTrajectory(out, trajectory, *format))
    return report.Failure(path + ": cannot write");
  if (!to_stdout) file.close();
  if (!to_stdout && !file) return report.Failure(path + ": cannot write");
  std::fprintf(to_stdout ? stderr : stdout, "trajectory: wrote %d poses of '%s' to %s (%s)\n",
               trajectory.poses_size(), name.c_str(), to_stdout ? "stdout" : path.c_str(),
               format_text.c_str());
  return kExitOk;
}

}  // namespace sightline::cli
