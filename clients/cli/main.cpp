// `sightline <command> [args]`: dispatches to the commands listed in commands.hpp.
#include <cstdio>
#include <string>
#include <vector>

#include "clients/cli/commands.hpp"
#include "io/frame_memory.hpp"

namespace {

void PrintUsage(std::FILE* out) {
  std::fprintf(out, "usage: sightline <command> [args]    (sightline <command> --help)\n\n");
  std::fprintf(out, "commands:\n");
  for (const sightline::cli::Command& command : sightline::cli::kCommands)
    std::fprintf(out, "  %-12.*s %.*s\n", static_cast<int>(command.name.size()),
                 command.name.data(), static_cast<int>(command.summary.size()),
                 command.summary.data());
}

}  // namespace

int main(int argc, char** argv) {
  sightline::io::KeepFrameBuffersMapped();
  using namespace sightline::cli;
  const std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty()) {
    PrintUsage(stderr);
    return kExitUsage;
  }
  if (args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
    PrintUsage(stdout);
    return kExitOk;
  }
  for (const Command& command : kCommands)
    if (command.name == args[0]) return command.run(std::span(args).subspan(1));
  std::fprintf(stderr, "sightline: unknown command '%s' (see sightline --help)\n", args[0].c_str());
  return kExitUsage;
}
