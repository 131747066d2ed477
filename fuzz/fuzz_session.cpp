// A session as the server runs it (server::Session: its worker, the tracker, the SQLite store)
// with fuzzed session parameters and frames. Layout (fuzz::Fields):
//   field 0: a CreateSessionRequest. What CheckCreateSession refuses ends the input, as
//            Sessions.Create would refuse it.
//   then one field per ingest item: [kind][seq step][time step][base][scale][holes][pattern...]
//     kind % 4: 0, 1 a frame; 2 a gap over the next `seq step` seqs; 3 the previous frame again.
//     A frame is drawn at the session's image size: a slanted surface `base` away, the pattern
//     tiled over it as relief of height `scale`, holes where the pattern is below `holes`. It
//     goes through EncodeFrame, CheckFrame and FrameItem (the decoder) as ingest does.
// Checked: nothing crashes; each item is answered (an ack, a rejection, or the stream ended with
// a status); acks never go backwards; every pose is finite.
// Images above 64 x 64 pixels and items past the 8th are left out, so that one input stays
// within run.sh's 10 s timeout under ASan: a lost frame's relocalization runs many alignments.
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <future>
#include <memory>
#include <mutex>

#include "fuzz/fuzz_support.hpp"
#include "proto/wire/convert.hpp"
#include "proto/wire/frame_codec.hpp"
#include "server/request_checks.hpp"
#include "server/session.hpp"

using namespace sightline;

namespace {

constexpr int kMaxPixels = 64 * 64;
constexpr size_t kMaxItems = 8;
constexpr int kInputsPerStore = 200;  // then a fresh database, so /dev/shm does not fill up

// The stream end, as a test sees it: every answer, and whether the stream ended.
class Link : public server::IngestLink {
 public:
  void Send(const v1::IngestResponse& response) override {
    std::lock_guard lock(mutex_);
    responses_.push_back(response);
    changed_.notify_all();
  }
  void Fail(int code, const std::string& message) override {
    std::lock_guard lock(mutex_);
    FUZZ_CHECK(code != 0 && !message.empty());
    failed_ = true;
    changed_.notify_all();
  }
  bool failed() const override {
    std::lock_guard lock(mutex_);
    return failed_;
  }
  // Waits until there are `count` answers or the stream ended; false when it did end.
  bool WaitFor(size_t count) {
    std::unique_lock lock(mutex_);
    const bool answered = changed_.wait_for(lock, std::chrono::seconds(60),
                                            [&] { return failed_ || responses_.size() >= count; });
    FUZZ_CHECK(answered);  // a worker that never answers would hang an agent forever
    return !failed_;
  }
  std::vector<v1::IngestResponse> responses() const {
    std::lock_guard lock(mutex_);
    return responses_;
  }

 private:
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<v1::IngestResponse> responses_;
  bool failed_ = false;
};

struct Server {
  fuzz::ScratchDir dir{"session"};
  server::PoseHub hub;
  std::unique_ptr<server::Store> store;
  int inputs = 0;
  int64_t sessions = 0;

  server::Store* Fresh() {
    if (store && inputs++ < kInputsPerStore) return store.get();
    store.reset();
    dir.Clear();
    inputs = 0;
    server::StoreConfig config;
    config.db.synchronous_full = false;  // tmpfs; durability is the fault tests' subject
    std::string error;
    store = server::Store::Open(dir.File("server.db"), config, &error);
    FUZZ_CHECK(store && error.empty());
    return store.get();
  }
};

core::RangeImage Draw(const core::CameraModel& camera, std::string_view field, int64_t t_ns) {
  const auto byte = [&](size_t i) { return static_cast<uint8_t>(field[i]); };
  const double base = 0.3 + byte(3) / 40.0, scale = byte(4) / 100.0;
  const int holes = byte(5) / 4;
  const std::string_view pattern = field.size() > 6 ? field.substr(6) : std::string_view("\x80");
  core::RangeImage image(camera.width, camera.height, true);
  image.t_capture_ns = t_ns;
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u) {
      const uint8_t p =
          static_cast<uint8_t>(pattern[static_cast<size_t>(u + 7 * v) % pattern.size()]);
      const int i = image.Index(u, v);
      image.intensity[static_cast<size_t>(i)] = 40.0f * p;
      if (p < holes) continue;
      const double slant =
          0.4 * u / std::max(1, camera.width) + 0.2 * v / std::max(1, camera.height);
      image.range_m[static_cast<size_t>(i)] = static_cast<float>(base + slant + scale * p / 255.0);
    }
  return image;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static Server server;
  fuzz::Fields fields(data, size);
  v1::CreateSessionRequest request;
  const std::string_view create = fields.Next();
  if (!request.ParseFromArray(create.data(), static_cast<int>(create.size()))) return 0;
  core::PipelineConfig config;
  if (!server::CheckCreateSession(request, &config).ok()) return 0;
  core::CameraModel camera;
  FUZZ_CHECK(wire::FromProto(request.sensor().camera(), &camera).empty());
  if (static_cast<int64_t>(camera.width) * camera.height > kMaxPixels) return 0;

  server::Store* store = server.Fresh();
  server::SessionRow row;  // as SessionRegistry::Create makes it
  row.uuid = "fuzz-" + std::to_string(++server.sessions);
  row.tenant = "fuzz";
  row.name = "s" + std::to_string(server.sessions);
  row.retention = request.retention() == v1::FRAME_RETENTION_UNSPECIFIED ? v1::FRAME_RETENTION_ALL
                                                                         : request.retention();
  row.sensor = request.sensor();
  row.tracker = wire::Resolved(request.tracker());
  FUZZ_CHECK(store->CreateSession(&row).empty());
  auto session = std::make_unique<server::Session>(row, server::SessionCounts{}, store, &server.hub,
                                                   server::SessionLimits{});
  auto link = std::make_shared<Link>();
  size_t expected = 0;
  uint64_t seq = 0;
  int64_t t_ns = 1'000'000'000;
  std::optional<v1::Frame> last;
  for (std::string_view field = fields.Next(); field.size() >= 6 && expected < kMaxItems;
       field = fields.Next()) {
    const int kind = static_cast<uint8_t>(field[0]) % 4;
    const uint64_t step = static_cast<uint8_t>(field[1]) % 4;
    t_ns += static_cast<int64_t>(static_cast<uint8_t>(field[2])) * 1'000'000;
    server::IngestItem item;
    if (kind == 2) {
      v1::Gap gap;
      gap.set_from_seq(seq + 1);
      gap.set_to_seq(seq + step);
      if (!server::CheckGap(gap).ok()) break;  // the stream would end here
      item.kind = server::IngestItem::Kind::kGap;
      item.gap_from = gap.from_seq();
      item.gap_to = gap.to_seq();
      seq = gap.to_seq();
    } else {
      if (kind != 3 || !last) {
        seq += step;
        last = wire::EncodeFrame(Draw(camera, field, t_ns), seq, field[0] & 0x10);
      }
      if (!server::CheckFrame(*last).ok()) break;
      item = server::FrameItem(*last, 1, camera);
    }
    item.epoch = 1;
    item.link = link;
    FUZZ_CHECK(session->Enqueue(std::move(item)));  // one item in flight: never a full queue
    if (!link->WaitFor(++expected)) break;
  }
  session->Stop();
  std::promise<void> drained;  // commit callbacks use the session: let them finish first
  store->AfterCommitted([&drained](const std::string&) { drained.set_value(); });
  drained.get_future().wait();
  session.reset();

  uint64_t committed = 0;
  for (const v1::IngestResponse& r : link->responses()) {
    if (!r.has_ack()) continue;
    FUZZ_CHECK(r.ack().committed_through() >= committed);
    committed = r.ack().committed_through();
    if (r.ack().has_pose()) {
      const v1::Pose& p = r.ack().pose();
      FUZZ_CHECK(std::isfinite(p.tx()) && std::isfinite(p.ty()) && std::isfinite(p.tz()));
      FUZZ_CHECK(std::isfinite(p.qw()) && std::isfinite(p.qx()) && std::isfinite(p.qy()) &&
                 std::isfinite(p.qz()));
    }
  }
  return 0;
}
