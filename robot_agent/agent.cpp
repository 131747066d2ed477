#include "robot_agent/agent.hpp"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <string>
#include <thread>

#include "core/frame_filter.hpp"
#include "proto/wire/convert.hpp"
#include "proto/wire/frame_codec.hpp"
#include "robot_agent/frame_source.hpp"
#include "robot_agent/spool.hpp"
#include "robot_agent/uplink.hpp"

namespace sightline::agent {
namespace {

using Clock = std::chrono::steady_clock;

constexpr auto kSyncInterval = std::chrono::milliseconds(50);
constexpr auto kStatusInterval = std::chrono::seconds(1);
constexpr auto kMainTick = std::chrono::milliseconds(50);

std::mutex log_mutex;  // one line at a time on stderr

void LogLine(const std::string& line) {
  std::lock_guard lock(log_mutex);
  std::fprintf(stderr, "sightline-agent: %s\n", line.c_str());
}

v1::SensorDescription ToSensorProto(const io::SensorDescription& sensor) {
  v1::SensorDescription out;
  out.set_name(sensor.name);
  *out.mutable_camera() = wire::ToProto(sensor.camera);
  *out.mutable_noise() = wire::ToProto(sensor.noise);
  return out;
}

double MiB(uint64_t bytes) { return static_cast<double>(bytes) / (1 << 20); }

// What the capture thread reports.
struct CaptureCounts {
  std::atomic<uint64_t> captured{0};  // frames appended to the spool by this run
  std::atomic<uint64_t> dropped{0};   // frames dropped by the spool's cap policy
  std::atomic<uint64_t> skipped{0};   // frames the source could not read (passed over)
  std::atomic<bool> done{false};      // the source is exhausted (or failed)
};

std::string StatusLine(const UplinkStats& link, const SpoolStats& spool,
                       const CaptureCounts& capture, int total_frames) {
  char line[320];
  std::snprintf(line, sizeof line,
                "link %s | captured %llu (%llu/%d) | sent %llu | acked %llu | spooled %llu "
                "(%.1f MiB on disk) | rejected %llu | dropped %llu",
                LinkStateName(link.link), static_cast<unsigned long long>(capture.captured.load()),
                static_cast<unsigned long long>(spool.next_seq - 1), total_frames,
                static_cast<unsigned long long>(link.sent),
                static_cast<unsigned long long>(spool.acked_through),
                static_cast<unsigned long long>(spool.frames), MiB(spool.bytes),
                static_cast<unsigned long long>(link.rejected),
                static_cast<unsigned long long>(spool.dropped_frames));
  return line;
}

}  // namespace

int RunAgent(const AgentOptions& options, const std::atomic<bool>& stop_requested) {
  SpoolConfig spool_config;
  spool_config.dir = options.spool_dir;
  spool_config.session = options.session;
  spool_config.source = options.source;
  spool_config.max_bytes = options.spool_max_bytes;
  spool_config.log = LogLine;
  SpoolOpenResult opened = Spool::Open(spool_config);
  if (!opened.ok()) {
    LogLine(opened.error);
    return 1;
  }
  Spool& spool = *opened.spool;
  AckLedger ack_ledger(options.ack_ledger, options.session, spool.epoch(),
                       spool.Stats().acked_through);
  if (!ack_ledger.ok()) {
    LogLine(ack_ledger.error());
    return 1;
  }

  SourceOptions source_options;
  source_options.spec = options.source;
  source_options.sensor = options.sensor;
  source_options.max_frames = options.frames;
  // seq k carries source frame k - 1: a restarted agent continues where this spool stopped.
  source_options.start_index = static_cast<int>(spool.FramesAppended());
  source_options.dp200 = options.dp200;
  source_options.log = LogLine;
  SourceOpenResult source_opened = OpenFrameSource(source_options);
  if (!source_opened.ok()) {
    LogLine(source_opened.error);
    return source_opened.usage_error ? 2 : 1;
  }
  FrameSource& source = *source_opened.source;
  const v1::SensorDescription sensor = ToSensorProto(source.Sensor());
  if (std::string error = wire::ValidateSensor(sensor); !error.empty()) {
    LogLine("the source's sensor is unusable: " + error);
    return 1;
  }
  const SpoolStats at_start = spool.Stats();
  LogLine("session " + options.session + ", source " + options.source + " (" +
          std::to_string(source.FrameCount()) + " frames), spool " + options.spool_dir +
          " (epoch " + std::to_string(at_start.epoch) + ", next seq " +
          std::to_string(at_start.next_seq) + ", " + std::to_string(at_start.frames) +
          " frames to resend)");
  if (source.NextIndex() > 0)
    LogLine("resuming the source at frame " + std::to_string(source.NextIndex()) +
            " (the earlier ones were spooled by a previous run)");

  UplinkConfig uplink_config;
  uplink_config.server = options.server;
  uplink_config.session = options.session;
  uplink_config.security = options.security;
  uplink_config.sensor = sensor;
  uplink_config.tracker = options.tracker;
  uplink_config.retention = options.retention;
  uplink_config.log = LogLine;
  uplink_config.ack_ledger = &ack_ledger;
  if (const char* every = std::getenv("SIGHTLINE_TEST_DUPLICATE_EVERY"))  // test only
    uplink_config.test_duplicate_every = std::atoi(every);
  Uplink uplink(uplink_config, &spool);
  uplink.Start();

  std::atomic<bool> stop_threads{false};
  std::thread flusher([&] {
    while (!stop_threads) {
      const std::string error = spool.Sync();
      if (!error.empty()) LogLine("spool sync failed: " + error);
      std::this_thread::sleep_for(kSyncInterval);
    }
  });

  CaptureCounts capture;
  std::string capture_error;  // written by the capture thread before `done`
  std::thread capturer([&] {
    core::FrameFilter filter(options.filter, source.Sensor().noise);
    const auto period = options.rate_hz > 0
                            ? std::chrono::duration_cast<Clock::duration>(
                                  std::chrono::duration<double>(1.0 / options.rate_hz))
                            : Clock::duration::zero();
    Clock::time_point next_capture = Clock::now();
    while (!stop_threads && !stop_requested) {
      SourceFrame frame = source.Next();
      for (const std::string& skipped : frame.skipped) LogLine("source: " + skipped + "; skipped");
      capture.skipped += frame.skipped.size();
      if (!frame.image) {
        capture_error = frame.error;
        break;
      }
      const core::FrameFilterResult filtered = filter.Apply(*frame.image);
      const SpoolAppendResult appended =
          spool.Append(wire::EncodeFrame(filtered.image, /*seq=*/0, /*compress=*/true));
      ++capture.captured;
      if (appended.dropped)
        capture.dropped += appended.dropped->to_seq - appended.dropped->from_seq + 1;
      if (period > Clock::duration::zero()) {
        next_capture += period;
        while (!stop_threads && !stop_requested && Clock::now() < next_capture)
          std::this_thread::sleep_for(
              std::min<Clock::duration>(next_capture - Clock::now(), kMainTick));
      }
    }
    capture.done = true;
  });

  bool source_reported = false;
  bool stopped_by_signal = false;
  Clock::time_point next_status = Clock::now() + kStatusInterval;
  while (true) {
    if (stop_requested) {
      stopped_by_signal = true;
      break;
    }
    if (capture.done && !source_reported) {
      source_reported = true;
      if (!capture_error.empty()) LogLine("source failed: " + capture_error);
      uplink.SourceDone();
    }
    if (uplink.Finished()) break;
    if (Clock::now() >= next_status) {
      LogLine(StatusLine(uplink.Stats(), spool.Stats(), capture, source.FrameCount()));
      next_status += kStatusInterval;
    }
    std::this_thread::sleep_for(kMainTick);
  }

  stop_threads = true;
  source.Cancel();  // a live source may be waiting for its sensor
  capturer.join();
  uplink.Stop();
  flusher.join();
  const std::string close_error = spool.Close();
  if (!close_error.empty()) LogLine("spool close: " + close_error);

  const UplinkStats link = uplink.Stats();
  const SpoolStats left = spool.Stats();
  const uint64_t unacked = left.next_seq - 1 - std::min(left.next_seq - 1, left.acked_through);
  LogLine(std::string(stopped_by_signal ? "stopped by signal" : "finished") + ": captured " +
          std::to_string(capture.captured.load()) + " frames this run (seq 1.." +
          std::to_string(left.next_seq - 1) + " of epoch " + std::to_string(left.epoch) +
          "), sent " + std::to_string(link.sent) + ", acked through " +
          std::to_string(left.acked_through) + ", rejected " + std::to_string(link.rejected) +
          ", dropped " + std::to_string(capture.dropped.load()) + ", " + std::to_string(unacked) +
          " unacked left in the spool" + (unacked > 0 ? " (sent by the next run)" : "") +
          (capture.skipped > 0
               ? ", " + std::to_string(capture.skipped.load()) + " unreadable frames skipped"
               : std::string()));
  const std::string fatal = uplink.FatalError();
  if (!fatal.empty()) {
    LogLine("failed: " + fatal + " (frames stay in " + options.spool_dir + ")");
    return 1;
  }
  if (!capture_error.empty()) return 1;
  if (!close_error.empty()) return 1;
  return 0;
}

}  // namespace sightline::agent
