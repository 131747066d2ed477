// LibusbTransport and Dp200Source with the real libusb against an emulated DP200: umockdev's
// testbed fakes sysfs, udev and /dev/bus/usb, and EmulatedDp200 below answers the usbfs ioctls
// libusb issues (SUBMITURB / REAPURBNDELAY / DISCARDURB ...) the way our protocol's device
// would: control requests, 64x64 frames at 30 frames/s on bulk IN 0x81, stalls, silence,
// unplug and replug. Must run under umockdev-wrapper (ctest does); outside it the tests fail.
#include <errno.h>
#include <gtest/gtest.h>
#include <linux/ioctl.h>
#include <linux/usbdevice_fs.h>
#include <umockdev.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstddef>
#include <cstring>
#include <deque>
#include <memory>
#include <mutex>
#include <thread>

#include "robot_agent/usb/dp200_source.hpp"
#include "robot_agent/usb/libusb_transport.hpp"
#include "tests/integration/usb/emulated_dp200.hpp"
#include "tests/unit/agent/test_dp200_device.hpp"

namespace sightline::agent::usb {
namespace {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;
using testing::EmulatedDp200;
using testing::TestDp200;

// Next(), but a source that gives nothing for `limit` is cancelled: a broken transport fails
// the test instead of hanging it.
SourceFrame NextWithin(Dp200Source& source, std::chrono::milliseconds limit = 3000ms) {
  std::mutex mutex;
  std::condition_variable done_cv;
  bool done = false;
  std::thread watchdog([&] {
    std::unique_lock lock(mutex);
    if (!done_cv.wait_for(lock, limit, [&] { return done; })) source.Cancel();
  });
  SourceFrame frame = source.Next();
  {
    std::lock_guard lock(mutex);
    done = true;
  }
  done_cv.notify_all();
  watchdog.join();
  if (!frame.image && frame.error.empty()) frame.error = "no frame within the time limit";
  return frame;
}

class Dp200Umockdev : public ::testing::Test {
 protected:
  void SetUp() override {
    testbed_ = umockdev_testbed_new();
    ASSERT_TRUE(umockdev_in_mock_environment())
        << "not under umockdev-wrapper (LD_PRELOAD=libumockdev-preload.so): run through ctest";
    handler_ = umockdev_ioctl_base_new();
    std::string error;
    ASSERT_TRUE(testing::AddEmulatedDp200(testbed_, handler_, &device_, &error)) << error;
  }
  void TearDown() override {
    if (testbed_) umockdev_testbed_detach_ioctl(testbed_, testing::kDevNode, nullptr);
    if (handler_) g_object_unref(handler_);
    if (testbed_) g_object_unref(testbed_);
  }

  void PullCable() { testing::PullCable(testbed_, &device_); }
  void PlugIn() { ASSERT_TRUE(testing::PlugIn(testbed_, &device_)); }

  static LibusbConfig TransportConfig() {
    LibusbConfig config;
    config.log = [](const std::string& line) { std::fprintf(stderr, "  usb: %s\n", line.c_str()); };
    return config;
  }
  static Dp200SourceConfig SourceConfig(int transfers) {
    Dp200SourceConfig config;
    config.settings = {24'000'000, 700, 2};
    config.stream.transfer_size = 16 * 1024;  // a 64x64 frame (16416 bytes) spans two
    config.stream.transfers_in_flight = transfers;
    config.stream.timeout_ms = 200;
    config.control_timeout_ms = 500;
    return config;
  }
  struct Opened {
    std::unique_ptr<Dp200Source> source;
    LibusbTransport* transport = nullptr;  // owned by source
  };
  Opened OpenSource(int transfers, bool use_hotplug = true) {
    LibusbConfig transport_config = TransportConfig();
    transport_config.use_hotplug = use_hotplug;
    auto transport = std::make_unique<LibusbTransport>(transport_config);
    Opened out;
    out.transport = transport.get();
    Dp200Source::OpenResult opened =
        Dp200Source::Open(std::move(transport), SourceConfig(transfers));
    EXPECT_TRUE(opened.ok()) << opened.error;
    out.source = std::move(opened.source);
    return out;
  }

  // Frame `image` is frame `counter` of the emulated device, pixel for pixel.
  void ExpectDeviceFrame(const core::RangeImage& image, uint32_t counter) {
    const TestDp200 model = device_.Model();
    ASSERT_EQ(image.width, 64);
    ASSERT_EQ(image.height, 64);
    for (size_t i = 0; i < image.range_m.size(); ++i) {
      const double expected = model.ExpectedRangeM(i, counter);
      if (std::isnan(expected)) {
        ASSERT_TRUE(std::isnan(image.range_m[i])) << "pixel " << i;
      } else {
        ASSERT_NEAR(image.range_m[i], expected, 1e-6) << "pixel " << i;  // float of < 6.3 m
      }
      ASSERT_EQ(image.intensity[i], TestDp200::RawIntensity(i)) << "pixel " << i;
    }
  }
  void UnplugMidStreamThenReplug(bool use_hotplug);

  UMockdevTestbed* testbed_ = nullptr;
  UMockdevIoctlBase* handler_ = nullptr;
  EmulatedDp200 device_;
};

TEST_F(Dp200Umockdev, ControlInOutAndStall) {
  LibusbTransport transport(TransportConfig());
  const UsbResult opened = transport.Open();
  ASSERT_TRUE(opened.ok()) << opened.error;
  EXPECT_TRUE(transport.Connected());
  EXPECT_TRUE(transport.HasHotplug());  // udev (emulated) is there
  const ControlInResult info = transport.ControlIn(EncodeGetDeviceInfo(), 500);
  ASSERT_TRUE(info.result.ok()) << info.result.error;
  const auto decoded = DecodeDeviceInfo(info.data);
  ASSERT_TRUE(decoded);
  EXPECT_EQ(decoded->serial, "EMU0001");
  EXPECT_EQ(decoded->width, 64);
  const UsbResult set = transport.ControlOut(EncodeSetModulationFrequency(31'000'000), 500);
  ASSERT_TRUE(set.ok()) << set.error;
  EXPECT_EQ(device_.Model().settings.modulation_frequency_hz, 31'000'000u);
  const ControlInResult back = transport.ControlIn(EncodeGetSettings(), 500);
  ASSERT_TRUE(back.result.ok());
  EXPECT_EQ(DecodeSettings(back.data)->modulation_frequency_hz, 31'000'000u);
  const UsbResult out_of_range = transport.ControlOut(EncodeSetModulationFrequency(10), 500);
  EXPECT_EQ(out_of_range.status, UsbStatus::kStall) << out_of_range.error;
  EXPECT_EQ(device_.Model().settings.modulation_frequency_hz, 31'000'000u);  // unchanged
  ControlRequest unknown = EncodeStartStreaming();
  unknown.request = 0x7f;
  const UsbResult stalled = transport.ControlOut(unknown, 500);
  EXPECT_EQ(stalled.status, UsbStatus::kStall);
  EXPECT_NE(stalled.error.find("LIBUSB_ERROR_PIPE"), std::string::npos) << stalled.error;
  ControlRequest unknown_in = EncodeGetSettings();
  unknown_in.request = 0x7e;
  EXPECT_EQ(transport.ControlIn(unknown_in, 500).result.status, UsbStatus::kStall);
  // The device still answers after a stall.
  EXPECT_TRUE(transport.ControlIn(EncodeGetDeviceInfo(), 500).result.ok());
  transport.Close();
}

TEST_F(Dp200Umockdev, OpenSelectsByIdOrBusAddressAndNamesWhatIsMissing) {
  LibusbConfig by_address = TransportConfig();
  by_address.selector.bus = 1;
  by_address.selector.address = 2;
  LibusbTransport exact(by_address);
  ASSERT_TRUE(exact.Open().ok());
  exact.Close();

  LibusbConfig wrong_address = by_address;
  wrong_address.selector.address = 9;
  LibusbTransport nowhere(wrong_address);
  const UsbResult missing = nowhere.Open();
  EXPECT_EQ(missing.status, UsbStatus::kNotFound);
  EXPECT_NE(missing.error.find("1234:5678 at bus 1 address 9"), std::string::npos) << missing.error;

  LibusbConfig other_id = TransportConfig();
  other_id.selector.product_id = 0x0001;
  LibusbTransport other(other_id);
  EXPECT_EQ(other.Open().status, UsbStatus::kNotFound);
}

TEST_F(Dp200Umockdev, ControlTimeoutIsReportedAndTheDeviceRecovers) {
  LibusbTransport transport(TransportConfig());
  ASSERT_TRUE(transport.Open().ok());
  device_.SetControlSilent(true);
  const auto start = Clock::now();
  const ControlInResult silent = transport.ControlIn(EncodeGetDeviceInfo(), 200);
  const auto waited = Clock::now() - start;
  EXPECT_EQ(silent.result.status, UsbStatus::kTimeout);
  EXPECT_NE(silent.result.error.find("LIBUSB_ERROR_TIMEOUT"), std::string::npos)
      << silent.result.error;
  EXPECT_GE(waited, 190ms);
  EXPECT_LT(waited, 1500ms);
  EXPECT_EQ(device_.Discarded(), 1);  // libusb discarded the URB at the timeout
  device_.SetControlSilent(false);
  EXPECT_TRUE(transport.ControlIn(EncodeGetDeviceInfo(), 200).result.ok());
}

TEST_F(Dp200Umockdev, StreamsAt30FramesPerSecondWith4TransfersInFlight) {
  Opened rig = OpenSource(/*transfers=*/4);
  ASSERT_TRUE(rig.source);
  EXPECT_EQ(device_.Model().settings.modulation_frequency_hz, 24'000'000u);
  EXPECT_EQ(device_.Model().settings.shutter_time_us, 700u);
  EXPECT_EQ(device_.Model().settings.cmr_count, 2u);
  EXPECT_TRUE(device_.Model().streaming);
  const auto start = Clock::now();
  std::optional<uint32_t> previous;
  int frames = 0;
  uint64_t gaps = 0;  // frames the counters skipped
  while (Clock::now() - start < 1500ms) {
    SourceFrame frame = NextWithin(*rig.source);
    ASSERT_TRUE(frame.image) << frame.error;
    const uint32_t counter = rig.source->LastCounter();
    ExpectDeviceFrame(*frame.image, counter);
    if (previous) {
      ASSERT_GT(counter, *previous);
      gaps += counter - *previous - 1;
    }
    previous = counter;
    ++frames;
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  // 30 frames/s by the device's clock; a frame in progress at either end may be missed, and a
  // host starved by a loaded machine may lose one or two (the device overwrites a frame nobody
  // took: counted as a jump, never mixed).
  EXPECT_NEAR(frames / seconds, 30.0, 3.0) << frames << " frames in " << seconds << " s";
  EXPECT_LE(gaps, 3u);
  EXPECT_EQ(rig.source->Stats().assembler.dropped_frames, gaps);
  EXPECT_EQ(device_.MaxBulkInFlight(), 4);
  EXPECT_EQ(rig.transport->Stats().max_in_flight, 4);
  const Dp200SourceStats stats = rig.source->Stats();
  EXPECT_EQ(stats.assembler.crc_errors + stats.assembler.overrun, 0u);
}

TEST_F(Dp200Umockdev, BulkTimeoutsAreResubmittedAndTheStreamResumes) {
  Opened rig = OpenSource(/*transfers=*/4);
  ASSERT_TRUE(rig.source);
  ASSERT_TRUE(NextWithin(*rig.source).image);
  device_.SilenceFrames(700ms);  // transfers time out after 200 ms each
  const auto start = Clock::now();
  SourceFrame frame = NextWithin(*rig.source);
  while (frame.image && Clock::now() - start < 300ms)
    frame = NextWithin(*rig.source);  // queued ones
  ASSERT_TRUE(frame.image) << frame.error;
  EXPECT_GE(Clock::now() - start, 500ms);  // the next frame came only after the silence
  ExpectDeviceFrame(*frame.image, rig.source->LastCounter());
  const LibusbStats usb = rig.transport->Stats();
  EXPECT_GE(usb.transfer_errors, 4u);  // every buffer timed out at least once
  EXPECT_EQ(usb.disconnects, 0u);
  const Dp200SourceStats stats = rig.source->Stats();
  EXPECT_GE(stats.assembler.dropped_frames, 15u);  // ~20 frames never sent, seen as a jump
  EXPECT_GE(stats.assembler.transfer_errors, 4u);
}

TEST_F(Dp200Umockdev, AStalledBulkEndpointIsClearedAndTheStreamResumes) {
  Opened rig = OpenSource(/*transfers=*/4);
  ASSERT_TRUE(rig.source);
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(NextWithin(*rig.source).image);
  device_.HaltBulk();
  for (int i = 0; i < 200 && device_.ClearHalts() == 0; ++i) std::this_thread::sleep_for(5ms);
  EXPECT_EQ(device_.ClearHalts(), 1);
  for (int i = 0; i < 10; ++i) {
    SourceFrame frame = NextWithin(*rig.source);
    ASSERT_TRUE(frame.image) << frame.error;
    ExpectDeviceFrame(*frame.image, rig.source->LastCounter());
  }
  const LibusbStats usb = rig.transport->Stats();
  EXPECT_EQ(usb.halts_cleared, 1u);
  EXPECT_EQ(usb.disconnects, 0u);
  EXPECT_EQ(rig.transport->InFlight(), 4);  // every stalled transfer went back in
}

// Unplug mid-stream, replug 400 ms later: the transport finds the device again (by hot-plug, or
// by polling alone), the source reconfigures it and frames flow on.
void Dp200Umockdev::UnplugMidStreamThenReplug(bool use_hotplug) {
  Opened rig = OpenSource(/*transfers=*/4, use_hotplug);
  ASSERT_EQ(rig.transport->HasHotplug(), use_hotplug);
  ASSERT_TRUE(rig.source);
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(NextWithin(*rig.source).image);
  PullCable();
  for (int i = 0; i < 100 && rig.transport->Connected(); ++i) std::this_thread::sleep_for(10ms);
  EXPECT_FALSE(rig.transport->Connected());
  for (int i = 0; i < 100 && rig.transport->InFlight() > 0; ++i) std::this_thread::sleep_for(10ms);
  EXPECT_EQ(rig.transport->InFlight(), 0);  // every transfer came back (NO_DEVICE)
  EXPECT_EQ(rig.transport->ControlIn(EncodeGetDeviceInfo(), 200).result.status,
            UsbStatus::kNoDevice);
  std::thread replug([&] {
    std::this_thread::sleep_for(400ms);
    PlugIn();
  });
  // Next() drains what was queued before the unplug, then waits across it.
  const auto start = Clock::now();
  SourceFrame frame = NextWithin(*rig.source);
  while (frame.image && rig.source->LastCounter() > 5) frame = NextWithin(*rig.source);
  replug.join();
  ASSERT_TRUE(frame.image) << frame.error;
  EXPECT_GE(Clock::now() - start, 350ms);
  ExpectDeviceFrame(*frame.image, rig.source->LastCounter());
  EXPECT_GT(frame.image->t_capture_ns, 1'000'000'000 + 300'000'000);  // time ran on, not back
  const TestDp200 model = device_.Model();
  EXPECT_TRUE(model.streaming);
  EXPECT_EQ(model.settings.modulation_frequency_hz, 24'000'000u);  // sent again after reopen
  EXPECT_EQ(model.settings.cmr_count, 2u);
  const LibusbStats usb = rig.transport->Stats();
  EXPECT_EQ(usb.disconnects, 1u);
  EXPECT_EQ(usb.reconnects, 1u);
  // udev's remove and add reached libusb's hot-plug (or nothing did: found by polling)
  EXPECT_EQ(usb.hotplug_left, use_hotplug ? 1u : 0u);
  EXPECT_EQ(usb.hotplug_arrived, use_hotplug ? 1u : 0u);
  EXPECT_EQ(rig.source->Stats().restarts, 1u);
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(NextWithin(*rig.source).image);
}

TEST_F(Dp200Umockdev, UnplugMidStreamThenReplugResumes) {
  UnplugMidStreamThenReplug(/*use_hotplug=*/true);
}

TEST_F(Dp200Umockdev, UnplugThenReplugFoundByPollingWithoutHotplug) {
  UnplugMidStreamThenReplug(/*use_hotplug=*/false);
}

TEST_F(Dp200Umockdev, TeardownWithTransfersInFlight) {
  for (int round = 0; round < 5; ++round) {
    Opened rig = OpenSource(/*transfers=*/8);
    ASSERT_TRUE(rig.source);
    ASSERT_TRUE(NextWithin(*rig.source).image);
    for (int i = 0; i < 100 && device_.BulkInFlight() < 8; ++i) std::this_thread::sleep_for(1ms);
    EXPECT_GT(device_.BulkInFlight(), 0);
    const auto start = Clock::now();
    rig.source.reset();  // stop request, cancel all, drain every callback, free, close
    EXPECT_LT(Clock::now() - start, 1000ms);
    EXPECT_EQ(device_.BulkInFlight(), 0) << "round " << round;
    EXPECT_EQ(device_.Unreaped(), 0) << "round " << round;  // libusb reaped every discard
    EXPECT_FALSE(device_.Model().streaming);
  }
}

}  // namespace
}  // namespace sightline::agent::usb
