// sightline-agent: streams range frames from a source to a sightline-server (docs/agent.md).
#include <signal.h>
#include <stdlib.h>

#include <atomic>
#include <cstdio>
#include <string>
#include <vector>

#include "robot_agent/agent.hpp"
#include "robot_agent/agent_flags.hpp"

namespace {

std::atomic<bool> stop_requested{false};  // set by SIGINT / SIGTERM
static_assert(std::atomic<bool>::is_always_lock_free, "set from a signal handler");

extern "C" void OnStopSignal(int) { stop_requested.store(true); }

std::string Env(const char* name) {
  const char* value = getenv(name);
  return value ? value : "";
}

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::string> args(argv + 1, argv + argc);
  const sightline::agent::AgentFlagsResult flags =
      sightline::agent::ParseAgentFlags(args, Env("XDG_STATE_HOME"), Env("HOME"));
  if (flags.help) {
    std::fputs(sightline::agent::AgentUsage().c_str(), stdout);
    return 0;
  }
  if (!flags.ok()) {
    std::fprintf(stderr, "sightline-agent: %s\n", flags.error.c_str());
    return 2;
  }
  struct sigaction action = {};
  action.sa_handler = OnStopSignal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  signal(SIGPIPE, SIG_IGN);
  return sightline::agent::RunAgent(flags.options, stop_requested);
}
