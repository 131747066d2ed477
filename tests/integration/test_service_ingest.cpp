// The service over real gRPC on loopback, against a real sightline-server process with a
// temporary database: one session end to end, bad frames, four concurrent sessions, live
// subscribers, and a restart.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "core/range_correction.hpp"
#include "core/sim/dp200_simulator.hpp"
#include "core/sim/scenes.hpp"
#include "core/sim/sim_trajectories.hpp"
#include "core/trajectory_metrics.hpp"
#include "core/triangle_mesh.hpp"
#include "proto/wire/convert.hpp"
#include "proto/wire/frame_codec.hpp"
#include "server_process.hpp"
#include "sightline/v1/ingest.grpc.pb.h"
#include "sightline/v1/maps.grpc.pb.h"
#include "sightline/v1/poses.grpc.pb.h"
#include "sightline/v1/sessions.grpc.pb.h"
// Last: it pulls in <resolv.h>, whose _res macro breaks Eigen headers included after it.
#include <httplib.h>

namespace sightline::testing {
namespace {

using Stream = grpc::ClientReaderWriter<v1::IngestRequest, v1::IngestResponse>;

// The simulated robot run as the agent would send it (bias-corrected DP200 frames).
struct SimRun {
  core::sim::Dp200Config sensor;
  core::Trajectory truth;
  std::vector<core::RangeImage> frames;
};

const SimRun& RobotRun() {
  static const SimRun run = [] {
    SimRun r;
    r.sensor.exposure = 3.0;
    r.sensor.seed = 2;
    core::sim::Dp200Simulator dp200(r.sensor);
    const core::sim::Scene room = core::sim::FurnishedRoom(/*seed=*/7);
    r.truth = core::sim::RobotRunTrajectory();
    for (const core::StampedPose& pose : r.truth) {
      core::RangeImage frame =
          core::CorrectRange(dp200.Capture(room, pose.T_world_sensor), r.sensor.noise).image;
      frame.t_capture_ns = static_cast<int64_t>(std::llround(pose.t_s * 1e9));
      r.frames.push_back(std::move(frame));
    }
    return r;
  }();
  return run;
}

std::unique_ptr<grpc::ClientContext> Context(int deadline_ms = 10000) {
  auto context = std::make_unique<grpc::ClientContext>();
  context->set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(deadline_ms));
  return context;
}

v1::Session CreateSession(grpc::Channel* channel, const std::string& name,
                          grpc::Status* status_out = nullptr,
                          v1::FrameRetention retention = v1::FRAME_RETENTION_ALL,
                          std::optional<bool> model = std::nullopt) {
  auto stub = v1::Sessions::NewStub(std::shared_ptr<grpc::Channel>(channel, [](auto*) {}));
  v1::CreateSessionRequest request;
  request.set_name(name);
  request.mutable_sensor()->set_name("dp200-sim");
  *request.mutable_sensor()->mutable_camera() = wire::ToProto(RobotRun().sensor.camera);
  *request.mutable_sensor()->mutable_noise() = wire::ToProto(RobotRun().sensor.noise);
  request.set_retention(retention);
  if (model) request.mutable_tracker()->set_model(*model);
  v1::Session session;
  const grpc::Status status = stub->Create(Context().get(), request, &session);
  if (status_out)
    *status_out = status;
  else
    EXPECT_TRUE(status.ok()) << status.error_message();
  return session;
}

// One ingest stream with its context.
struct Ingest {
  std::unique_ptr<grpc::ClientContext> context = std::make_unique<grpc::ClientContext>();
  std::unique_ptr<v1::Ingest::Stub> stub;
  std::unique_ptr<Stream> stream;

  Ingest(const std::shared_ptr<grpc::Channel>& channel, const std::string& session, uint64_t epoch,
         uint64_t* committed = nullptr) {
    stub = v1::Ingest::NewStub(channel);
    stream = stub->Stream(context.get());
    v1::IngestRequest hello;
    hello.mutable_hello()->set_session(session);
    hello.mutable_hello()->set_boot_epoch(epoch);
    hello.mutable_hello()->set_first_unacked_seq(1);
    stream->Write(hello);
    v1::IngestResponse resume;
    if (stream->Read(&resume) && committed) *committed = resume.resume().committed_through();
  }
  v1::IngestResponse Send(const v1::Frame& frame) {
    v1::IngestRequest request;
    *request.mutable_frame() = frame;
    EXPECT_TRUE(stream->Write(request));
    v1::IngestResponse response;
    EXPECT_TRUE(stream->Read(&response));
    return response;
  }
  grpc::Status Close() {
    stream->WritesDone();
    v1::IngestResponse extra;
    while (stream->Read(&extra)) {
    }
    return stream->Finish();
  }
};

std::vector<v1::Pose> Trajectory(grpc::Channel* channel, const std::string& name) {
  auto stub = v1::Maps::NewStub(std::shared_ptr<grpc::Channel>(channel, [](auto*) {}));
  v1::TrajectoryRequest request;
  request.set_session(name);
  v1::Trajectory trajectory;
  const grpc::Status status = stub->GetTrajectory(Context().get(), request, &trajectory);
  EXPECT_TRUE(status.ok()) << status.error_message();
  return {trajectory.poses().begin(), trajectory.poses().end()};
}

// The first column of the first row of `sql` on a read-only connection, as text (the SQLite
// error message when the query fails).
std::string QueryFirst(const std::string& db_path, const std::string& sql) {
  sqlite3* db = nullptr;
  sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  sqlite3_stmt* q = nullptr;
  sqlite3_prepare_v2(db, sql.c_str(), -1, &q, nullptr);
  const unsigned char* text = sqlite3_step(q) == SQLITE_ROW ? sqlite3_column_text(q, 0) : nullptr;
  std::string result = text ? reinterpret_cast<const char*>(text) : sqlite3_errmsg(db);
  sqlite3_finalize(q);
  sqlite3_close(db);
  return result;
}

std::string IntegrityCheck(const std::string& db_path) {
  return QueryFirst(db_path, "PRAGMA integrity_check");
}

// Runs `sql` on a read-write connection (with the server stopped); "" or SQLite's message.
std::string ExecSql(const std::string& db_path, const std::string& sql) {
  sqlite3* db = nullptr;
  sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr);
  char* message = nullptr;
  const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &message);
  std::string error = rc == SQLITE_OK ? "" : (message ? message : sqlite3_errmsg(db));
  sqlite3_free(message);
  sqlite3_close(db);
  return error;
}

int64_t Count(const std::string& db_path, const std::string& sql) {
  const std::string text = QueryFirst(db_path, sql);
  return !text.empty() && std::isdigit(static_cast<unsigned char>(text[0])) ? std::stoll(text) : -1;
}

bool SamePose(const v1::Pose& a, const v1::Pose& b) {
  return a.seq() == b.seq() && a.tx() == b.tx() && a.ty() == b.ty() && a.tz() == b.tz() &&
         a.qw() == b.qw() && a.qx() == b.qx() && a.qy() == b.qy() && a.qz() == b.qz();
}

// Streams the whole robot run into `name`; returns the acknowledged poses.
std::vector<v1::Pose> StreamRobotRun(const std::shared_ptr<grpc::Channel>& channel,
                                     const std::string& name, int frames = 150,
                                     const std::function<void(int)>& after_frame = {}) {
  Ingest ingest(channel, name, /*epoch=*/1);
  std::vector<v1::Pose> acked;
  for (int i = 0; i < frames; ++i) {
    const v1::IngestResponse r = ingest.Send(wire::EncodeFrame(RobotRun().frames[i], i + 1));
    EXPECT_TRUE(r.has_ack()) << "frame " << i + 1 << ": " << r.DebugString();
    EXPECT_EQ(r.ack().committed_through(), static_cast<uint64_t>(i + 1));
    acked.push_back(r.ack().pose());
    if (after_frame) after_frame(i + 1);
  }
  EXPECT_TRUE(ingest.Close().ok());
  return acked;
}

TEST(Service, OneSessionEndToEndWithinTheAteBoundAndStoredAsAcknowledged) {
  ServerProcess server;
  auto channel = server.Channel();
  CreateSession(channel.get(), "run");
  size_t live_poses = 0;
  const std::vector<v1::Pose> acked = StreamRobotRun(channel, "run", 150, [&](int sent) {
    if (sent == 75) live_poses = Trajectory(channel.get(), "run").size();  // while streaming
  });
  EXPECT_EQ(live_poses, 75u) << "queries must see what is committed while the session is live";
  const std::vector<v1::Pose> stored = Trajectory(channel.get(), "run");
  ASSERT_EQ(stored.size(), acked.size());
  for (size_t i = 0; i < stored.size(); ++i)
    EXPECT_TRUE(SamePose(stored[i], acked[i])) << "pose " << i;
  core::Trajectory estimate;
  for (const v1::Pose& p : stored)
    estimate.push_back({p.capture_time_ns() * 1e-9, wire::FromPose(p)});
  const core::TrajectoryEvaluation eval = core::EvaluateTrajectory(RobotRun().truth, estimate);
  ASSERT_TRUE(eval.ok()) << eval.error;
  std::printf("service robot run: ATE %.1f mm over %d poses\n", 1000 * eval.errors.ate_rmse_m,
              eval.errors.pairs);
  // The service default (pyramid, motion prior, keyframes) measured 5-9 mm offline on this run
  // (docs/registration.md); the bound leaves room for seed-to-seed variation.
  EXPECT_LT(eval.errors.ate_rmse_m, 0.03);
  EXPECT_EQ(server.Stop(SIGTERM), 0);
  EXPECT_EQ(IntegrityCheck(server.db()), "ok");
  EXPECT_EQ(Count(server.db(), "SELECT COUNT(*) FROM poses"), 150);
  EXPECT_GT(Count(server.db(), "SELECT COUNT(*) FROM meshes"), 0);
}

TEST(Service, BadFramesGetAClearStatusAndDamageNothingStored) {
  ServerProcess server;
  auto channel = server.Channel();
  CreateSession(channel.get(), "bad");
  const auto& frames = RobotRun().frames;
  Ingest ingest(channel, "bad", /*epoch=*/7);
  std::vector<v1::Pose> good;
  for (int i = 0; i < 5; ++i)
    good.push_back(ingest.Send(wire::EncodeFrame(frames[i], i + 1)).ack().pose());

  const auto expect_rejected = [&](v1::Frame frame, int code, const char* what) {
    const v1::IngestResponse r = ingest.Send(frame);
    ASSERT_TRUE(r.has_rejected()) << what << ": " << r.DebugString();
    EXPECT_EQ(r.rejected().code(), code) << what << ": " << r.rejected().message();
    EXPECT_FALSE(r.rejected().message().empty());
    std::printf("%-24s -> code %d: %s\n", what, r.rejected().code(),
                r.rejected().message().c_str());
  };
  uint64_t seq = 6;
  core::RangeImage small(32, 32, true);
  expect_rejected(wire::EncodeFrame(small, seq++), 3, "wrong size");
  core::RangeImage nan_intensity = frames[5];
  nan_intensity.intensity[100] = std::nanf("");
  expect_rejected(wire::EncodeFrame(nan_intensity, seq++), 3, "NaN intensity");
  core::RangeImage negative = frames[5];
  negative.range_m[7] = -1.0f;
  expect_rejected(wire::EncodeFrame(negative, seq++), 3, "negative range");
  v1::Frame truncated = wire::EncodeFrame(frames[5], seq++);
  truncated.set_range(truncated.range().substr(0, truncated.range().size() / 2));
  expect_rejected(truncated, 3, "truncated payload");
  v1::Frame corrupt = wire::EncodeFrame(frames[5], seq++, /*compress=*/false);
  corrupt.mutable_range()->at(1000) ^= 0x5A;
  expect_rejected(corrupt, 15, "corrupt payload");
  v1::Frame absurd = wire::EncodeFrame(frames[5], seq++);
  absurd.set_width(1u << 30);
  absurd.set_height(1u << 30);
  expect_rejected(absurd, 3, "absurd dimensions");
  v1::Frame no_encoding = wire::EncodeFrame(frames[5], seq++);
  no_encoding.set_encoding(v1::FRAME_ENCODING_UNSPECIFIED);
  expect_rejected(no_encoding, 3, "unknown encoding");
  v1::Frame reused = wire::EncodeFrame(frames[6], 3);  // seq 3 again, other content
  expect_rejected(reused, 6, "seq reused, other data");
  // A re-sent identical frame is acknowledged again with its stored pose, not stored twice.
  const v1::IngestResponse again = ingest.Send(wire::EncodeFrame(frames[2], 3));
  ASSERT_TRUE(again.has_ack());
  EXPECT_TRUE(SamePose(again.ack().pose(), good[2]));
  // Ingest goes on after all of that.
  const v1::IngestResponse next = ingest.Send(wire::EncodeFrame(frames[5], seq));
  ASSERT_TRUE(next.has_ack()) << next.DebugString();
  EXPECT_EQ(next.ack().committed_through(), seq);
  EXPECT_TRUE(ingest.Close().ok());

  const std::vector<v1::Pose> stored = Trajectory(channel.get(), "bad");
  ASSERT_EQ(stored.size(), 6u);
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(SamePose(stored[i], good[i]));
  EXPECT_EQ(server.Stop(SIGTERM), 0);
  EXPECT_EQ(IntegrityCheck(server.db()), "ok");
  EXPECT_EQ(Count(server.db(), "SELECT COUNT(*) FROM frames WHERE status = 'rejected'"), 7);
  EXPECT_EQ(Count(server.db(), "SELECT COUNT(*) FROM frames WHERE seq = 3"), 1);
}

TEST(Service, ProtocolErrorsEndTheStreamWithAStatus) {
  ServerProcess server;
  auto channel = server.Channel();
  CreateSession(channel.get(), "s");
  {
    Ingest unknown(channel, "nope", 1);
    EXPECT_EQ(unknown.Close().error_code(), grpc::StatusCode::NOT_FOUND);
  }
  {
    auto stub = v1::Ingest::NewStub(channel);
    grpc::ClientContext context;
    auto stream = stub->Stream(&context);
    v1::IngestRequest frame;
    *frame.mutable_frame() = wire::EncodeFrame(RobotRun().frames[0], 1);
    stream->Write(frame);  // no hello first
    stream->WritesDone();
    v1::IngestResponse r;
    while (stream->Read(&r)) {
    }
    EXPECT_EQ(stream->Finish().error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  }
  {
    Ingest zero_epoch(channel, "s", 0);
    EXPECT_EQ(zero_epoch.Close().error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  }
  grpc::Status status;
  CreateSession(channel.get(), "bad name!", &status);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  CreateSession(channel.get(), "s", &status);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::ALREADY_EXISTS);
}

TEST(Service, FourConcurrentSessionsAreIsolatedFromAGarbageFeed) {
  // Alone first: the reference poses.
  std::vector<v1::Pose> alone;
  {
    ServerProcess server;
    CreateSession(server.Channel().get(), "alone");
    alone = StreamRobotRun(server.Channel(), "alone", 60);
  }
  ServerProcess server;
  for (const char* name : {"a", "b", "c", "garbage"}) CreateSession(server.Channel().get(), name);
  std::vector<std::vector<v1::Pose>> results(3);
  std::vector<std::thread> threads;
  for (int k = 0; k < 3; ++k)
    threads.emplace_back([&, k] {
      results[k] = StreamRobotRun(server.Channel(), std::string(1, char('a' + k)), 60);
    });
  std::atomic<int> garbage_rejected{0};
  threads.emplace_back([&] {
    Ingest ingest(server.Channel(), "garbage", 1);
    for (uint64_t seq = 1; seq <= 60; ++seq) {
      v1::Frame f = wire::EncodeFrame(RobotRun().frames[0], seq);
      f.set_range("not a zstd frame at all");
      if (ingest.Send(f).has_rejected()) ++garbage_rejected;
    }
    ingest.Close();
  });
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(garbage_rejected.load(), 60);
  for (int k = 0; k < 3; ++k) {
    ASSERT_EQ(results[k].size(), alone.size());
    for (size_t i = 0; i < alone.size(); ++i)
      EXPECT_TRUE(SamePose(results[k][i], alone[i])) << "session " << k << " pose " << i;
  }
}

// The server's live subscriber count (sightline_pose_subscribers on its HTTP /metrics).
int PoseSubscribersGauge(const std::string& http_address) {
  const size_t colon = http_address.rfind(':');
  httplib::Client http(http_address.substr(0, colon), std::stoi(http_address.substr(colon + 1)));
  const httplib::Result r = http.Get("/metrics");
  if (!r || r->status != 200) return -1;
  const std::string name = "\nsightline_pose_subscribers ";
  const size_t at = r->body.find(name);
  return at == std::string::npos ? -1 : std::stoi(r->body.substr(at + name.size()));
}

TEST(Service, LiveSubscribersGetPosesAndAStuckOneDoesNotStallIngest) {
  ServerProcess server("", 0, {"--subscriber-stall-ms", "2000", "--http", "127.0.0.1:0"});
  const std::string http_line = server.NextStdoutLine();
  ASSERT_EQ(http_line.rfind("http on ", 0), 0u) << http_line;
  const std::string http_address = http_line.substr(8);
  auto channel = server.Channel();
  CreateSession(channel.get(), "live");
  // A subscriber that never reads, on a channel with a small flow-control window.
  grpc::ChannelArguments small_window;
  small_window.SetInt(GRPC_ARG_HTTP2_BDP_PROBE, 0);
  auto stuck_channel =
      grpc::CreateCustomChannel(server.address(), grpc::InsecureChannelCredentials(), small_window);
  auto stuck_stub = v1::Poses::NewStub(stuck_channel);
  grpc::ClientContext stuck_context;
  // Far beyond the run (~10 s in release, 80-95 s under ASan, where 90 s here raced the server's
  // cancellation once): the server, not this deadline, must end the stuck stream.
  stuck_context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(240));
  v1::SubscribeRequest request;
  request.set_session("live");
  auto stuck = stuck_stub->Subscribe(&stuck_context, request);

  auto reader_stub = v1::Poses::NewStub(channel);
  grpc::ClientContext reader_context;
  reader_context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(240));
  auto reader = reader_stub->Subscribe(&reader_context, request);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // both subscriptions registered
  std::vector<uint64_t> seen;
  std::thread read_thread([&] {
    v1::Pose pose;
    while (reader->Read(&pose)) {
      seen.push_back(pose.seq());
      if (pose.seq() == 900) break;
    }
  });
  // 900 frames (the run, cycled): far more pose bytes than the stuck stream's 64 KiB window.
  Ingest ingest(channel, "live", 1);
  const auto& frames = RobotRun().frames;
  for (uint64_t seq = 1; seq <= 900; ++seq) {
    core::RangeImage frame = frames[(seq - 1) % frames.size()];
    frame.t_capture_ns = static_cast<int64_t>(seq) * 100'000'000;
    const v1::IngestResponse r = ingest.Send(wire::EncodeFrame(frame, seq));
    ASSERT_TRUE(r.has_ack()) << "ingest stalled or failed at " << seq;
  }
  EXPECT_TRUE(ingest.Close().ok());
  read_thread.join();
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.back(), 900u);
  EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
  reader_context.TryCancel();
  // The server ended the stuck stream once a write made no progress for 2 s; its status waited
  // behind that write, so 2 s later the server reset the stream: the call is gone (ticks of 1 s).
  const auto freed_by = std::chrono::steady_clock::now() + std::chrono::seconds(15);
  int subscribers = PoseSubscribersGauge(http_address);
  while (subscribers != 0 && std::chrono::steady_clock::now() < freed_by) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    subscribers = PoseSubscribersGauge(http_address);
  }
  EXPECT_EQ(subscribers, 0) << "the stuck subscription still holds its call on the server";
  int buffered = 0;
  for (v1::Pose pose; stuck->Read(&pose);) ++buffered;
  const grpc::Status stuck_status = stuck->Finish();
  // CANCELLED is the server's reset: this client never cancels, and its deadline is far off.
  EXPECT_EQ(stuck_status.error_code(), grpc::StatusCode::CANCELLED)
      << "not reset by the server: " << stuck_status.error_message();
  EXPECT_LT(buffered, 900) << "the stuck subscriber's window never filled: the test proves nothing";
  EXPECT_EQ(server.Stop(SIGTERM), 0) << "shutdown with open subscriptions must not hang";
}

// With frame-to-model tracking (the default): the restarted tracker fuses its map again from the
// stored frames (tests/fault/test_kill9_server.sh does the same with 20 kills).
TEST(Service, ResumesAfterKill9WithoutLosingOrDuplicatingAcknowledgedFrames) {
  ServerProcess server;
  auto channel = server.Channel();
  CreateSession(channel.get(), "crash", nullptr, v1::FRAME_RETENTION_ALL, /*model=*/true);
  const auto& frames = RobotRun().frames;
  std::vector<v1::Pose> acked;
  {
    Ingest ingest(channel, "crash", 3);
    for (uint64_t seq = 1; seq <= 40; ++seq)
      acked.push_back(ingest.Send(wire::EncodeFrame(frames[seq - 1], seq)).ack().pose());
    // Frames in flight when the server dies: written, not acknowledged.
    for (uint64_t seq = 41; seq <= 44; ++seq) {
      v1::IngestRequest r;
      *r.mutable_frame() = wire::EncodeFrame(frames[seq - 1], seq);
      ingest.stream->Write(r);
    }
    server.Stop(SIGKILL);
    ingest.context->TryCancel();
  }
  EXPECT_EQ(IntegrityCheck(server.db()), "ok");
  server.Restart();
  channel = server.Channel();
  uint64_t committed = 0;
  Ingest ingest(channel, "crash", 3, &committed);
  EXPECT_GE(committed, 40u) << "an acknowledged frame was lost";
  // Resend everything from 41 on, as an agent does from its spool (some may be duplicates).
  for (uint64_t seq = 41; seq <= 80; ++seq) {
    const v1::IngestResponse r = ingest.Send(wire::EncodeFrame(frames[seq - 1], seq));
    ASSERT_TRUE(r.has_ack()) << r.DebugString();
    acked.push_back(r.ack().pose());
  }
  EXPECT_TRUE(ingest.Close().ok());
  const std::vector<v1::Pose> stored = Trajectory(channel.get(), "crash");
  ASSERT_EQ(stored.size(), 80u);
  for (size_t i = 0; i < stored.size(); ++i) EXPECT_TRUE(SamePose(stored[i], acked[i])) << i;
  // And the poses equal an uninterrupted run: the tracker resumed from the committed state.
  ServerProcess reference;
  CreateSession(reference.Channel().get(), "crash", nullptr, v1::FRAME_RETENTION_ALL, true);
  const std::vector<v1::Pose> uninterrupted = StreamRobotRun(reference.Channel(), "crash", 80);
  for (size_t i = 0; i < stored.size(); ++i)
    EXPECT_TRUE(SamePose(stored[i], uninterrupted[i])) << "pose " << i << " differs after resume";
  EXPECT_EQ(server.Stop(SIGTERM), 0);
  EXPECT_EQ(Count(server.db(), "SELECT COUNT(*) FROM frames"), 80);
  EXPECT_EQ(IntegrityCheck(server.db()), "ok");
}

// With a map snapshot every 10 frames a restart starts from the newest one and fuses only the
// frames since. To prove it, the payloads of the frames before the snapshot are removed (all but
// the reference's, which the resume reads): a full replay could then only rebuild the map from
// two frames, yet the session continues bit-identically to an uninterrupted one. A damaged
// snapshot is passed over for the full replay, exact as well.
TEST(Service, ARestartContinuesFromTheMapSnapshot) {
  ServerProcess reference;
  CreateSession(reference.Channel().get(), "snap", nullptr, v1::FRAME_RETENTION_ALL, true);
  const std::vector<v1::Pose> uninterrupted = StreamRobotRun(reference.Channel(), "snap", 60);
  for (const bool damaged : {false, true}) {
    SCOPED_TRACE(damaged ? "damaged snapshot" : "snapshot");
    ServerProcess server("", 0, {"--map-snapshot-every", "10"});
    CreateSession(server.Channel().get(), "snap", nullptr, v1::FRAME_RETENTION_ALL, true);
    std::vector<v1::Pose> stored = StreamRobotRun(server.Channel(), "snap", 35);
    server.Stop(SIGKILL);
    EXPECT_EQ(Count(server.db(), "SELECT frames FROM map_snapshots"), 30);
    EXPECT_EQ(Count(server.db(), "SELECT COUNT(*) FROM map_snapshots"), 1) << "one per session";
    const std::string edit =
        damaged ? "UPDATE map_snapshots SET data = substr(data, 1, 100)"
                : "UPDATE frames SET range_data = NULL, intensity_data = NULL, encoding = NULL "
                  "WHERE frame_index < 30 AND frame_index != (SELECT reference_frame_index "
                  "FROM sessions WHERE name = 'snap')";
    ASSERT_EQ(ExecSql(server.db(), edit), "");
    server.Restart();
    uint64_t committed = 0;
    Ingest ingest(server.Channel(), "snap", 1, &committed);
    EXPECT_EQ(committed, 35u);
    for (uint64_t seq = 36; seq <= 60; ++seq) {
      const v1::IngestResponse r = ingest.Send(wire::EncodeFrame(RobotRun().frames[seq - 1], seq));
      ASSERT_TRUE(r.has_ack()) << r.DebugString();
      stored.push_back(r.ack().pose());
    }
    EXPECT_TRUE(ingest.Close().ok());
    ASSERT_EQ(stored.size(), uninterrupted.size());
    for (size_t i = 0; i < stored.size(); ++i)
      EXPECT_TRUE(SamePose(stored[i], uninterrupted[i])) << "pose " << i << " differs";
    EXPECT_EQ(server.Stop(SIGTERM), 0);
    // Frame 60's snapshot follows its commit, so only a stopped (drained) store surely has it.
    EXPECT_EQ(Count(server.db(), "SELECT frames FROM map_snapshots"), 60);
    EXPECT_EQ(IntegrityCheck(server.db()), "ok");
  }
}

// Retention none keeps the newest frame and the current keyframe. Without the map that is all a
// restart needs to continue exactly; with it (the default) the map restarts from those two
// frames and the poses continue within a centimetre.
TEST(Service, RetentionNoneKeepsOnlyWhatResumingNeedsAndStillResumes) {
  ServerProcess server;
  CreateSession(server.Channel().get(), "lean", nullptr, v1::FRAME_RETENTION_NONE, false);
  CreateSession(server.Channel().get(), "lean-model", nullptr, v1::FRAME_RETENTION_NONE);
  CreateSession(server.Channel().get(), "keyframes", nullptr, v1::FRAME_RETENTION_KEYFRAMES);
  std::map<std::string, std::vector<v1::Pose>> first;
  for (const char* name : {"lean", "lean-model"})
    first[name] = StreamRobotRun(server.Channel(), name, 50);
  StreamRobotRun(server.Channel(), "keyframes", 50);
  const auto payloads = [&](const char* name) {
    return Count(server.db(), std::string("SELECT COUNT(*) FROM frames f JOIN sessions s ON "
                                          "s.id = f.session_id WHERE s.name = '") +
                                  name + "' AND f.range_data IS NOT NULL");
  };
  // The newest frame and the current keyframe, nothing else.
  for (const char* name : {"lean", "lean-model"}) {
    EXPECT_LE(payloads(name), 2) << name;
    EXPECT_GE(payloads(name), 1) << name;
  }
  const int64_t keyframes = Count(server.db(),
                                  "SELECT COUNT(*) FROM keyframes k JOIN sessions s ON s.id = "
                                  "k.session_id WHERE s.name = 'keyframes'");
  EXPECT_GE(keyframes, 2);
  EXPECT_GE(payloads("keyframes"), keyframes);
  EXPECT_LE(payloads("keyframes"), keyframes + 1);
  // Killed and restarted, the lean sessions' trackers resume from those two frames alone.
  server.Stop(SIGKILL);
  server.Restart();
  ServerProcess reference;
  for (const char* name : {"lean", "lean-model"}) {
    uint64_t committed = 0;
    Ingest ingest(server.Channel(), name, 1, &committed);
    ASSERT_EQ(committed, 50u) << name;
    for (uint64_t seq = 51; seq <= 70; ++seq)
      first[name].push_back(
          ingest.Send(wire::EncodeFrame(RobotRun().frames[seq - 1], seq)).ack().pose());
    EXPECT_TRUE(ingest.Close().ok());
    CreateSession(reference.Channel().get(), name, nullptr, v1::FRAME_RETENTION_ALL,
                  std::string(name) == "lean" ? std::optional<bool>(false) : std::nullopt);
    const std::vector<v1::Pose> uninterrupted = StreamRobotRun(reference.Channel(), name, 70);
    double max_difference_m = 0;
    for (size_t i = 0; i < uninterrupted.size(); ++i) {
      const v1::Pose& a = first[name][i];
      const v1::Pose& b = uninterrupted[i];
      if (std::string(name) == "lean") {
        EXPECT_TRUE(SamePose(a, b)) << "pose " << i;
      }
      max_difference_m =
          std::max(max_difference_m,
                   Eigen::Vector3d(a.tx() - b.tx(), a.ty() - b.ty(), a.tz() - b.tz()).norm());
    }
    std::printf("retention none, %s: resumed at most %.2f mm from the uninterrupted run\n", name,
                1000 * max_difference_m);
    EXPECT_LT(max_difference_m, 0.01) << name;
  }
}

// A database an older server wrote (poses without their exact matrices) lets a restart only
// rebuild the map from two frames, and the session notes where. The next restart replays from
// that point the same way: the session goes on bit-identically to one restarted only the first
// time (before, the second restart fused frames the live map never held).
TEST(Service, ARestartAfterAnApproximateOneIsExactAgain) {
  const auto forget_exact_poses = [](const std::string& db_path) {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(db_path.c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db, "UPDATE poses SET world_sensor = NULL", nullptr, nullptr, nullptr),
              SQLITE_OK);
    sqlite3_close(db);
  };
  const auto resume = [](ServerProcess& server, uint64_t from, uint64_t to,
                         std::vector<v1::Pose>* poses) {
    uint64_t committed = 0;
    Ingest ingest(server.Channel(), "s", 1, &committed);
    ASSERT_EQ(committed, from - 1);
    for (uint64_t seq = from; seq <= to; ++seq) {
      const v1::IngestResponse r = ingest.Send(wire::EncodeFrame(RobotRun().frames[seq - 1], seq));
      ASSERT_TRUE(r.has_ack()) << "frame " << seq << ": " << r.DebugString();
      poses->push_back(r.ack().pose());
    }
    EXPECT_TRUE(ingest.Close().ok());
  };
  ServerProcess twice, once;
  std::vector<v1::Pose> twice_poses, once_poses;
  for (auto [server, poses] : {std::pair{&twice, &twice_poses}, std::pair{&once, &once_poses}}) {
    CreateSession(server->Channel().get(), "s");
    StreamRobotRun(server->Channel(), "s", 30);
    server->Stop(SIGKILL);
    forget_exact_poses(server->db());
    server->Restart();
    resume(*server, 31, 45, poses);
  }
  twice.Stop(SIGKILL);
  twice.Restart();
  resume(twice, 46, 60, &twice_poses);
  resume(once, 46, 60, &once_poses);
  ASSERT_EQ(twice_poses.size(), once_poses.size());
  for (size_t i = 0; i < twice_poses.size(); ++i)
    EXPECT_TRUE(SamePose(twice_poses[i], once_poses[i])) << "pose " << twice_poses[i].seq();
}

// A tracker state the server cannot read (damaged, or from an unknown server) is reported, and
// the session continues at its last committed pose; nothing stored is lost.
TEST(Service, AnUnreadableTrackerStateRestartsAtTheLastPoseAndKeepsWhatIsStored) {
  ServerProcess server;
  CreateSession(server.Channel().get(), "damaged-state");
  const std::vector<v1::Pose> first = StreamRobotRun(server.Channel(), "damaged-state", 40);
  server.Stop(SIGKILL);
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(server.db().c_str(), &db), SQLITE_OK);
    ASSERT_EQ(
        sqlite3_exec(db, "UPDATE sessions SET tracker_state = x'0102'", nullptr, nullptr, nullptr),
        SQLITE_OK);
    sqlite3_close(db);
  }
  server.Restart();
  Ingest ingest(server.Channel(), "damaged-state", 1);
  const v1::IngestResponse r = ingest.Send(wire::EncodeFrame(RobotRun().frames[40], 41));
  ASSERT_TRUE(r.has_ack()) << r.DebugString();
  EXPECT_EQ(r.ack().committed_through(), 41u);
  EXPECT_TRUE(ingest.Close().ok());
  const Eigen::Vector3d last(first.back().tx(), first.back().ty(), first.back().tz());
  const Eigen::Vector3d next(r.ack().pose().tx(), r.ack().pose().ty(), r.ack().pose().tz());
  EXPECT_LT((next - last).norm(), 1e-9) << "the trajectory jumped after the restart";
  EXPECT_GT(last.norm(), 0.05) << "the run moved too little to tell the origin from the last pose";
  EXPECT_EQ(Count(server.db(), "SELECT COUNT(*) FROM poses"), 41);
}

TEST(Service, AResumeWithoutReadableFramesRestartsAtTheLastPoseNotTheOrigin) {
  ServerProcess server;
  CreateSession(server.Channel().get(), "damaged");
  const std::vector<v1::Pose> first = StreamRobotRun(server.Channel(), "damaged", 40);
  server.Stop(SIGKILL);
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(server.db().c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db, "UPDATE frames SET range_data = x'00'", nullptr, nullptr, nullptr),
              SQLITE_OK);
    sqlite3_close(db);
  }
  server.Restart();
  Ingest ingest(server.Channel(), "damaged", 1);
  const v1::IngestResponse r = ingest.Send(wire::EncodeFrame(RobotRun().frames[40], 41));
  ASSERT_TRUE(r.has_ack()) << r.DebugString();
  EXPECT_TRUE(ingest.Close().ok());
  const Eigen::Vector3d last(first.back().tx(), first.back().ty(), first.back().tz());
  const Eigen::Vector3d next(r.ack().pose().tx(), r.ack().pose().ty(), r.ack().pose().tz());
  EXPECT_LT((next - last).norm(), 1e-9) << "the trajectory jumped after the restart";
  EXPECT_GT(last.norm(), 0.05) << "the run moved too little to tell the origin from the last pose";
}

// Issue 32, finding 2: a server before the seq checks stored a seq above INT64_MAX as a negative
// number, and the next start refused to run at all ("integer overflow"). Such a database now
// starts. Gaps it can repair (reversed, overflowed, overlapping, covering stored frames) are
// repaired with a log line, and that session is served again. A session whose frames themselves
// have keys out of range is quarantined: not served, its name refused with the reason, nothing
// of it changed. The others are served and take frames.
TEST(Service, DamagedSessionsAreRepairedOrQuarantinedAndTheOthersAreServed) {
  ServerProcess server;
  for (const char* name : {"g2", "bad-frame", "healthy"}) {
    CreateSession(server.Channel().get(), name);
    StreamRobotRun(server.Channel(), name, 3);
  }
  server.Stop(SIGTERM);
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(server.db().c_str(), &db), SQLITE_OK);
    // What the old server wrote for seq 2^63 + 4 and its own gap 4..2^63 + 3 (the end read back
    // negative), an agent's Gap{2, 2^63 - 1} over stored frames, and a gap ending before it
    // starts; the negative end overflowed SUM() at start-up.
    const char* damage =
        "INSERT INTO gaps (session_id, epoch, from_seq, to_seq, declared_by, recorded_unix_ns) "
        "SELECT id, 1, 4, -9223372036854775805, 'server', 0 FROM sessions WHERE name = 'g2';"
        "INSERT INTO gaps (session_id, epoch, from_seq, to_seq, declared_by, recorded_unix_ns) "
        "SELECT id, 1, 2, 9223372036854775807, 'agent', 0 FROM sessions WHERE name = 'g2';"
        "INSERT INTO gaps (session_id, epoch, from_seq, to_seq, declared_by, recorded_unix_ns) "
        "SELECT id, 2, 9, 5, 'agent', 0 FROM sessions WHERE name = 'g2';"
        "UPDATE frames SET seq = -9223372036854775804 WHERE seq = 3 AND session_id = "
        "(SELECT id FROM sessions WHERE name = 'bad-frame');";
    char* message = nullptr;
    ASSERT_EQ(sqlite3_exec(db, damage, nullptr, nullptr, &message), SQLITE_OK)
        << (message ? message : "");
    sqlite3_close(db);
  }
  const int frames_before = Count(server.db(), "SELECT COUNT(*) FROM frames");
  const std::string log = server.db() + ".err";
  server.set_stderr_file(log);
  server.Restart();
  ASSERT_TRUE(server.running());
  std::string text;
  {
    std::ifstream in(log);
    text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  // The healthy session is served and takes its next frame.
  {
    Ingest ingest(server.Channel(), "healthy", 1);
    const v1::IngestResponse r = ingest.Send(wire::EncodeFrame(RobotRun().frames[3], 4));
    ASSERT_TRUE(r.has_ack()) << r.DebugString();
    EXPECT_EQ(r.ack().committed_through(), 4u);
    EXPECT_TRUE(ingest.Close().ok());
  }
  // g2: one gap 4..2^53-1 (the stored frames 1..3 cut the agent's gap, the overflowed end is the
  // largest seq), the reversed one gone; served, and a new boot epoch takes frames.
  EXPECT_NE(text.find("session 'g2' (tenant 'default') repaired at start: "), std::string::npos)
      << text;
  EXPECT_NE(text.find("epoch 1 gaps 2..9223372036854775807, 4..-9223372036854775805 became "
                      "4..9007199254740991"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("epoch 2 gaps 9..5 became none"), std::string::npos) << text;
  EXPECT_EQ(Count(server.db(),
                  "SELECT COUNT(*) FROM gaps WHERE session_id = (SELECT id FROM sessions WHERE "
                  "name = 'g2') AND epoch = 1 AND from_seq = 4 AND to_seq = 9007199254740991"),
            1);
  EXPECT_EQ(Count(server.db(), "SELECT COUNT(*) FROM gaps"), 1);
  auto stub = v1::Sessions::NewStub(server.Channel());
  v1::GetSessionRequest get;
  get.set_name("g2");
  v1::Session session;
  EXPECT_TRUE(stub->Get(Context().get(), get, &session).ok());
  {
    Ingest ingest(server.Channel(), "g2", 2);
    const v1::IngestResponse r = ingest.Send(wire::EncodeFrame(RobotRun().frames[3], 1));
    ASSERT_TRUE(r.has_ack()) << r.DebugString();
    EXPECT_EQ(r.ack().committed_through(), 1u);
    EXPECT_TRUE(ingest.Close().ok());
  }
  // bad-frame: quarantined, and its name says why.
  EXPECT_NE(text.find("session 'bad-frame' (tenant 'default') quarantined, not served: frame "
                      "epoch 1 seq -9223372036854775804 is outside"),
            std::string::npos)
      << text;
  get.set_name("bad-frame");
  EXPECT_EQ(stub->Get(Context().get(), get, &session).error_code(), grpc::StatusCode::NOT_FOUND);
  grpc::Status status;
  CreateSession(server.Channel().get(), "bad-frame", &status);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(status.error_message().find("quarantined"), std::string::npos)
      << status.error_message();
  EXPECT_EQ(Count(server.db(), "SELECT COUNT(*) FROM frames"), frames_before + 2);
}

// Runs `command` (stderr included) under a 10 s timeout; returns its exit status and output.
std::pair<int, std::string> RunBriefly(const std::string& command) {
  FILE* pipe = popen(("timeout 10 " + command + " 2>&1").c_str(), "r");
  std::string output;
  char buffer[512];
  while (pipe && std::fgets(buffer, sizeof buffer, pipe)) output += buffer;
  const int status = pipe ? pclose(pipe) : -1;
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, output};
}

// Issue 32, finding 6: a second server on the same database (or port) ran beside the first,
// with two in-memory views of every session. It now fails at once with a clear message.
TEST(Service, OneServerPerDatabaseAndPerPort) {
  ServerProcess server;
  const std::string binary = SIGHTLINE_SERVER_BINARY;
  const auto [db_status, db_output] = RunBriefly(
      binary + " --listen 127.0.0.1:0 --insecure-plaintext --no-auth --db " + server.db());
  EXPECT_EQ(db_status, 1) << db_output;  // 124: it ran until the timeout
  EXPECT_NE(db_output.find("is in use by another sightline-server (PID " +
                           std::to_string(server.pid()) + ","),
            std::string::npos)
      << db_output;
  const std::string other_db = server.db() + "-other";
  const auto [port_status, port_output] =
      RunBriefly(binary + " --insecure-plaintext --no-auth --db " + other_db +
                 " --listen 127.0.0.1:" + std::to_string(server.port()));
  EXPECT_EQ(port_status, 1) << port_output;
  EXPECT_NE(port_output.find("cannot listen"), std::string::npos) << port_output;
  // The first server is untouched, and a kill -9 leaves no stale lock.
  EXPECT_TRUE(server.running());
  server.Stop(SIGKILL);
  server.Restart();
  CreateSession(server.Channel().get(), "after-restart");
}

// Issue 32, finding 7: closed sessions counted against no limit. A tenant's stored sessions, open
// and closed, now count against its storage quota (the server's default, or the tenant's own row
// from `sightline-server quota set`), and Sessions.Delete frees it.
TEST(Service, ClosedSessionsCountAgainstTheTenantsQuotaUntilDeleted) {
  ServerProcess server("", 0, {"--tenant-max-sessions", "2"});
  auto stub = v1::Sessions::NewStub(server.Channel());
  CreateSession(server.Channel().get(), "q1");
  StreamRobotRun(server.Channel(), "q1", 3);
  CreateSession(server.Channel().get(), "q2");
  v1::CloseSessionRequest close;
  close.set_name("q1");
  v1::Session closed;
  ASSERT_TRUE(stub->Close(Context().get(), close, &closed).ok());
  grpc::Status status;
  CreateSession(server.Channel().get(), "q3", &status);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(status.error_message().find("tenant 'default' stores 2 sessions"), std::string::npos)
      << status.error_message();

  v1::DeleteSessionRequest del;
  del.set_name("q2");
  v1::DeleteSessionResponse deleted;
  EXPECT_EQ(stub->Delete(Context().get(), del, &deleted).error_code(),
            grpc::StatusCode::FAILED_PRECONDITION);  // open
  del.set_name("no-such");
  EXPECT_EQ(stub->Delete(Context().get(), del, &deleted).error_code(), grpc::StatusCode::NOT_FOUND);
  const int64_t q1 = Count(server.db(), "SELECT id FROM sessions WHERE name = 'q1'");
  ASSERT_GT(
      Count(server.db(), "SELECT COUNT(*) FROM frames WHERE session_id = " + std::to_string(q1)),
      0);
  del.set_name("q1");
  ASSERT_TRUE(stub->Delete(Context().get(), del, &deleted).ok());
  EXPECT_GT(deleted.bytes_freed(), 3u * 1000u);  // three frames' payloads at least
  for (const char* table : {"frames", "poses", "keyframes", "meshes", "gaps", "map_snapshots"})
    EXPECT_EQ(Count(server.db(), std::string("SELECT COUNT(*) FROM ") + table +
                                     " WHERE session_id = " + std::to_string(q1)),
              0)
        << table;
  EXPECT_EQ(Count(server.db(),
                  "SELECT COUNT(*) FROM mesh_bounds WHERE id NOT IN (SELECT id FROM "
                  "meshes)"),
            0);
  v1::GetSessionRequest get;
  get.set_name("q1");
  v1::Session session;
  EXPECT_EQ(stub->Get(Context().get(), get, &session).error_code(), grpc::StatusCode::NOT_FOUND);
  CreateSession(server.Channel().get(), "q3");  // room again
  StreamRobotRun(server.Channel(), "q3", 2);

  // The tenant's own quota, set while the server runs, applies at its next Create.
  const std::string binary = SIGHTLINE_SERVER_BINARY;
  const auto [set_status, set_output] =
      RunBriefly(binary + " quota set --db " + server.db() + " --tenant default --max-sessions 5");
  EXPECT_EQ(set_status, 0) << set_output;
  EXPECT_NE(set_output.find("tenant 'default': at most 5 sessions, no limit"), std::string::npos)
      << set_output;
  CreateSession(server.Channel().get(), "q4");
  // A byte quota below what the tenant stores (1 byte: the unit the tool takes is GB).
  ASSERT_EQ(ExecSql(server.db(), "UPDATE tenant_quotas SET max_stored_bytes = 1"), "");
  CreateSession(server.Channel().get(), "q5", &status);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(status.error_message().find("MB, its quota is 0.0 MB"), std::string::npos)
      << status.error_message();
  const auto [show_status, show_output] = RunBriefly(binary + " quota show --db " + server.db());
  EXPECT_EQ(show_status, 0) << show_output;
  EXPECT_NE(show_output.find("default"), std::string::npos) << show_output;
  const auto [bad_status, bad_output] =
      RunBriefly(binary + " quota set --db " + server.db() + " --tenant default --max-sessions -1");
  EXPECT_EQ(bad_status, 2) << bad_output;
  EXPECT_NE(bad_output.find("--max-sessions: expected 0..10000000, got '-1'"), std::string::npos)
      << bad_output;
}

// Maps.GetMesh of `kind` merged into one mesh (chunk-local indices made global).
core::TriangleMesh FetchMesh(grpc::Channel* channel, const std::string& name, v1::MeshKind kind,
                             grpc::Status* status) {
  auto stub = v1::Maps::NewStub(std::shared_ptr<grpc::Channel>(channel, [](auto*) {}));
  v1::MeshRequest request;
  request.set_session(name);
  request.set_kind(kind);
  auto context = Context(20000);
  auto reader = stub->GetMesh(context.get(), request);
  core::TriangleMesh mesh;
  v1::MeshChunk chunk;
  while (reader->Read(&chunk)) {
    const int base = static_cast<int>(mesh.vertices.size());
    for (int i = 0; i + 2 < chunk.positions_size(); i += 3)
      mesh.vertices.emplace_back(chunk.positions(i), chunk.positions(i + 1),
                                 chunk.positions(i + 2));
    for (int i = 0; i + 2 < chunk.triangles_size(); i += 3)
      mesh.triangles.emplace_back(base + static_cast<int>(chunk.triangles(i)),
                                  base + static_cast<int>(chunk.triangles(i + 1)),
                                  base + static_cast<int>(chunk.triangles(i + 2)));
  }
  *status = reader->Finish();
  return mesh;
}

size_t DistinctVertices(const core::TriangleMesh& mesh) {
  std::set<std::tuple<float, float, float>> seen;
  for (const Eigen::Vector3f& v : mesh.vertices) seen.insert({v.x(), v.y(), v.z()});
  return seen.size();
}

// Issue 28: the map a session serves by default is the fused surface of its TSDF map, stored
// per block as the map grows (not per frame on the ingest path's acks), the same after a
// restart; the keyframe meshes stay available as a second kind.
TEST(Service, SessionsServeTheirFusedSurfaceByDefaultAndTheSameAfterARestart) {
  ServerProcess server;
  // The worker refreshes the surface once its queue has been empty a while after the last ack:
  // wait until the stats say it covers every frame.
  const auto settled = [&](const std::string& name) {
    auto stub = v1::Maps::NewStub(server.Channel());
    for (int attempt = 0; attempt < 100; ++attempt) {
      v1::StatsRequest request;
      request.set_session(name);
      v1::SessionStats stats;
      EXPECT_TRUE(stub->GetStats(Context().get(), request, &stats).ok());
      if (stats.surface_frames() > 0 && stats.surface_frames() == stats.frames_received()) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    grpc::Status status;
    core::TriangleMesh mesh =
        FetchMesh(server.Channel().get(), name, v1::MESH_KIND_UNSPECIFIED, &status);
    EXPECT_TRUE(status.ok()) << status.error_message();
    return mesh;
  };
  CreateSession(server.Channel().get(), "fused");
  StreamRobotRun(server.Channel(), "fused", 57);
  const core::TriangleMesh fused = settled("fused");
  ASSERT_GT(fused.triangles.size(), 1000u);
  EXPECT_EQ(DistinctVertices(fused), fused.vertices.size()) << "welded: no vertex twice";
  grpc::Status status;
  const core::TriangleMesh keyframes =
      FetchMesh(server.Channel().get(), "fused", v1::MESH_KIND_KEYFRAMES, &status);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_GT(keyframes.triangles.size(), 1000u);
  EXPECT_EQ(Count(server.db(),
                  "SELECT COUNT(*) FROM surface_chunks WHERE id NOT IN (SELECT id "
                  "FROM surface_bounds)"),
            0);

  // The same frames into another session, with a restart half way: the same surface.
  CreateSession(server.Channel().get(), "resumed");
  StreamRobotRun(server.Channel(), "resumed", 27);
  settled("resumed");
  server.Stop(SIGTERM);
  server.Restart();
  {
    Ingest ingest(server.Channel(), "resumed", 1);
    for (int i = 27; i < 57; ++i) {
      const v1::IngestResponse r = ingest.Send(wire::EncodeFrame(RobotRun().frames[i], i + 1));
      ASSERT_TRUE(r.has_ack()) << "frame " << i + 1 << ": " << r.DebugString();
    }
    EXPECT_TRUE(ingest.Close().ok());
  }
  const core::TriangleMesh resumed = settled("resumed");
  ASSERT_EQ(resumed.vertices.size(), fused.vertices.size());
  ASSERT_EQ(resumed.triangles.size(), fused.triangles.size());
  EXPECT_TRUE(resumed.vertices == fused.vertices);
  EXPECT_TRUE(resumed.triangles == fused.triangles);
  // And the uninterrupted session's, served after the restart, is unchanged.
  const core::TriangleMesh again = settled("fused");
  EXPECT_TRUE(again.vertices == fused.vertices);

  // A session without a map serves its keyframe meshes by default.
  CreateSession(server.Channel().get(), "no-map", nullptr, v1::FRAME_RETENTION_ALL, false);
  StreamRobotRun(server.Channel(), "no-map", 10);
  const core::TriangleMesh plain =
      FetchMesh(server.Channel().get(), "no-map", v1::MESH_KIND_UNSPECIFIED, &status);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_GT(plain.triangles.size(), 100u);
  EXPECT_EQ(Count(server.db(),
                  "SELECT COUNT(*) FROM surface_chunks WHERE session_id = (SELECT id "
                  "FROM sessions WHERE name = 'no-map')"),
            0);
}

}  // namespace
}  // namespace sightline::testing
