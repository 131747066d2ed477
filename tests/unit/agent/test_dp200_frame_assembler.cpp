// Frame assembly from bulk transfers: good frames in one or several transfers come out intact;
// corrupt headers, short transfers, dropped transfers, counter jumps and oversize frames are
// counted and skipped, and never yield a wrong frame.
#include <gtest/gtest.h>

#include <random>

#include "robot_agent/usb/frame_assembler.hpp"
#include "tests/unit/agent/test_dp200_device.hpp"

namespace sightline::agent::usb {
namespace {

using testing::TestDp200;

// Transfers of `size` bytes cut from `frame`, the last one short or zero-length, as the device
// sends a frame.
std::vector<std::vector<uint8_t>> Transfers(const std::vector<uint8_t>& frame, size_t size) {
  std::vector<std::vector<uint8_t>> out;
  size_t at = 0;
  for (; frame.size() - at >= size; at += size)
    out.emplace_back(frame.begin() + at, frame.begin() + at + size);
  out.emplace_back(frame.begin() + at, frame.end());
  return out;
}

struct Fed {
  std::vector<AssembledFrame> frames;
};
Fed Feed(FrameAssembler& assembler, const std::vector<std::vector<uint8_t>>& transfers,
         size_t capacity) {
  Fed fed;
  for (const auto& t : transfers)
    if (auto frame = assembler.Push(t, capacity)) fed.frames.push_back(std::move(*frame));
  return fed;
}

constexpr size_t kTransfer = 64;  // 8x6 frame = 32 + 192 bytes: 3 full transfers + 32 bytes

TEST(Dp200FrameAssembler, FrameInOneTransfer) {
  const TestDp200 device;
  FrameAssembler assembler;
  const std::vector<uint8_t> frame = device.Frame(5);
  const auto out = assembler.Push(frame, /*capacity=*/4096);
  ASSERT_TRUE(out);
  EXPECT_EQ(out->header.counter, 5u);
  EXPECT_EQ(out->payload, device.Payload(5));
  EXPECT_EQ(assembler.Stats().frames, 1u);
}

TEST(Dp200FrameAssembler, FrameAcrossTransfersEndingShort) {
  const TestDp200 device;
  FrameAssembler assembler;
  const Fed fed = Feed(assembler, Transfers(device.Frame(1), kTransfer), kTransfer);
  ASSERT_EQ(fed.frames.size(), 1u);
  EXPECT_EQ(fed.frames[0].payload, device.Payload(1));
}

TEST(Dp200FrameAssembler, FrameFillingItsTransfersExactlyThenAZeroLengthPacket) {
  const TestDp200 device;
  FrameAssembler assembler;
  const std::vector<uint8_t> frame = device.Frame(2);  // 224 bytes = 7 x 32
  const Fed fed = Feed(assembler, Transfers(frame, 32), 32);
  ASSERT_EQ(fed.frames.size(), 1u);
  EXPECT_EQ(assembler.Stats().truncated, 0u);  // the trailing ZLP is not damage
  EXPECT_EQ(Feed(assembler, Transfers(device.Frame(3), 32), 32).frames.size(), 1u);
}

TEST(Dp200FrameAssembler, CorruptHeaderIsCountedAndSkipped) {
  const TestDp200 device;
  FrameAssembler assembler;
  std::vector<uint8_t> bad_counter = device.Frame(1);
  bad_counter[5] ^= 0x10;  // inside the header, covered by the CRC
  EXPECT_TRUE(Feed(assembler, Transfers(bad_counter, kTransfer), kTransfer).frames.empty());
  EXPECT_EQ(assembler.Stats().crc_errors, 1u);
  std::vector<uint8_t> bad_magic = device.Frame(2);
  bad_magic[1] ^= 0xff;
  EXPECT_TRUE(Feed(assembler, Transfers(bad_magic, kTransfer), kTransfer).frames.empty());
  EXPECT_EQ(assembler.Stats().skipped_bytes, bad_magic.size());
  std::vector<uint8_t> bad_size = device.Frame(3);
  bad_size[20] = 9;  // width 9: 9 * 6 * 4 != payload_size
  EXPECT_TRUE(Feed(assembler, Transfers(bad_size, kTransfer), kTransfer).frames.empty());
  EXPECT_EQ(assembler.Stats().bad_headers, 1u);
  // The stream recovers at the next good frame.
  const Fed fed = Feed(assembler, Transfers(device.Frame(4), kTransfer), kTransfer);
  ASSERT_EQ(fed.frames.size(), 1u);
  EXPECT_EQ(fed.frames[0].header.counter, 4u);
}

TEST(Dp200FrameAssembler, CorruptPayloadFailsTheCrc) {
  const TestDp200 device;
  FrameAssembler assembler;
  std::vector<uint8_t> frame = device.Frame(1);
  frame[100] ^= 0x01;
  EXPECT_TRUE(Feed(assembler, Transfers(frame, kTransfer), kTransfer).frames.empty());
  EXPECT_EQ(assembler.Stats().crc_errors, 1u);
  EXPECT_EQ(assembler.Stats().frames, 0u);
}

TEST(Dp200FrameAssembler, ShortTransferTruncatesTheFrame) {
  const TestDp200 device;
  FrameAssembler assembler;
  auto transfers = Transfers(device.Frame(1), kTransfer);
  transfers[1].resize(40);  // the device ended the frame early
  EXPECT_TRUE(Feed(assembler, transfers, kTransfer).frames.empty());
  EXPECT_EQ(assembler.Stats().truncated, 1u);
  // The rest of the broken frame has no header: skipped, then the next frame is whole.
  const Fed fed = Feed(assembler, Transfers(device.Frame(2), kTransfer), kTransfer);
  ASSERT_EQ(fed.frames.size(), 1u);
  EXPECT_EQ(fed.frames[0].payload, device.Payload(2));
}

TEST(Dp200FrameAssembler, DroppedTransferNeverYieldsAFrame) {
  const TestDp200 device;
  FrameAssembler assembler;
  auto first = Transfers(device.Frame(1), kTransfer);
  first.erase(first.begin() + 1);  // a middle transfer lost
  auto all = first;
  for (auto& t : Transfers(device.Frame(2), kTransfer)) all.push_back(t);
  const Fed fed = Feed(assembler, all, kTransfer);
  ASSERT_EQ(fed.frames.size(), 1u);
  EXPECT_EQ(fed.frames[0].header.counter, 2u);
  EXPECT_EQ(fed.frames[0].payload, device.Payload(2));
  EXPECT_EQ(assembler.Stats().frames, 1u);
}

TEST(Dp200FrameAssembler, TailLostThenANewHeaderTruncatesTheOldFrame) {
  const TestDp200 device;
  FrameAssembler assembler;
  auto first = Transfers(device.Frame(1), kTransfer);
  first.resize(2);  // the last two transfers of frame 1 never came
  auto all = first;
  for (auto& t : Transfers(device.Frame(2), kTransfer)) all.push_back(t);
  const Fed fed = Feed(assembler, all, kTransfer);
  ASSERT_EQ(fed.frames.size(), 1u);
  EXPECT_EQ(fed.frames[0].header.counter, 2u);
  EXPECT_EQ(assembler.Stats().truncated, 1u);
}

TEST(Dp200FrameAssembler, CounterJumpCountsTheDroppedFrames) {
  const TestDp200 device;
  FrameAssembler assembler;
  for (uint32_t counter : {10u, 11u, 15u, 16u})
    Feed(assembler, Transfers(device.Frame(counter), kTransfer), kTransfer);
  EXPECT_EQ(assembler.Stats().frames, 4u);
  EXPECT_EQ(assembler.Stats().dropped_frames, 3u);  // 12, 13, 14
  // Wrapping at 2^32 is a step of one, not a loss; a reset starts over.
  FrameAssembler wrap;
  for (uint32_t counter : {0xffffffffu, 0u}) Feed(wrap, Transfers(device.Frame(counter), 64), 64);
  EXPECT_EQ(wrap.Stats().dropped_frames, 0u);
  wrap.Reset();
  Feed(wrap, Transfers(device.Frame(500), 64), 64);
  EXPECT_EQ(wrap.Stats().dropped_frames, 0u);
}

TEST(Dp200FrameAssembler, OversizeFrameIsCountedAndSkipped) {
  TestDp200 big;
  big.info.width = 64;
  big.info.height = 64;  // 16 KiB payload
  const TestDp200 small;
  FrameAssembler assembler(AssemblerConfig{/*max_payload_bytes=*/4096});
  std::vector<std::vector<uint8_t>> all = Transfers(big.Frame(1), 512);
  for (auto& t : Transfers(small.Frame(2), 512)) all.push_back(t);
  const Fed fed = Feed(assembler, all, 512);
  EXPECT_EQ(assembler.Stats().oversize, 1u);
  ASSERT_EQ(fed.frames.size(), 1u);
  EXPECT_EQ(fed.frames[0].header.counter, 2u);
  EXPECT_EQ(fed.frames[0].payload, small.Payload(2));
}

TEST(Dp200FrameAssembler, TransferErrorDropsTheFrameInProgress) {
  const TestDp200 device;
  FrameAssembler assembler;
  auto transfers = Transfers(device.Frame(1), kTransfer);
  assembler.Push(transfers[0], kTransfer);
  assembler.PushError();  // e.g. a timeout mid-frame
  for (size_t i = 1; i < transfers.size(); ++i)
    EXPECT_FALSE(assembler.Push(transfers[i], kTransfer));
  EXPECT_EQ(assembler.Stats().transfer_errors, 1u);
  EXPECT_EQ(assembler.Stats().truncated, 1u);
}

TEST(Dp200FrameAssembler, TrailingBytesAfterThePayloadAreAnOverrun) {
  const TestDp200 device;
  FrameAssembler assembler;
  std::vector<uint8_t> frame = device.Frame(1);
  frame.push_back(0);  // one byte more than the header declares, in the last transfer
  EXPECT_TRUE(Feed(assembler, Transfers(frame, kTransfer), kTransfer).frames.empty());
  EXPECT_EQ(assembler.Stats().overrun, 1u);
}

// Random damage (bit flips, cut, dropped and duplicated transfers) over many frames: whatever
// comes out is exactly a frame the device sent, never a crash or a mixture.
TEST(Dp200FrameAssembler, RandomDamageNeverYieldsAWrongFrame) {
  const TestDp200 device;
  FrameAssembler assembler;
  std::mt19937 rng(42);
  int emitted = 0;
  for (uint32_t counter = 0; counter < 400; ++counter) {
    auto transfers = Transfers(device.Frame(counter), kTransfer);
    const int damage = static_cast<int>(rng() % 6);
    auto& victim = transfers[rng() % transfers.size()];
    if (damage == 1 && !victim.empty()) victim[rng() % victim.size()] ^= 1u << (rng() % 8);
    if (damage == 2) victim.resize(victim.size() / 2);
    if (damage == 3) transfers.erase(transfers.begin() + (rng() % transfers.size()));
    if (damage == 4) transfers.push_back(transfers.front());
    for (const auto& t : transfers) {
      auto frame = assembler.Push(t, kTransfer);
      if (!frame) continue;
      ++emitted;
      ASSERT_LE(frame->header.counter, counter);
      EXPECT_EQ(frame->payload, device.Payload(frame->header.counter));
    }
  }
  EXPECT_EQ(assembler.Stats().frames, static_cast<uint64_t>(emitted));
  EXPECT_GT(emitted, 100);  // the undamaged third at least
}

}  // namespace
}  // namespace sightline::agent::usb
