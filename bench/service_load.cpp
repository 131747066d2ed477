// Whole-process service benchmark: a real sightline-server on loopback, fed by N simulated
// agents at a fixed frame rate. Prints frame-sent -> ack latency (p50, p99, max), the ack rate
// achieved, and whether the server kept up, for each session count; then the bytes stored per
// frame. docs/benchmarks.md quotes it.
//   sightline_bench_service [--width W --height H] [--rate HZ] [--seconds S] [--sessions 1,2,4]
#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "core/range_correction.hpp"
#include "core/sim/dp200_simulator.hpp"
#include "core/sim/scenes.hpp"
#include "core/sim/sim_trajectories.hpp"
#include "proto/wire/convert.hpp"
#include "proto/wire/frame_codec.hpp"
#include "sightline/v1/ingest.grpc.pb.h"
#include "sightline/v1/maps.grpc.pb.h"
#include "sightline/v1/sessions.grpc.pb.h"
#include "tests/integration/server_process.hpp"

namespace {

using namespace sightline;
using Clock = std::chrono::steady_clock;

struct Options {
  int width = 64;
  int height = 64;
  double rate_hz = 30;
  double seconds = 10;
  std::vector<int> sessions = {1, 4, 8, 16};
  std::string map_snapshot_every;  // the server's --map-snapshot-every; empty = its default
};

struct Frames {
  core::sim::Dp200Config sensor;
  std::vector<v1::Frame> encoded;  // the robot run forward then back: continuous motion
};

Frames MakeFrames(int width, int height, int count) {
  Frames f;
  f.sensor.exposure = 3.0;
  f.sensor.camera.width = width;
  f.sensor.camera.height = height;
  f.sensor.camera.fx = f.sensor.camera.fy = 61.5 * width / 64.0;
  f.sensor.camera.cx = (width - 1) / 2.0;
  f.sensor.camera.cy = (height - 1) / 2.0;
  core::sim::Dp200Simulator dp200(f.sensor);
  const core::sim::Scene room = core::sim::FurnishedRoom(/*seed=*/7);
  const core::Trajectory truth = core::sim::RobotRunTrajectory();
  std::vector<core::RangeImage> images;
  for (int i = 0; i < count && i < static_cast<int>(truth.size()); ++i)
    images.push_back(
        core::CorrectRange(dp200.Capture(room, truth[i].T_world_sensor), f.sensor.noise).image);
  for (int i = static_cast<int>(images.size()) - 2; i > 0; --i) images.push_back(images[i]);
  for (const core::RangeImage& image : images) f.encoded.push_back(wire::EncodeFrame(image, 0));
  return f;
}

struct SessionResult {
  std::vector<double> latency_ms;
  int sent = 0;
  int acked = 0;
  double seconds = 0;
  std::string error;
};

SessionResult RunSession(const std::string& address, const std::string& name, const Frames& frames,
                         const Options& options) {
  SessionResult result;
  auto channel = grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  {
    auto sessions = v1::Sessions::NewStub(channel);
    v1::CreateSessionRequest request;
    request.set_name(name);
    *request.mutable_sensor()->mutable_camera() = wire::ToProto(frames.sensor.camera);
    *request.mutable_sensor()->mutable_noise() = wire::ToProto(frames.sensor.noise);
    v1::Session session;
    grpc::ClientContext context;
    const grpc::Status status = sessions->Create(&context, request, &session);
    if (!status.ok()) return result.error = status.error_message(), result;
  }
  auto stub = v1::Ingest::NewStub(channel);
  grpc::ClientContext context;
  auto stream = stub->Stream(&context);
  v1::IngestRequest hello;
  hello.mutable_hello()->set_session(name);
  hello.mutable_hello()->set_boot_epoch(1);
  hello.mutable_hello()->set_first_unacked_seq(1);
  stream->Write(hello);
  v1::IngestResponse response;
  if (!stream->Read(&response)) return result.error = "no resume", result;

  const int total = static_cast<int>(options.rate_hz * options.seconds);
  std::vector<Clock::time_point> sent_at(static_cast<size_t>(total) + 1);
  std::atomic<int> acked{0};
  std::mutex mutex;  // guards sent_at reads against writes
  std::thread reader([&] {
    v1::IngestResponse r;
    while (acked < total && stream->Read(&r)) {
      if (!r.has_ack()) continue;
      const int seq = static_cast<int>(r.ack().committed_through());
      const auto now = Clock::now();
      std::lock_guard lock(mutex);
      result.latency_ms.push_back(
          std::chrono::duration<double, std::milli>(now - sent_at[static_cast<size_t>(seq)])
              .count());
      acked = seq;
    }
  });
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(1.0 / options.rate_hz));
  const auto start = Clock::now();
  for (int seq = 1; seq <= total; ++seq) {
    std::this_thread::sleep_until(start + (seq - 1) * period);
    while (seq - acked.load() > 8) std::this_thread::sleep_for(std::chrono::microseconds(200));
    v1::IngestRequest request;
    *request.mutable_frame() = frames.encoded[static_cast<size_t>(seq - 1) % frames.encoded.size()];
    request.mutable_frame()->set_seq(static_cast<uint64_t>(seq));
    request.mutable_frame()->set_capture_time_ns(static_cast<int64_t>(seq) * period.count());
    {
      std::lock_guard lock(mutex);
      sent_at[static_cast<size_t>(seq)] = Clock::now();
    }
    if (!stream->Write(request)) break;
    ++result.sent;
  }
  reader.join();
  result.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  result.acked = acked;
  stream->WritesDone();
  stream->Finish();
  return result;
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())))];
}

}  // namespace

int main(int argc, char** argv) {
  Options options;
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]) == "--help") {
      std::printf(
          "usage: sightline_bench_service [--width W] [--height H] [--rate HZ] [--seconds S]\n"
          "                               [--sessions N,N,...] [--map-snapshot-every N]\n"
          "Streams simulated frames into a real sightline-server over loopback gRPC, one stream\n"
          "per session, and prints the acknowledgement latency (p50, p99, max) and rate for each\n"
          "session count (default 64x64 at 30 Hz for 10 s; sessions 1,4,8,16).\n");
      return 0;
    }
  if (argc % 2 == 0) {
    std::fprintf(stderr, "sightline_bench_service: %s needs a value (--help)\n", argv[argc - 1]);
    return 2;
  }
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i], value = argv[i + 1];
    if (value.empty() || !(std::isdigit(static_cast<unsigned char>(value[0])))) {
      std::fprintf(stderr, "sightline_bench_service: %s: expected a number, got '%s'\n",
                   flag.c_str(), value.c_str());
      return 2;
    }
    if (flag == "--map-snapshot-every")
      options.map_snapshot_every = std::to_string(std::stoi(value));
    else if (flag == "--width")
      options.width = std::stoi(value);
    else if (flag == "--height")
      options.height = std::stoi(value);
    else if (flag == "--rate")
      options.rate_hz = std::stod(value);
    else if (flag == "--seconds")
      options.seconds = std::stod(value);
    else if (flag == "--sessions") {
      options.sessions.clear();
      std::stringstream list(value);
      for (std::string n; std::getline(list, n, ',');) options.sessions.push_back(std::stoi(n));
    } else {
      std::fprintf(stderr, "unknown flag %s\n", flag.c_str());
      return 2;
    }
  }
  const Frames frames = MakeFrames(options.width, options.height, options.width > 100 ? 40 : 150);
  std::printf("frames %dx%d at %.0f Hz for %.0f s per session; server default tracker\n",
              options.width, options.height, options.rate_hz, options.seconds);
  std::printf("%8s %8s %8s %9s %9s %9s %10s %s\n", "sessions", "sent", "acked", "p50_ms", "p99_ms",
              "max_ms", "ack_hz", "kept_up");
  for (int n : options.sessions) {
    testing::ServerProcess server(
        "", 0,
        options.map_snapshot_every.empty()
            ? std::vector<std::string>{}
            : std::vector<std::string>{"--map-snapshot-every", options.map_snapshot_every});
    std::vector<SessionResult> results(static_cast<size_t>(n));
    std::vector<std::thread> threads;
    for (int k = 0; k < n; ++k)
      threads.emplace_back([&, k] {
        results[static_cast<size_t>(k)] =
            RunSession(server.address(), "s" + std::to_string(k), frames, options);
      });
    for (std::thread& t : threads) t.join();
    std::vector<double> all;
    int sent = 0, acked = 0;
    double seconds = 0;
    for (const SessionResult& r : results) {
      if (!r.error.empty()) std::fprintf(stderr, "session error: %s\n", r.error.c_str());
      all.insert(all.end(), r.latency_ms.begin(), r.latency_ms.end());
      sent += r.sent;
      acked += r.acked;
      seconds = std::max(seconds, r.seconds);
    }
    const double target = options.rate_hz * n;
    const double ack_hz = acked / seconds;
    // Kept up: every frame acknowledged, within 5 % of the offered rate, p99 under a second.
    const bool kept_up = acked == sent && ack_hz > 0.95 * target && Percentile(all, 0.99) < 1000;
    std::printf("%8d %8d %8d %9.1f %9.1f %9.1f %10.1f %s\n", n, sent, acked, Percentile(all, 0.5),
                Percentile(all, 0.99), Percentile(all, 1.0), ack_hz, kept_up ? "yes" : "NO");
    {
      // Where the server's time goes: registration (ICP) per frame as the server measured it.
      auto maps = v1::Maps::NewStub(server.Channel());
      grpc::ClientContext context;
      v1::StatsRequest request;
      request.set_session("s0");
      v1::SessionStats stats;
      if (maps->GetStats(&context, request, &stats).ok())
        std::printf("  session s0: registration %.2f ms/frame median, %.2f p95 (server-side)\n",
                    stats.icp_ms_median(), stats.icp_ms_p95());
    }
    std::fflush(stdout);
    server.Stop(SIGTERM);
    struct stat st {};
    if (n == options.sessions.front() && stat(server.db().c_str(), &st) == 0 && acked > 0)
      std::printf(
          "  database: %lld bytes for %d frames = %.0f bytes/frame (frames, poses, meshes)\n",
          static_cast<long long>(st.st_size), acked, static_cast<double>(st.st_size) / acked);
  }
  return 0;
}
