// The DP200 source over the in-memory transport: it configures the device, turns its frames
// into metres, survives damage, an unplug and a replug, and reports failures by name.
#include <gtest/gtest.h>

#include <cmath>
#include <thread>

#include "robot_agent/usb/dp200_source.hpp"
#include "robot_agent/usb/fake_transport.hpp"
#include "tests/unit/agent/test_dp200_device.hpp"

namespace sightline::agent::usb {
namespace {

using testing::TestDp200;

struct Rig {
  TestDp200 device;
  FakeTransport* transport = nullptr;  // owned by the source
  std::unique_ptr<Dp200Source> source;
  std::string error;

  explicit Rig(Dp200SourceConfig config = TestConfig(), bool present = true) {
    auto fake = std::make_unique<FakeTransport>(
        [this](const ControlRequest& r) { return device.Handle(r); });
    transport = fake.get();
    transport->SetPresent(present);
    Dp200Source::OpenResult opened = Dp200Source::Open(std::move(fake), config);
    error = opened.error;
    source = std::move(opened.source);
  }
  static Dp200SourceConfig TestConfig() {
    Dp200SourceConfig config;
    config.settings = {30'000'000, 800, 4};
    config.stream.transfer_size = 64;
    config.stream.transfers_in_flight = 4;
    return config;
  }
  void Send(uint32_t counter) { ASSERT_TRUE(transport->DeliverFrame(device.Frame(counter))); }
};

// With `device_time`, the capture time must be the device's (true until a restart re-anchors).
void ExpectFrameIs(const core::RangeImage& image, const TestDp200& device, uint32_t counter,
                   bool device_time = true) {
  ASSERT_EQ(image.width, device.info.width);
  ASSERT_EQ(image.height, device.info.height);
  ASSERT_TRUE(image.HasIntensity());
  for (size_t i = 0; i < image.range_m.size(); ++i) {
    const double expected = device.ExpectedRangeM(i, counter);
    if (std::isnan(expected)) {
      EXPECT_TRUE(std::isnan(image.range_m[i])) << "pixel " << i;
    } else {
      // float storage of ranges below 7.5 m: within 1 um
      EXPECT_NEAR(image.range_m[i], expected, 1e-6) << "pixel " << i;
    }
    EXPECT_EQ(image.intensity[i], TestDp200::RawIntensity(i)) << "pixel " << i;
  }
  if (device_time) {
    EXPECT_EQ(image.t_capture_ns, (1'000'000 + 33'333ll * counter) * 1000);
  }
}

TEST(Dp200Source, OpenConfiguresTheDeviceAndDescribesTheSensor) {
  Rig rig;
  ASSERT_TRUE(rig.source) << rig.error;
  EXPECT_EQ(rig.device.settings.modulation_frequency_hz, 30'000'000u);
  EXPECT_EQ(rig.device.settings.shutter_time_us, 800u);
  EXPECT_EQ(rig.device.settings.cmr_count, 4u);
  EXPECT_TRUE(rig.device.streaming);
  EXPECT_TRUE(rig.transport->Streaming());
  EXPECT_EQ(rig.transport->LastStreamConfig().transfers_in_flight, 4);
  const io::SensorDescription& sensor = rig.source->Sensor();
  EXPECT_EQ(sensor.name, "dp200-usb:TEST0001");
  EXPECT_EQ(sensor.camera.width, 8);
  EXPECT_EQ(sensor.camera.height, 6);
  EXPECT_EQ(sensor.camera.range_kind, core::RangeKind::kRadial);
  // fx = (w / 2) / tan(fov / 2): 4 / tan(0.48)
  EXPECT_NEAR(sensor.camera.fx, 4.0 / std::tan(0.48), 1e-9);
  EXPECT_NEAR(sensor.camera.fy, 3.0 / std::tan(0.36), 1e-9);
  EXPECT_DOUBLE_EQ(sensor.camera.cx, 3.5);
  EXPECT_EQ(io::ValidateSensor(sensor), "");
}

TEST(Dp200Source, FramesComeOutInMetresWithNanForInvalid) {
  Rig rig;
  ASSERT_TRUE(rig.source) << rig.error;
  rig.Send(0);
  rig.Send(1);
  SourceFrame first = rig.source->Next();
  ASSERT_TRUE(first.image) << first.error;
  ExpectFrameIs(*first.image, rig.device, 0);
  SourceFrame second = rig.source->Next();
  ASSERT_TRUE(second.image);
  ExpectFrameIs(*second.image, rig.device, 1);
  EXPECT_EQ(rig.source->NextIndex(), 2);
}

TEST(Dp200Source, DamagedFramesAreSkippedAndCounted) {
  Rig rig;
  ASSERT_TRUE(rig.source) << rig.error;
  std::vector<uint8_t> corrupt = rig.device.Frame(0);
  corrupt[8] ^= 0xff;  // timestamp byte: header CRC mismatch
  ASSERT_TRUE(rig.transport->DeliverFrame(corrupt));
  ASSERT_TRUE(rig.transport->Deliver(std::vector<uint8_t>(64, 0xAB), UsbStatus::kTimeout));
  rig.Send(3);  // 1 and 2 never came
  SourceFrame frame = rig.source->Next();
  ASSERT_TRUE(frame.image);
  ExpectFrameIs(*frame.image, rig.device, 3);
  const Dp200SourceStats stats = rig.source->Stats();
  EXPECT_EQ(stats.assembler.crc_errors, 1u);
  EXPECT_EQ(stats.assembler.transfer_errors, 1u);
  EXPECT_EQ(stats.assembler.frames, 1u);
}

TEST(Dp200Source, AFrameOfAnotherSizeIsRefused) {
  Rig rig;
  ASSERT_TRUE(rig.source) << rig.error;
  TestDp200 other = rig.device;
  other.info.width = 4;
  ASSERT_TRUE(rig.transport->DeliverFrame(other.Frame(0)));
  rig.Send(1);
  SourceFrame frame = rig.source->Next();
  ASSERT_TRUE(frame.image);
  ExpectFrameIs(*frame.image, rig.device, 1);
  EXPECT_EQ(rig.source->Stats().size_mismatches, 1u);
}

TEST(Dp200Source, UnplugWaitsAndReplugReconfiguresAndStreamsOn) {
  Rig rig;
  ASSERT_TRUE(rig.source) << rig.error;
  rig.Send(0);
  rig.Send(1);
  ASSERT_TRUE(rig.source->Next().image);
  SourceFrame before = rig.source->Next();
  ASSERT_TRUE(before.image);
  rig.transport->Unplug();
  EXPECT_FALSE(rig.transport->Deliver(rig.device.Frame(1)));  // nothing streams now
  rig.device.settings = {};  // a replugged device has lost its settings
  rig.device.streaming = false;
  std::thread replug([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
    rig.transport->Replug();
    for (int i = 0; i < 200 && !rig.transport->Streaming(); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    rig.transport->DeliverFrame(rig.device.Frame(0));  // the device's counter restarted
  });
  SourceFrame frame = rig.source->Next();  // blocks across the unplug
  replug.join();
  ASSERT_TRUE(frame.image) << frame.error;
  ExpectFrameIs(*frame.image, rig.device, 0, /*device_time=*/false);
  // The replugged device's clock started over; the capture times run on by the host's clock
  // (the frame came >= 250 ms after the one before the unplug).
  EXPECT_GE(frame.image->t_capture_ns - before.image->t_capture_ns, 250'000'000);
  EXPECT_EQ(rig.source->LastCounter(), 0u);
  EXPECT_EQ(rig.device.settings.modulation_frequency_hz, 30'000'000u);
  EXPECT_EQ(rig.device.settings.cmr_count, 4u);
  EXPECT_EQ(rig.transport->StreamsStarted(), 2);
  const Dp200SourceStats stats = rig.source->Stats();
  EXPECT_EQ(stats.disconnects, 1u);
  EXPECT_EQ(stats.restarts, 1u);
  EXPECT_EQ(stats.assembler.dropped_frames, 0u);  // a restarted counter is not a loss
}

TEST(Dp200Source, ADeviceSlowToAnswerAfterReplugIsRetried) {
  int timeouts_left = 0;
  TestDp200 device;
  auto fake = std::make_unique<FakeTransport>([&](const ControlRequest& r) {
    if (r.request == static_cast<uint8_t>(Dp200Request::kGetDeviceInfo) && timeouts_left > 0) {
      --timeouts_left;
      return ControlInResult{{UsbStatus::kTimeout, "control IN: LIBUSB_ERROR_TIMEOUT"}, {}};
    }
    return device.Handle(r);
  });
  FakeTransport* transport = fake.get();
  Dp200Source::OpenResult opened = Dp200Source::Open(std::move(fake), Rig::TestConfig());
  ASSERT_TRUE(opened.ok()) << opened.error;
  transport->Unplug();
  timeouts_left = 2;  // the first two info requests after the replug go unanswered
  transport->Replug();
  std::thread sender([&] {
    for (int i = 0; i < 400 && !transport->Streaming(); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    transport->DeliverFrame(device.Frame(0));
  });
  SourceFrame frame = opened.source->Next();
  sender.join();
  ASSERT_TRUE(frame.image) << frame.error;
  EXPECT_EQ(timeouts_left, 0);
  EXPECT_EQ(opened.source->Stats().restarts, 1u);
}

TEST(Dp200Source, ADifferentDeviceAfterReplugIsAnError) {
  Rig rig;
  ASSERT_TRUE(rig.source) << rig.error;
  rig.transport->Unplug();
  rig.device.info.serial = "OTHER";
  rig.transport->Replug();
  SourceFrame frame = rig.source->Next();
  EXPECT_FALSE(frame.image);
  EXPECT_NE(frame.error.find("a different device"), std::string::npos) << frame.error;
}

TEST(Dp200Source, CancelEndsABlockedNext) {
  Rig rig;
  ASSERT_TRUE(rig.source) << rig.error;
  std::thread canceller([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    rig.source->Cancel();
  });
  const auto start = std::chrono::steady_clock::now();
  SourceFrame frame = rig.source->Next();
  canceller.join();
  EXPECT_FALSE(frame.image);
  EXPECT_EQ(frame.error, "");
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(2));
}

TEST(Dp200Source, MaxFramesEndsTheSource) {
  Dp200SourceConfig config = Rig::TestConfig();
  config.max_frames = 1;
  Rig rig(config);
  ASSERT_TRUE(rig.source) << rig.error;
  rig.Send(0);
  rig.Send(1);
  EXPECT_TRUE(rig.source->Next().image);
  const SourceFrame end = rig.source->Next();
  EXPECT_FALSE(end.image);
  EXPECT_EQ(end.error, "");
  EXPECT_EQ(rig.source->FrameCount(), 1);
}

TEST(Dp200Source, ASlowConsumerLosesTheOldestFramesCounted) {
  Dp200SourceConfig config = Rig::TestConfig();
  config.queue_frames = 2;
  Rig rig(config);
  ASSERT_TRUE(rig.source) << rig.error;
  for (uint32_t c = 0; c < 5; ++c) rig.Send(c);
  SourceFrame frame = rig.source->Next();
  ASSERT_TRUE(frame.image);
  ExpectFrameIs(*frame.image, rig.device, 3);
  EXPECT_EQ(rig.source->Stats().queue_dropped, 3u);
}

TEST(Dp200Source, FailuresAreNamed) {
  Rig absent(Rig::TestConfig(), /*present=*/false);
  EXPECT_FALSE(absent.source);
  EXPECT_NE(absent.error.find("opening the DP200"), std::string::npos) << absent.error;

  Dp200SourceConfig bad = Rig::TestConfig();
  bad.settings.modulation_frequency_hz = 10;
  Rig invalid(bad);
  EXPECT_NE(invalid.error.find("modulation frequency"), std::string::npos) << invalid.error;
}

TEST(Dp200Source, AStalledConfigurationRequestFailsTheOpen) {
  auto fake = std::make_unique<FakeTransport>([](const ControlRequest& r) {
    TestDp200 device;
    if (r.request == static_cast<uint8_t>(Dp200Request::kSetShutterTime))
      return ControlInResult{{UsbStatus::kStall, "control OUT: LIBUSB_ERROR_PIPE"}, {}};
    return device.Handle(r);
  });
  Dp200Source::OpenResult opened = Dp200Source::Open(std::move(fake), Rig::TestConfig());
  EXPECT_FALSE(opened.source);
  EXPECT_NE(opened.error.find("LIBUSB_ERROR_PIPE"), std::string::npos) << opened.error;
  EXPECT_NE(opened.error.find("configuring"), std::string::npos) << opened.error;
}

}  // namespace
}  // namespace sightline::agent::usb
