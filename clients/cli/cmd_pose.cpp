// `sightline pose NAME --at T`: a session's pose at capture time T (Maps.GetPoseAt), interpolated
// between the two poses around it.
#include <cstdio>
#include <string>

#include "clients/cli/commands.hpp"
#include "clients/cli/flags.hpp"
#include "clients/cli/service_flags.hpp"
#include "clients/client/call.hpp"
#include "clients/client/channel.hpp"
#include "clients/client/pose_text.hpp"
#include "sightline/v1/maps.grpc.pb.h"

namespace sightline::cli {
namespace {

constexpr FlagSpec kPoseFlags[] = {
    {"at", "T", "capture time, seconds since the epoch (required), e.g. 1765660000.25"},
    kServerFlag,
    kDeadlineFlag,
    kCaFlag,
    kCertFlag,
    kKeyFlag,
    kTokenFileFlag,
    kInsecurePlaintextFlag,
};

void PrintPoseUsage(std::FILE* out) {
  std::fprintf(out,
               "usage: sightline pose NAME --at T [--server HOST:PORT] [--deadline-ms MS]\n"
               "The pose of session NAME at capture time T, T_world_sensor interpolated between "
               "the poses before and\nafter T (position linearly, rotation by slerp): time, the "
               "two seqs, position (m), quaternion\n(x y z w, world <- sensor) and yaw (deg, "
               "positive turning left).\n\n%s",
               FormatFlagHelp(kPoseFlags).c_str());
}

}  // namespace

int RunPose(std::span<const std::string> args) {
  const ParsedFlags flags = ParseFlags(args, kPoseFlags);
  if (flags.help) {
    PrintPoseUsage(stdout);
    return kExitOk;
  }
  const CommandErrors report{"pose"};
  if (!flags.ok()) return report.Usage(flags.error);
  std::string name;
  if (const std::string error = GetSessionName(flags, &name); !error.empty())
    return report.Usage(error);
  if (!flags.Has("at")) return report.Usage("--at T is required (seconds since the epoch)");
  int64_t at_ns = 0;
  if (const std::string error = GetSecondsNs(flags, "at", 0, &at_ns); !error.empty())
    return report.Usage(error);
  client::CallOptions options;
  if (const std::string error = GetCallOptions(flags, &options); !error.empty())
    return report.Usage(error);

  const auto stub = v1::Maps::NewStub(client::MakeChannel(options.server, options.security));
  const auto context = client::MakeCallContext(options.deadline_ms);
  v1::PoseAtRequest request;
  request.set_session(name);
  request.set_time_ns(at_ns);
  v1::PoseAtResponse response;
  const grpc::Status status = stub->GetPoseAt(context.get(), request, &response);
  if (!status.ok()) return report.Failure(client::DescribeError(status, options));
  std::fputs(client::PoseAtText(response).c_str(), stdout);
  return kExitOk;
}

}  // namespace sightline::cli
