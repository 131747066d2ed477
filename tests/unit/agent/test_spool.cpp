// The agent's spool on real files in a temporary directory: append/reopen/ack/delete, crash
// damage (torn tail, corrupt CRC, a damaged middle segment), the size cap's gap, epoch and seq
// continuity, and the guards (lock, session).
#include <gtest/gtest.h>
#include <stdlib.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "robot_agent/spool.hpp"

namespace sightline::agent {
namespace {

namespace fs = std::filesystem;

class SpoolTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char dir_template[] = "/tmp/sightline_spool_XXXXXX";
    ASSERT_NE(mkdtemp(dir_template), nullptr);
    root_ = dir_template;
  }
  void TearDown() override { fs::remove_all(root_); }

  SpoolConfig Config(const std::string& name = "spool") {
    SpoolConfig config;
    config.dir = (root_ / name).string();
    config.session = "robot-1";
    config.source = "sim";
    config.log = [this](const std::string& line) { log_.push_back(line); };
    return config;
  }
  std::unique_ptr<Spool> OpenOk(const SpoolConfig& config) {
    SpoolOpenResult opened = Spool::Open(config);
    EXPECT_TRUE(opened.ok()) << opened.error;
    return std::move(opened.spool);
  }
  std::vector<fs::path> Segments(const std::string& dir) const {
    std::vector<fs::path> paths;
    for (const auto& entry : fs::directory_iterator(dir))
      if (entry.path().filename().string().rfind("seg-", 0) == 0) paths.push_back(entry.path());
    std::sort(paths.begin(), paths.end());
    return paths;
  }
  bool LogMentions(const std::string& text) const {
    for (const std::string& line : log_)
      if (line.find(text) != std::string::npos) return true;
    return false;
  }

  fs::path root_;
  std::vector<std::string> log_;
};

// A frame whose payload is `bytes` incompressible bytes derived from `tag`.
v1::Frame TestFrame(int tag, size_t bytes = 1000) {
  std::mt19937 rng(static_cast<unsigned>(tag));
  std::string range(bytes, '\0');
  for (char& c : range) c = static_cast<char>(rng());
  v1::Frame frame;
  frame.set_capture_time_ns(1000 + tag);  // same encoded size for tags 0..99
  frame.set_width(8);
  frame.set_height(8);
  frame.set_range(range);
  return frame;
}

// Drains the spool from after `seq`: the items the uplink would send, in order.
std::vector<SpoolItem> Drain(Spool& spool, uint64_t seq = 0) {
  std::vector<SpoolItem> items;
  while (std::optional<SpoolItem> item = spool.NextAfter(seq)) {
    seq = item->last_seq;
    items.push_back(std::move(*item));
  }
  return items;
}

void FlipByte(const fs::path& path, uint64_t offset) {
  std::fstream file(path, std::ios::in | std::ios::out | std::ios::binary);
  file.seekg(static_cast<std::streamoff>(offset));
  char c = 0;
  file.read(&c, 1);
  c = static_cast<char>(c ^ 0x5a);
  file.seekp(static_cast<std::streamoff>(offset));
  file.write(&c, 1);
}

// The files as a killed agent leaves them: everything written, but no Close().
void CopyAsCrashed(const fs::path& from, const fs::path& to) {
  fs::copy(from, to, fs::copy_options::recursive);
}

TEST_F(SpoolTest, AppendSyncReopenResendsEverythingUnacked) {
  const SpoolConfig config = Config();
  uint64_t epoch = 0;
  {
    std::unique_ptr<Spool> spool = OpenOk(config);
    epoch = spool->epoch();
    EXPECT_GT(epoch, 0u);
    for (int i = 0; i < 5; ++i) EXPECT_EQ(spool->Append(TestFrame(i)).seq, uint64_t(i + 1));
    EXPECT_FALSE(spool->NextAfter(0)) << "nothing is offered before it is fsync'ed";
    ASSERT_EQ(spool->Sync(), "");
    EXPECT_EQ(Drain(*spool).size(), 5u);
  }
  std::unique_ptr<Spool> spool = OpenOk(config);
  EXPECT_EQ(spool->epoch(), epoch);
  EXPECT_EQ(spool->FirstUnackedSeq(), 1u);
  EXPECT_EQ(spool->FramesAppended(), 5u);
  const std::vector<SpoolItem> items = Drain(*spool);
  ASSERT_EQ(items.size(), 5u);
  for (int i = 0; i < 5; ++i) {
    EXPECT_FALSE(items[i].is_gap);
    EXPECT_EQ(items[i].frame.seq(), uint64_t(i + 1));
    v1::Frame expected = TestFrame(i);
    expected.set_seq(i + 1);
    EXPECT_EQ(items[i].frame.SerializeAsString(), expected.SerializeAsString());
  }
  EXPECT_EQ(spool->Append(TestFrame(9)).seq, 6u) << "numbering continues across reopen";
  EXPECT_TRUE(log_.empty()) << log_.front();
}

TEST_F(SpoolTest, AckDeletesFullyAckedSegmentsOnly) {
  SpoolConfig config = Config();
  config.segment_max_bytes = 4096;  // about three 1 KB frames per segment
  std::unique_ptr<Spool> spool = OpenOk(config);
  for (int i = 0; i < 12; ++i) spool->Append(TestFrame(i));
  ASSERT_EQ(spool->Sync(), "");
  const size_t segments_before = Segments(config.dir).size();
  ASSERT_GE(segments_before, 4u);
  EXPECT_EQ(spool->Stats().frames, 12u);

  spool->Ack(7);
  EXPECT_EQ(spool->FirstUnackedSeq(), 8u);
  EXPECT_EQ(spool->Stats().frames, 5u);
  const std::vector<fs::path> segments = Segments(config.dir);
  EXPECT_LT(segments.size(), segments_before);
  // Seqs 1..7 are gone from the disk except those sharing a segment with seq 8.
  EXPECT_LE(fs::path(segments.front()).filename().string(), "seg-00000000000000000008.log");
  EXPECT_GE(fs::path(segments.front()).filename().string(), "seg-00000000000000000005.log");
  const std::vector<SpoolItem> items = Drain(*spool);
  ASSERT_EQ(items.size(), 5u);
  EXPECT_EQ(items.front().first_seq, 8u);

  spool->Ack(12);
  EXPECT_TRUE(spool->AllAcked());
  EXPECT_EQ(Segments(config.dir).size(), 1u) << "everything acked: only the active segment";
  EXPECT_EQ(spool->Stats().frames, 0u);
  spool.reset();
  EXPECT_TRUE(Segments(config.dir).empty()) << "closed fully acked: no segment left";
  spool = OpenOk(config);
  EXPECT_EQ(spool->FirstUnackedSeq(), 13u);
  EXPECT_EQ(spool->Append(TestFrame(99)).seq, 13u);
}

TEST_F(SpoolTest, PartlyAckedSegmentIsNotResentAfterReopen) {
  const SpoolConfig config = Config();
  {
    std::unique_ptr<Spool> spool = OpenOk(config);
    for (int i = 0; i < 6; ++i) spool->Append(TestFrame(i));
    spool->Sync();
    spool->Ack(4);
  }
  std::unique_ptr<Spool> spool = OpenOk(config);
  const std::vector<SpoolItem> items = Drain(*spool);
  ASSERT_EQ(items.size(), 2u);
  EXPECT_EQ(items[0].first_seq, 5u);
  EXPECT_EQ(items[1].first_seq, 6u);
}

TEST_F(SpoolTest, TornTailAfterCrashIsTruncatedAndItsSeqReused) {
  const SpoolConfig config = Config();
  const SpoolConfig crashed = Config("crashed");
  uint64_t epoch = 0;
  {
    std::unique_ptr<Spool> spool = OpenOk(config);
    epoch = spool->epoch();
    for (int i = 0; i < 3; ++i) spool->Append(TestFrame(i));
    spool->Sync();
    CopyAsCrashed(config.dir, crashed.dir);
  }
  const std::vector<fs::path> segments = Segments(crashed.dir);
  ASSERT_EQ(segments.size(), 1u);
  const uint64_t full = fs::file_size(segments[0]);
  const uint64_t record = kSpoolRecordHeaderBytes + TestFrame(2).ByteSizeLong() + 2;  // + seq
  fs::resize_file(segments[0], full - 10);  // killed in the middle of writing frame 3

  std::unique_ptr<Spool> spool = OpenOk(crashed);
  EXPECT_TRUE(LogMentions("torn record")) << (log_.empty() ? "no log" : log_.front());
  EXPECT_EQ(spool->epoch(), epoch);
  EXPECT_EQ(fs::file_size(segments[0]), full - record) << "the torn record is cut off";
  const std::vector<SpoolItem> items = Drain(*spool);
  ASSERT_EQ(items.size(), 2u);
  EXPECT_FALSE(items[1].is_gap);
  EXPECT_EQ(items[1].frame.range(), TestFrame(1).range());
  // Frame 3 never reached the disk whole, so it was never offered: its seq goes to the next one.
  EXPECT_EQ(spool->Append(TestFrame(7)).seq, 3u);
  spool->Sync();
  spool.reset();
  log_.clear();
  spool = OpenOk(crashed);
  EXPECT_TRUE(log_.empty()) << log_.front();
  EXPECT_EQ(Drain(*spool).size(), 3u);
}

TEST_F(SpoolTest, TornHeaderAfterCrashIsTruncated) {
  const SpoolConfig config = Config();
  const SpoolConfig crashed = Config("crashed");
  {
    std::unique_ptr<Spool> spool = OpenOk(config);
    for (int i = 0; i < 2; ++i) spool->Append(TestFrame(i));
    spool->Sync();
    CopyAsCrashed(config.dir, crashed.dir);
  }
  const fs::path segment = Segments(crashed.dir).at(0);
  const uint64_t full = fs::file_size(segment);
  {
    std::ofstream out(segment, std::ios::app | std::ios::binary);
    out.write("\x10\x00\x00", 3);  // three bytes of the next header
  }
  std::unique_ptr<Spool> spool = OpenOk(crashed);
  EXPECT_TRUE(LogMentions("torn record header"));
  EXPECT_EQ(fs::file_size(segment), full);
  EXPECT_EQ(Drain(*spool).size(), 2u);
}

TEST_F(SpoolTest, CorruptCrcIsDetectedAndNeverSent) {
  const SpoolConfig config = Config();
  {
    std::unique_ptr<Spool> spool = OpenOk(config);
    for (int i = 0; i < 3; ++i) spool->Append(TestFrame(i));
  }  // closed cleanly: the state file knows 3 frames were numbered
  const fs::path segment = Segments(config.dir).at(0);
  const uint64_t record = fs::file_size(segment) / 3;
  FlipByte(segment, record + kSpoolRecordHeaderBytes + 100);  // inside frame 2's payload

  std::unique_ptr<Spool> spool = OpenOk(config);
  EXPECT_TRUE(LogMentions("CRC mismatch")) << (log_.empty() ? "no log" : log_.front());
  EXPECT_EQ(fs::file_size(segment), record) << "the longest valid prefix is kept";
  const std::vector<SpoolItem> items = Drain(*spool);
  ASSERT_EQ(items.size(), 2u);
  EXPECT_FALSE(items[0].is_gap);
  EXPECT_EQ(items[0].first_seq, 1u);
  EXPECT_EQ(items[0].frame.range(), TestFrame(0).range());
  // Frames 2 and 3 were numbered (and may have been sent): they are declared lost, not reused.
  EXPECT_TRUE(items[1].is_gap);
  EXPECT_EQ(items[1].first_seq, 2u);
  EXPECT_EQ(items[1].last_seq, 3u);
  EXPECT_EQ(spool->Append(TestFrame(5)).seq, 4u);
}

TEST_F(SpoolTest, DamageInAMiddleSegmentBecomesAGap) {
  SpoolConfig config = Config();
  config.segment_max_bytes = 4096;
  const SpoolConfig crashed = [&] {
    SpoolConfig c = Config("crashed");
    c.segment_max_bytes = 4096;
    return c;
  }();
  {
    std::unique_ptr<Spool> spool = OpenOk(config);
    for (int i = 0; i < 9; ++i) spool->Append(TestFrame(i));
    spool->Sync();
    CopyAsCrashed(config.dir, crashed.dir);
  }
  const std::vector<fs::path> segments = Segments(crashed.dir);
  ASSERT_GE(segments.size(), 3u);
  // Damage the header of the first segment's second record: its rest is lost.
  const uint64_t record = kSpoolRecordHeaderBytes + TestFrame(0).ByteSizeLong() + 2;
  FlipByte(segments[0], record + 16);  // the seq field

  std::unique_ptr<Spool> spool = OpenOk(crashed);
  EXPECT_TRUE(LogMentions("CRC mismatch"));
  EXPECT_TRUE(LogMentions("lost to damage"));
  const std::vector<SpoolItem> items = Drain(*spool);
  ASSERT_GE(items.size(), 3u);
  EXPECT_EQ(items[0].first_seq, 1u);
  ASSERT_TRUE(items[1].is_gap);
  EXPECT_EQ(items[1].first_seq, 2u);
  const uint64_t second_segment_first = items[2].first_seq;
  EXPECT_EQ(items[1].last_seq, second_segment_first - 1);
  // Contiguous from there to 9: nothing else was lost.
  uint64_t expected = items[1].last_seq + 1;
  for (size_t i = 2; i < items.size(); ++i) {
    EXPECT_FALSE(items[i].is_gap);
    EXPECT_EQ(items[i].first_seq, expected++);
  }
  EXPECT_EQ(expected, 10u);
}

TEST_F(SpoolTest, SizeCapDropsOldestFramesAsAGap) {
  SpoolConfig config = Config();
  config.max_bytes = 64 << 10;  // 64 KiB; segments of 16 KiB
  std::unique_ptr<Spool> spool = OpenOk(config);
  uint64_t dropped_to = 0;
  uint64_t drops = 0;
  for (int i = 0; i < 100; ++i) {  // 100 x ~4 KB = 400 KB, six times the cap
    const SpoolAppendResult appended = spool->Append(TestFrame(i, 4000));
    EXPECT_EQ(appended.error, "");
    if (appended.dropped) {
      ++drops;
      EXPECT_EQ(appended.dropped->from_seq, dropped_to + 1) << "the oldest go first";
      dropped_to = appended.dropped->to_seq;
    }
    EXPECT_LE(spool->Stats().bytes, config.max_bytes);
    uint64_t on_disk = 0;
    for (const fs::path& segment : Segments(config.dir)) on_disk += fs::file_size(segment);
    EXPECT_LE(on_disk, config.max_bytes);
  }
  EXPECT_GT(drops, 0u);
  ASSERT_EQ(spool->Sync(), "");
  const SpoolStats stats = spool->Stats();
  EXPECT_EQ(stats.dropped_frames, dropped_to);
  EXPECT_EQ(stats.gap_seqs, dropped_to);
  EXPECT_EQ(stats.frames + stats.gap_seqs, 100u) << "every seq is a frame or in the gap";

  const auto check = [&](Spool& s) {
    const std::vector<SpoolItem> items = Drain(s);
    ASSERT_FALSE(items.empty());
    EXPECT_TRUE(items[0].is_gap);
    EXPECT_EQ(items[0].first_seq, 1u);
    EXPECT_EQ(items[0].last_seq, dropped_to);
    uint64_t expected = dropped_to + 1;
    for (size_t i = 1; i < items.size(); ++i) EXPECT_EQ(items[i].first_seq, expected++);
    EXPECT_EQ(expected, 101u);
    // Resuming after part of the gap was committed sends the rest of it.
    const std::optional<SpoolItem> rest = s.NextAfter(3);
    ASSERT_TRUE(rest && rest->is_gap);
    EXPECT_EQ(rest->first_seq, 4u);
  };
  check(*spool);
  spool.reset();
  spool = OpenOk(config);
  check(*spool);  // the gap was persisted with the state
  spool->Ack(dropped_to);
  EXPECT_EQ(spool->Stats().gap_seqs, 0u);
  EXPECT_FALSE(spool->NextAfter(0)->is_gap);
}

TEST_F(SpoolTest, NewSpoolGetsNewEpochReopenedKeepsIt) {
  std::unique_ptr<Spool> a = OpenOk(Config("a"));
  std::unique_ptr<Spool> b = OpenOk(Config("b"));
  EXPECT_NE(a->epoch(), b->epoch());
  const uint64_t epoch = a->epoch();
  a->Append(TestFrame(1));
  a.reset();
  a = OpenOk(Config("a"));
  EXPECT_EQ(a->epoch(), epoch);
  EXPECT_EQ(a->Append(TestFrame(2)).seq, 2u);
}

TEST_F(SpoolTest, CrashedSpoolContinuesNumberingFromItsRecords) {
  const SpoolConfig config = Config();
  const SpoolConfig crashed = Config("crashed");
  {
    std::unique_ptr<Spool> spool = OpenOk(config);
    for (int i = 0; i < 4; ++i) spool->Append(TestFrame(i));
    spool->Sync();
    CopyAsCrashed(config.dir, crashed.dir);  // the state file still says next_seq 1
  }
  std::unique_ptr<Spool> spool = OpenOk(crashed);
  EXPECT_EQ(spool->FramesAppended(), 4u);
  EXPECT_EQ(spool->Append(TestFrame(4)).seq, 5u);
}

TEST_F(SpoolTest, RejectedFrameIsForgotten) {
  std::unique_ptr<Spool> spool = OpenOk(Config());
  for (int i = 0; i < 3; ++i) spool->Append(TestFrame(i));
  spool->Sync();
  spool->Forget(2);
  const std::vector<SpoolItem> items = Drain(*spool);
  ASSERT_EQ(items.size(), 2u);
  EXPECT_EQ(items[0].first_seq, 1u);
  EXPECT_EQ(items[1].first_seq, 3u);
}

// The agent's three users at once: a capture thread appends, a flusher syncs, an uplink-like
// reader sends what is durable and acks it. Every frame comes out once, in order, intact.
TEST_F(SpoolTest, ConcurrentAppendSyncReadAck) {
  SpoolConfig config = Config();
  config.segment_max_bytes = 16 << 10;  // many segment rotations and deletions
  std::unique_ptr<Spool> spool = OpenOk(config);
  constexpr int kFrames = 400;
  std::atomic<bool> appending{true};
  std::atomic<int> callbacks{0};
  spool->SetDurableCallback([&] { ++callbacks; });
  std::thread capture([&] {
    for (int i = 0; i < kFrames; ++i) spool->Append(TestFrame(i % 97));
    appending = false;
  });
  std::thread flusher([&] {
    while (appending) {
      EXPECT_EQ(spool->Sync(), "");
      std::this_thread::sleep_for(std::chrono::microseconds(300));
    }
    EXPECT_EQ(spool->Sync(), "");
  });
  uint64_t sent_through = 0;
  std::vector<uint64_t> seen;
  while (sent_through < kFrames) {
    std::optional<SpoolItem> item = spool->NextAfter(sent_through);
    if (!item) {
      std::this_thread::yield();
      continue;
    }
    ASSERT_FALSE(item->is_gap);
    EXPECT_EQ(item->frame.range(), TestFrame(static_cast<int>(item->first_seq - 1) % 97).range());
    seen.push_back(item->first_seq);
    sent_through = item->last_seq;
    if (sent_through % 5 == 0) spool->Ack(sent_through);  // acks lag behind, as on the wire
  }
  capture.join();
  flusher.join();
  spool->Ack(sent_through);
  ASSERT_EQ(seen.size(), static_cast<size_t>(kFrames));
  for (int i = 0; i < kFrames; ++i) EXPECT_EQ(seen[i], uint64_t(i + 1));
  EXPECT_TRUE(spool->AllAcked());
  EXPECT_GT(callbacks.load(), 0);
  EXPECT_LE(Segments(config.dir).size(), 1u);
  EXPECT_TRUE(log_.empty()) << log_.front();
}

// A state file whose numbers would wrap around (a sign, a suffix, beyond 2^62) is refused with
// the line named, and the segments stay as they were.
TEST_F(SpoolTest, StateFileNumbersThatWouldOverflowAreRefused) {
  const SpoolConfig config = Config();
  {
    std::unique_ptr<Spool> spool = OpenOk(config);
    for (int i = 0; i < 3; ++i) spool->Append(TestFrame(i));
    spool->Sync();
  }
  const fs::path state_path = fs::path(config.dir) / "state";
  std::string good;
  {
    std::ifstream in(state_path);
    good.assign(std::istreambuf_iterator<char>(in), {});
  }
  const auto segment_bytes = [&] { return fs::file_size(Segments(config.dir).at(0)); };
  const uintmax_t bytes = segment_bytes();
  for (const std::string line :
       {"acked_through 18446744073709551615", "acked_through -1", "next_seq 4611686018427387906",
        "gap 2 99999999999999999999", "acked_through 2x"}) {
    std::ofstream(state_path) << good << line << "\n";
    const SpoolOpenResult opened = Spool::Open(config);
    EXPECT_FALSE(opened.ok()) << line;
    EXPECT_NE(
        opened.error.find(":" + std::to_string(std::count(good.begin(), good.end(), '\n') + 1) +
                          ": bad '" + line.substr(0, line.find(' ')) + "'"),
        std::string::npos)
        << opened.error;
    EXPECT_EQ(segment_bytes(), bytes) << line;
  }
  // The largest values that do not wrap are accepted, and the next append says it cannot number.
  std::ofstream(state_path) << good << "next_seq 4611686018427387905\n";
  std::unique_ptr<Spool> spool = OpenOk(config);
  ASSERT_TRUE(spool);
  const SpoolAppendResult appended = spool->Append(TestFrame(9));
  EXPECT_EQ(appended.seq, (1ull << 62) + 1);
  EXPECT_NE(appended.error.find("sequence numbers"), std::string::npos) << appended.error;
  EXPECT_EQ(Drain(*spool).size(), 4u);  // the three frames and the gap up to the forged next_seq
}

TEST_F(SpoolTest, GuardsLockAndSession) {
  const SpoolConfig config = Config();
  std::unique_ptr<Spool> spool = OpenOk(config);
  const SpoolOpenResult second = Spool::Open(config);
  EXPECT_FALSE(second.ok());
  EXPECT_NE(second.error.find("in use"), std::string::npos) << second.error;
  spool.reset();
  SpoolConfig other = config;
  other.session = "robot-2";
  const SpoolOpenResult wrong = Spool::Open(other);
  EXPECT_FALSE(wrong.ok());
  EXPECT_NE(wrong.error.find("robot-1"), std::string::npos) << wrong.error;
  other = config;
  other.source = "replay:/data";
  EXPECT_FALSE(Spool::Open(other).ok());
}

}  // namespace
}  // namespace sightline::agent
