#pragma once
// /metrics in the Prometheus text exposition format (version 0.0.4): per-session counters and
// gauges, and the server's own (sessions, subscribers, database size, commit latency) for those
// who may see them.
#include <cstdint>
#include <string>
#include <vector>

#include "server/latency_histogram.hpp"
#include "sightline/v1/types.pb.h"

namespace sightline::server {

// What one scrape shows. A tenant's token gets its own sessions only; the server-wide part
// (every tenant's load) is for a metrics token or an admin of "default" (SeesServerWideMetrics).
struct MetricsSnapshot {
  std::vector<v1::Session> sessions;  // the scraper's own, with statistics
  bool server_wide = false;           // false: the fields below are left out of the text
  size_t all_open = 0;                // sessions of every tenant, by state
  size_t all_closed = 0;
  size_t pose_subscribers = 0;  // gRPC Poses.Subscribe and HTTP event streams
  uint64_t database_bytes = 0;  // main file + WAL
  uint64_t commits = 0;
  uint64_t failed_commits = 0;
  LatencySnapshot commit_latency;
  uint64_t http_requests = 0;
};

std::string RenderMetrics(const MetricsSnapshot& snapshot);

// A label value escaped as the format requires (backslash, double quote, newline).
std::string EscapeLabelValue(const std::string& value);

}  // namespace sightline::server
