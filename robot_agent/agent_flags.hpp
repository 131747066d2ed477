#pragma once
// The command line of sightline-agent: a small flag parser (`--name value`, `--name=value`,
// switches, `--help`) and the validated options it yields. Every check happens here, once; a
// bad flag is one line of error and exit status 2.
#include <cstdint>
#include <optional>
#include <span>
#include <string>

#include "core/frame_filter.hpp"
#include "proto/wire/channel_security.hpp"
#include "robot_agent/usb/dp200_protocol.hpp"
#include "sightline/v1/types.pb.h"

namespace sightline::agent {

struct AgentOptions {
  std::string server;                 // HOST:PORT
  std::string session;                // session name ([A-Za-z0-9._-]{1,64})
  wire::ChannelSecurity security;     // --ca/--cert/--key/--token-file (files read) or env
  std::string source;                 // "sim" | "replay:DIR" | "usb[:VID:PID]" (usb_source_spec)
  std::optional<std::string> sensor;  // --sensor FILE|PRESET (replay only)
  int frames = 0;                     // > 0: stop after this many frames in all
  double rate_hz = 0;                 // capture pacing; 0 = as fast as the source gives frames
  std::string spool_dir;              // resolved: --spool or the per-session default
  uint64_t spool_max_bytes = 256ull << 20;
  core::FrameFilterConfig filter;
  // --method, or --tracker-config FILE, then --[no-]model: the session's tracker parameters
  // (unset: the server's default).
  v1::TrackerParameters tracker;
  usb::Dp200Settings dp200;  // usb: --modulation-mhz, --shutter-us, --cmr
  v1::FrameRetention retention = v1::FRAME_RETENTION_UNSPECIFIED;  // the server's default: all
  std::string ack_ledger;  // --ack-ledger FILE: one "session epoch seq" line per acked frame
};

struct AgentFlagsResult {
  AgentOptions options;
  bool help = false;
  std::string error;  // empty on success
  bool ok() const { return error.empty(); }
};

// Parses argv[1..]. `state_home` and `home` are $XDG_STATE_HOME and $HOME (may be empty), for
// the default spool directory.
AgentFlagsResult ParseAgentFlags(std::span<const std::string> args, const std::string& state_home,
                                 const std::string& home);

// $XDG_STATE_HOME/sightline/agent/<session>, or ~/.local/state/sightline/agent/<session>.
std::string DefaultSpoolDir(const std::string& session, const std::string& state_home,
                            const std::string& home);

// The --help text.
std::string AgentUsage();

}  // namespace sightline::agent
