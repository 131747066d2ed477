// `sightline watch NAME [--count N]`: a session's new poses as they are committed
// (Poses.Subscribe), one line each, until N poses, Ctrl-C, or the stream ends.
#include <pthread.h>
#include <signal.h>

#include <atomic>
#include <cstdio>
#include <ctime>
#include <limits>
#include <string>
#include <thread>

#include "clients/cli/commands.hpp"
#include "clients/cli/flags.hpp"
#include "clients/cli/service_flags.hpp"
#include "clients/client/call.hpp"
#include "clients/client/channel.hpp"
#include "clients/client/pose_text.hpp"
#include "sightline/v1/poses.grpc.pb.h"

namespace sightline::cli {
namespace {

constexpr FlagSpec kWatchFlags[] = {
    {"count", "N", "stop after N poses (default: until Ctrl-C or the server ends the stream)"},
    kServerFlag,
    kDeadlineFlag,
    kCaFlag,
    kCertFlag,
    kKeyFlag,
    kTokenFileFlag,
    kInsecurePlaintextFlag,
};

void PrintWatchUsage(std::FILE* out) {
  std::fprintf(out,
               "usage: sightline watch NAME [--count N] [--server HOST:PORT] [--deadline-ms MS]\n"
               "Prints each new pose of session NAME as the server commits it: seq, capture time "
               "(s), position (m),\nyaw (deg, positive turning left), ICP inliers, rms residual "
               "(mm), min eigenvalue ratio and\ndegeneracy, tracked. A reader slower than the "
               "poses sees the newest, skipping older ones.\nThe stream has no deadline: "
               "--deadline-ms bounds connecting to the server only.\nStops after --count poses "
               "or on Ctrl-C (exit 0); a stream that ends with an error exits 1.\n\n%s",
               FormatFlagHelp(kWatchFlags).c_str());
}

}  // namespace

int RunWatch(std::span<const std::string> args) {
  const ParsedFlags flags = ParseFlags(args, kWatchFlags);
  if (flags.help) {
    PrintWatchUsage(stdout);
    return kExitOk;
  }
  const CommandErrors report{"watch"};
  if (!flags.ok()) return report.Usage(flags.error);
  std::string name;
  if (const std::string error = GetSessionName(flags, &name); !error.empty())
    return report.Usage(error);
  int count = 0;
  if (const std::string error =
          GetInt(flags, "count", 0, 1, std::numeric_limits<int>::max(), &count);
      !error.empty())
    return report.Usage(error);
  client::CallOptions options;
  if (const std::string error = GetCallOptions(flags, &options); !error.empty())
    return report.Usage(error);

  // Ctrl-C must end the stream cleanly, and a signal handler may not call into gRPC. So SIGINT
  // and SIGTERM are blocked before gRPC starts its threads (which inherit the mask), and a
  // thread of ours takes them with sigtimedwait and cancels the call.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  const auto channel = client::MakeChannel(options.server, options.security);
  if (const grpc::Status connected = client::WaitForConnection(*channel, options.deadline_ms);
      !connected.ok())
    return report.Failure(client::DescribeError(connected, options));
  const auto stub = v1::Poses::NewStub(channel);
  grpc::ClientContext context;  // no deadline: the stream is endless (reliability §1.8)
  std::atomic<bool> finished{false};
  std::atomic<bool> interrupted{false};
  std::thread canceller([&] {
    const timespec poll = {0, 100'000'000};  // how soon the thread notices `finished`
    while (!finished.load()) {
      if (sigtimedwait(&stop_signals, nullptr, &poll) > 0) {
        interrupted.store(true);
        context.TryCancel();
        return;
      }
    }
  });

  v1::SubscribeRequest request;
  request.set_session(name);
  const auto reader = stub->Subscribe(&context, request);
  std::printf("%s\n", client::WatchHeader().c_str());
  std::fflush(stdout);
  int received = 0;
  v1::Pose pose;
  while ((count == 0 || received < count) && reader->Read(&pose)) {
    std::printf("%s\n", client::WatchLine(pose).c_str());
    std::fflush(stdout);
    ++received;
  }
  const bool counted_out = count > 0 && received >= count;
  if (counted_out) {
    context.TryCancel();
    while (reader->Read(&pose)) {
    }
  }
  const grpc::Status status = reader->Finish();
  finished.store(true);
  canceller.join();
  if (counted_out || interrupted.load()) return kExitOk;
  if (!status.ok()) return report.Failure(client::DescribeError(status, options));
  std::fprintf(stderr, "watch: the server ended the stream after %d poses\n", received);
  return kExitOk;
}

}  // namespace sightline::cli
