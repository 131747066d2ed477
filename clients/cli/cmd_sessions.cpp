// `sightline sessions list | show NAME | close NAME | delete NAME`: the Sessions service of a
// running server.
#include <cstdio>
#include <string>

#include "clients/cli/commands.hpp"
#include "clients/cli/flags.hpp"
#include "clients/cli/service_flags.hpp"
#include "clients/client/call.hpp"
#include "clients/client/channel.hpp"
#include "clients/client/session_text.hpp"
#include "sightline/v1/sessions.grpc.pb.h"

namespace sightline::cli {
namespace {

constexpr FlagSpec kSessionsFlags[] = {
    kServerFlag,    kDeadlineFlag,         kCaFlag, kCertFlag, kKeyFlag,
    kTokenFileFlag, kInsecurePlaintextFlag};

void PrintSessionsUsage(std::FILE* out) {
  std::fprintf(out,
               "usage: sightline sessions list [--server HOST:PORT] [--deadline-ms MS]\n"
               "       sightline sessions show NAME [--server HOST:PORT] [--deadline-ms MS]\n"
               "       sightline sessions close NAME [--server HOST:PORT] [--deadline-ms MS]\n"
               "       sightline sessions delete NAME [--server HOST:PORT] [--deadline-ms MS]\n"
               "list: a table of the server's sessions (name, state, frames registered / failed "
               "/ rejected,\n      path length, last capture time).\n"
               "show: every field of one session: sensor, tracker parameters, retention, "
               "statistics.\n"
               "close: stop the session accepting frames; its map stays queryable.\n"
               "delete: remove a closed session and all it stored (an admin token); frees the "
               "tenant's\n        storage quota.\n\n%s",
               FormatFlagHelp(kSessionsFlags).c_str());
}

int List(const client::CallOptions& options, const CommandErrors& report) {
  const auto stub = v1::Sessions::NewStub(client::MakeChannel(options.server, options.security));
  const auto context = client::MakeCallContext(options.deadline_ms);
  v1::ListSessionsResponse response;
  const grpc::Status status = stub->List(context.get(), v1::ListSessionsRequest(), &response);
  if (!status.ok()) return report.Failure(client::DescribeError(status, options));
  std::fputs(client::SessionTable(response).c_str(), stdout);
  return kExitOk;
}

int Show(const client::CallOptions& options, const std::string& name, const CommandErrors& report) {
  const auto stub = v1::Sessions::NewStub(client::MakeChannel(options.server, options.security));
  const auto context = client::MakeCallContext(options.deadline_ms);
  v1::GetSessionRequest request;
  request.set_name(name);
  v1::Session session;
  const grpc::Status status = stub->Get(context.get(), request, &session);
  if (!status.ok()) return report.Failure(client::DescribeError(status, options));
  std::fputs(client::FieldText(session).c_str(), stdout);
  return kExitOk;
}

int Close(const client::CallOptions& options, const std::string& name,
          const CommandErrors& report) {
  const auto stub = v1::Sessions::NewStub(client::MakeChannel(options.server, options.security));
  const auto context = client::MakeCallContext(options.deadline_ms);
  v1::CloseSessionRequest request;
  request.set_name(name);
  v1::Session session;
  const grpc::Status status = stub->Close(context.get(), request, &session);
  if (!status.ok()) return report.Failure(client::DescribeError(status, options));
  std::printf("sessions close: '%s' is %s (%llu frames registered)\n", session.name().c_str(),
              client::EnumValueText("SessionState", v1::SessionState_Name(session.state())).c_str(),
              static_cast<unsigned long long>(session.stats().frames_registered()));
  return kExitOk;
}

int Delete(const client::CallOptions& options, const std::string& name,
           const CommandErrors& report) {
  const auto stub = v1::Sessions::NewStub(client::MakeChannel(options.server, options.security));
  const auto context = client::MakeCallContext(options.deadline_ms);
  v1::DeleteSessionRequest request;
  request.set_name(name);
  v1::DeleteSessionResponse response;
  const grpc::Status status = stub->Delete(context.get(), request, &response);
  if (!status.ok()) return report.Failure(client::DescribeError(status, options));
  std::printf("sessions delete: '%s' deleted, %.1f MB freed\n", response.name().c_str(),
              static_cast<double>(response.bytes_freed()) / 1e6);
  return kExitOk;
}

}  // namespace

int RunSessions(std::span<const std::string> args) {
  const ParsedFlags flags = ParseFlags(args, kSessionsFlags);
  if (flags.help) {
    PrintSessionsUsage(stdout);
    return kExitOk;
  }
  const CommandErrors report{"sessions"};
  if (!flags.ok()) return report.Usage(flags.error);
  if (flags.positional.empty())
    return report.Usage("expected list, show NAME, close NAME or delete NAME (see --help)");
  const std::string& verb = flags.positional[0];
  const size_t expected = verb == "list" ? 1 : 2;
  if (verb != "list" && verb != "show" && verb != "close" && verb != "delete")
    return report.Usage("unknown subcommand '" + verb + "': expected list, show, close or delete");
  if (flags.positional.size() != expected)
    return report.Usage(verb + (expected == 1 ? " takes no arguments" : " takes one NAME") +
                        ", got " + std::to_string(flags.positional.size() - 1) + " (see --help)");
  client::CallOptions options;
  if (const std::string error = GetCallOptions(flags, &options); !error.empty())
    return report.Usage(error);
  if (verb != "list")
    if (const std::string error = CheckSessionName(flags.positional[1]); !error.empty())
      return report.Usage(error);
  if (verb == "list") return List(options, CommandErrors{"sessions list"});
  if (verb == "show") return Show(options, flags.positional[1], CommandErrors{"sessions show"});
  if (verb == "delete")
    return Delete(options, flags.positional[1], CommandErrors{"sessions delete"});
  return Close(options, flags.positional[1], CommandErrors{"sessions close"});
}

}  // namespace sightline::cli
