#pragma once
// One run of the agent: source -> filter -> spool -> uplink, with its threads:
//   capture thread   reads the source, filters, encodes and appends to the spool (the spool is
//                    the bounded queue: its cap policy drops the oldest frames as a gap)
//   flusher thread   fsyncs the spool every 50 ms (so nothing waits more than 100 ms)
//   uplink thread    (and one reader per stream) sends the spool and applies acks
// The calling thread prints the status line once a second and owns (joins) all of them.
#include <atomic>

#include "robot_agent/agent_flags.hpp"

namespace sightline::agent {

// Runs until the source is exhausted and every frame is acknowledged (returns 0), until
// `stop_requested` becomes true (stops capturing, syncs the spool, returns 0), or until a
// failure (one line on stderr, returns 1).
int RunAgent(const AgentOptions& options, const std::atomic<bool>& stop_requested);

}  // namespace sightline::agent
