#include "robot_agent/agent_flags.hpp"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

#include "proto/wire/convert.hpp"
#include "robot_agent/usb/usb_source_spec.hpp"

namespace sightline::agent {
namespace {

struct FlagSpec {
  const char* name;
  const char* value_name;  // nullptr for a switch
  const char* help;
};

constexpr FlagSpec kFlags[] = {
    {"server", "HOST:PORT", "the sightline-server to send to (required)"},
    {"session", "NAME", "session name [A-Za-z0-9._-]{1,64}, created or reopened (required)"},
    {"ca", "FILE", "PEM CA of the server's certificate (default $SIGHTLINE_CA, else system's)"},
    {"cert", "FILE", "PEM client certificate, for mutual TLS (default $SIGHTLINE_CERT)"},
    {"key", "FILE", "PEM private key of --cert (default $SIGHTLINE_KEY)"},
    {"token-file", "FILE",
     "the bearer token (default $SIGHTLINE_TOKEN_FILE, else $SIGHTLINE_TOKEN)"},
    {"insecure-plaintext", nullptr,
     "no TLS, for a development server on loopback (also $SIGHTLINE_INSECURE_PLAINTEXT=1)"},
    {"source", "SRC", "sim | replay:DIR | usb[:VID:PID] (required); see above"},
    {"sensor", "FILE|PRESET",
     "replay: sensor JSON or preset (tum, 7scenes; with DIR/camera-intrinsics.txt if present) "
     "over DIR/sensor.json"},
    {"frames", "N", "at most N frames in all (default: the whole source)"},
    {"rate", "HZ|max", "capture rate; max: as fast as the source goes (default max)"},
    {"spool", "DIR", "spool directory (default $XDG_STATE_HOME/sightline/agent/NAME)"},
    {"spool-max-mb", "N", "spool cap in MiB (default 256); when full the oldest go as a gap"},
    {"median", "XxYxT", "spatio-temporal median filter, e.g. 3x3x1 (default off)"},
    {"no-window", nullptr, "keep pixels outside the noise model's valid intensity window"},
    {"no-bias", nullptr, "do not subtract the noise model's range bias"},
    {"method", "M", "default | paper: the session's tracker (default: the server's)"},
    {"tracker-config", "FILE",
     "the session's tracker parameters from a JSON file, as `sightline track --config` reads "
     "(docs/tracker-config.md); instead of --method"},
    {"no-model", nullptr,
     "the session aligns to raw keyframes, without the TSDF map the default tracks against"},
    {"model", nullptr, "frame-to-model even with --method paper"},
    {"modulation-mhz", "F", "usb: modulation frequency, MHz (default 20: unambiguous 7.49 m)"},
    {"shutter-us", "N", "usb: exposure / shutter time, microseconds (default 1000)"},
    {"cmr", "N", "usb: ambient-light cancellations (CMR count) per frame (default 1)"},
    {"retention", "R", "all | keyframes | none: frame payloads the server keeps (default all)"},
    {"ack-ledger", "FILE", "append 'session epoch seq' for every frame the server acknowledged"},
};

const FlagSpec* FindFlag(const std::string& name) {
  for (const FlagSpec& spec : kFlags)
    if (name == spec.name) return &spec;
  return nullptr;
}

bool ParseDouble(const std::string& text, double* value) {
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, *value);
  return !text.empty() && ec == std::errc() && ptr == end && std::isfinite(*value);
}

bool ParseInteger(const std::string& text, long long lo, long long hi, long long* value) {
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, *value);
  return !text.empty() && ec == std::errc() && ptr == end && *value >= lo && *value <= hi;
}

// HOST:PORT with a port in 1..65535 ([v6]:PORT allowed); empty when valid.
std::string ValidateServer(const std::string& server) {
  const size_t colon = server.rfind(':');
  long long port = 0;
  if (colon == std::string::npos || colon == 0 ||
      !ParseInteger(server.substr(colon + 1), 1, 65535, &port))
    return "--server: expected HOST:PORT with a port in 1..65535, got '" + server + "'";
  return "";
}

}  // namespace

std::string DefaultSpoolDir(const std::string& session, const std::string& state_home,
                            const std::string& home) {
  const std::string base = !state_home.empty() ? state_home
                           : !home.empty()     ? home + "/.local/state"
                                               : std::string(".");
  return base + "/sightline/agent/" + session;
}

std::string AgentUsage() {
  std::string text =
      "usage: sightline-agent --server HOST:PORT --session NAME --source sim|replay:DIR|usb\n"
      "                       [--sensor FILE|PRESET] [--frames N] [--rate HZ|max] [--spool DIR]\n"
      "                       [--spool-max-mb N] [--median XxYxT] [--no-window] [--no-bias]\n"
      "                       [--method default|paper | --tracker-config FILE] [--[no-]model] "
      "[--retention "
      "all|keyframes|none]\n"
      "                       [--modulation-mhz F] [--shutter-us N] [--cmr N]   (usb)\n"
      "Captures range frames, filters them (validity window, bias correction, optional median),\n"
      "spools them durably on disk and streams them to a sightline-server, which registers and\n"
      "stores them. Frames are deleted from the spool only once the server has committed them;\n"
      "a lost link or a killed agent resumes where it stopped (docs/agent.md).\n\n"
      "Sources:\n"
      "  sim          the simulated DP200 robot run (64x64 with intensity, 150 frames recorded\n"
      "               at 3 Hz, exposure 3: what `sightline simulate --scene room --trajectory\n"
      "               robot-run` writes)\n"
      "  sim-loop     the same run driven forth and back for --frames N frames (long sessions)\n"
      "  replay:DIR   a TUM-layout dataset folder (depth.txt, PNGs, sensor.json)\n"
      "  usb[:VID:PID] a DP200 on USB, live, through this project's own USB protocol\n"
      "               (Canesta's was never published: a device must speak docs/dp200-usb.md's);\n"
      "               the first device with VID:PID (hex; default the placeholder\n"
      "               1234:5678), or usb:BUS/ADDRESS;\n"
      "               configured with --modulation-mhz, --shutter-us, --cmr; an unplugged\n"
      "               sensor is waited for and the session continues when it is back\n"
      "A restarted agent continues a finite source at the first frame it has not spooled yet.\n\n"
      "Flags:\n";
  size_t width = 0;
  for (const FlagSpec& spec : kFlags)
    width = std::max(width, std::string(spec.name).size() +
                                (spec.value_name ? std::string(spec.value_name).size() + 1 : 0));
  for (const FlagSpec& spec : kFlags) {
    std::string left = std::string("  --") + spec.name;
    if (spec.value_name) left += std::string(" ") + spec.value_name;
    text += left + std::string(width + 7 - left.size(), ' ') + spec.help + "\n";
  }
  text +=
      "\nStatus: one line on stderr about once a second (link connecting/up/down, frames\n"
      "captured, sent, acked, spooled, rejected, gaps), and a summary at the end. When the source\n"
      "ends the agent waits until every frame is acknowledged and exits 0. SIGINT/SIGTERM: stop\n"
      "capturing, fsync the spool, exit 0; what is still spooled is sent by the next run.\n"
      "Exit status: 0 done or stopped by a signal, 1 failure, 2 bad flags.\n";
  return text;
}

AgentFlagsResult ParseAgentFlags(std::span<const std::string> args, const std::string& state_home,
                                 const std::string& home) {
  AgentFlagsResult result;
  std::map<std::string, std::string> values;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "--help" || arg == "-h") {
      result.help = true;
      return result;
    }
    if (arg.rfind("--", 0) != 0) {
      result.error = "unexpected argument '" + arg + "' (see --help)";
      return result;
    }
    const size_t eq = arg.find('=');
    const std::string name = arg.substr(2, eq == std::string::npos ? std::string::npos : eq - 2);
    const FlagSpec* spec = FindFlag(name);
    if (!spec) {
      result.error = "unknown flag --" + name + " (see --help)";
      return result;
    }
    if (!spec->value_name) {
      if (eq != std::string::npos) {
        result.error = "--" + name + " takes no value";
        return result;
      }
      values[name] = "";
    } else if (eq != std::string::npos) {
      values[name] = arg.substr(eq + 1);
    } else if (i + 1 < args.size()) {
      values[name] = args[++i];
    } else {
      result.error = "--" + name + " needs a value (" + spec->value_name + ")";
      return result;
    }
  }
  const auto fail = [&](std::string error) {
    result.error = std::move(error);
    return result;
  };
  AgentOptions& options = result.options;
  for (const char* required : {"server", "session", "source"})
    if (!values.count(required)) return fail(std::string("--") + required + " is required");
  options.server = values["server"];
  if (std::string error = ValidateServer(options.server); !error.empty()) return fail(error);
  options.session = values["session"];
  {
    const auto flag_or_env = [&values](const char* flag, const char* env) {
      if (values.count(flag)) return values[flag];
      const char* value = std::getenv(env);
      return std::string(value ? value : "");
    };
    wire::SecuritySources sources;
    const char* plaintext_env = std::getenv("SIGHTLINE_INSECURE_PLAINTEXT");
    sources.plaintext = values.count("insecure-plaintext") > 0 ||
                        (plaintext_env && std::string(plaintext_env) == "1");
    if (!sources.plaintext) {
      sources.ca_file = flag_or_env("ca", "SIGHTLINE_CA");
      sources.cert_file = flag_or_env("cert", "SIGHTLINE_CERT");
      sources.key_file = flag_or_env("key", "SIGHTLINE_KEY");
    } else {
      sources.ca_file = values["ca"];
      sources.cert_file = values["cert"];
      sources.key_file = values["key"];
    }
    sources.token_file = flag_or_env("token-file", "SIGHTLINE_TOKEN_FILE");
    const char* token = std::getenv("SIGHTLINE_TOKEN");
    sources.token_env = token ? token : "";
    if (std::string error = wire::LoadChannelSecurity(sources, &options.security); !error.empty())
      return fail(error);
  }
  if (std::string error = wire::ValidateSessionName(options.session); !error.empty())
    return fail("--session: " + error);
  options.source = values["source"];
  const bool usb_source = usb::IsUsbSpec(options.source);
  if (usb_source) {
    if (const usb::UsbSpecResult spec = usb::ParseUsbSpec(options.source); !spec.ok())
      return fail(spec.error);
  } else if (options.source != "sim" && options.source != "sim-loop" &&
             !(options.source.rfind("replay:", 0) == 0 && options.source.size() > 7)) {
    return fail("--source: expected sim, replay:DIR or usb[:VID:PID], got '" + options.source +
                "'");
  }
  for (const char* device_flag : {"modulation-mhz", "shutter-us", "cmr"})
    if (values.count(device_flag) && !usb_source)
      return fail(std::string("--") + device_flag + " applies to --source usb only");
  if (values.count("modulation-mhz")) {
    double mhz = 0;
    if (!ParseDouble(values["modulation-mhz"], &mhz) || !(mhz >= 1) || mhz > 200)
      return fail("--modulation-mhz: expected a frequency in 1..200 MHz, got '" +
                  values["modulation-mhz"] + "'");
    options.dp200.modulation_frequency_hz = static_cast<uint32_t>(std::llround(mhz * 1e6));
  }
  if (values.count("shutter-us")) {
    long long us = 0;
    if (!ParseInteger(values["shutter-us"], 1, usb::kMaxShutterTimeUs, &us))
      return fail("--shutter-us: expected an integer in 1..1000000, got '" + values["shutter-us"] +
                  "'");
    options.dp200.shutter_time_us = static_cast<uint32_t>(us);
  }
  if (values.count("cmr")) {
    long long cmr = 0;
    if (!ParseInteger(values["cmr"], 0, usb::kMaxCmrCount, &cmr))
      return fail("--cmr: expected an integer in 0.." + std::to_string(usb::kMaxCmrCount) +
                  ", got '" + values["cmr"] + "'");
    options.dp200.cmr_count = static_cast<uint32_t>(cmr);
  }
  if (values.count("sensor")) {
    if (options.source == "sim" || options.source == "sim-loop" || usb_source)
      return fail("--sensor applies to --source replay:DIR only");
    options.sensor = values["sensor"];
  }
  if (values.count("frames")) {
    long long frames = 0;
    if (!ParseInteger(values["frames"], 1, 1'000'000'000, &frames))
      return fail("--frames: expected an integer >= 1, got '" + values["frames"] + "'");
    options.frames = static_cast<int>(frames);
  }
  if (values.count("rate") && values["rate"] != "max") {
    double rate = 0;
    if (!ParseDouble(values["rate"], &rate) || !(rate > 0) || rate > 1000)
      return fail("--rate: expected a rate in Hz in (0, 1000] or max, got '" + values["rate"] +
                  "'");
    options.rate_hz = rate;
  }
  options.spool_dir =
      values.count("spool") ? values["spool"] : DefaultSpoolDir(options.session, state_home, home);
  if (options.spool_dir.empty()) return fail("--spool: the directory is empty");
  if (values.count("spool-max-mb")) {
    long long mb = 0;
    if (!ParseInteger(values["spool-max-mb"], 1, 1 << 20, &mb))
      return fail("--spool-max-mb: expected an integer in 1..1048576, got '" +
                  values["spool-max-mb"] + "'");
    options.spool_max_bytes = static_cast<uint64_t>(mb) << 20;
  }
  if (values.count("median")) {
    const std::string& text = values["median"];
    const std::optional<core::MedianConfig> median = core::ParseMedianConfig(text);
    if (!median)
      return fail("--median: expected XxYxT (three positive integers), got '" + text + "'");
    if (std::string error = median->Validate(); !error.empty())
      return fail("--median " + text + ": " + error);
    options.filter.median = median;
  }
  if (values.count("ack-ledger")) {
    options.ack_ledger = values["ack-ledger"];
    if (options.ack_ledger.empty()) return fail("--ack-ledger: the file name is empty");
  }
  options.filter.validity_window = !values.count("no-window");
  options.filter.bias_correction = !values.count("no-bias");
  if (values.count("method") && values.count("tracker-config"))
    return fail("--tracker-config FILE names its own method; --method contradicts it");
  if (values.count("method")) {
    const std::string& method = values["method"];
    if (method == "default")
      options.tracker.set_method(v1::TRACKING_METHOD_UNSPECIFIED);
    else if (method == "paper")
      options.tracker.set_method(v1::TRACKING_METHOD_PAPER);
    else
      return fail("--method: expected default or paper, got '" + method + "'");
  }
  if (values.count("tracker-config")) {
    const std::string& path = values["tracker-config"];
    std::ifstream in(path);
    if (!in) return fail("--tracker-config " + path + ": cannot read it");
    std::stringstream text;
    text << in.rdbuf();
    if (const std::string error = wire::TrackerParametersFromJson(text.str(), &options.tracker);
        !error.empty())
      return fail("--tracker-config " + path + ": " + error);
  }
  if (values.count("model") && values.count("no-model"))
    return fail("--model and --no-model contradict each other");
  if (values.count("model")) options.tracker.set_model(true);
  if (values.count("no-model")) options.tracker.set_model(false);
  if (values.count("retention")) {
    const std::string& retention = values["retention"];
    if (retention == "all")
      options.retention = v1::FRAME_RETENTION_ALL;
    else if (retention == "keyframes")
      options.retention = v1::FRAME_RETENTION_KEYFRAMES;
    else if (retention == "none")
      options.retention = v1::FRAME_RETENTION_NONE;
    else
      return fail("--retention: expected all, keyframes or none, got '" + retention + "'");
  }
  return result;
}

}  // namespace sightline::agent
