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
#include "tests/unit/agent/test_dp200_device.hpp"

namespace sightline::agent::usb {
namespace {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;
using testing::TestDp200;

constexpr const char* kSysPath = "/sys/devices/pci0000:00/0000:00:14.0/usb1/1-1";
constexpr const char* kDevNode = "/dev/bus/usb/001/002";
// Device descriptor (vendor class, placeholder VID:PID 1234:5678) + configuration with one
// interface: bulk IN 0x81 and bulk OUT 0x02, 512 bytes each (usb.md §3.3).
#define DP200_DESCRIPTORS                                                              \
  "12010002FF000040341278560001010203010902200001010080FA0904000002FF0000000705810200" \
  "020007050202000200"
constexpr const char* kSensorRecord =
    "P: /devices/pci0000:00/0000:00:14.0/usb1/1-1\n"
    "N: bus/usb/001/002=" DP200_DESCRIPTORS
    "\n"
    "E: BUSNUM=001\nE: DEVNAME=/dev/bus/usb/001/002\nE: DEVNUM=002\nE: DEVTYPE=usb_device\n"
    "E: DRIVER=usb\nE: ID_BUS=usb\nE: ID_MODEL_ID=5678\nE: ID_VENDOR_ID=1234\nE: MAJOR=189\n"
    "E: MINOR=1\nE: PRODUCT=1234/5678/100\nE: SUBSYSTEM=usb\nE: TYPE=255/0/0\n"
    "A: bConfigurationValue=1\\n\nA: bDeviceClass=ff\\n\nA: bDeviceProtocol=00\\n\n"
    "A: bDeviceSubClass=00\\n\nA: bMaxPacketSize0=64\\n\nA: bNumConfigurations=1\\n\n"
    "A: bNumInterfaces= 1\\n\nA: bcdDevice=0100\\n\nA: bmAttributes=80\\n\nA: busnum=1\\n\n"
    "H: descriptors=" DP200_DESCRIPTORS
    "\n"
    "A: dev=189:1\\n\nA: devnum=2\\n\nA: devpath=1\\n\nA: idProduct=5678\\n\n"
    "A: idVendor=1234\\n\nA: manufacturer=Sightline test\\n\n"
    "A: product=Emulated DP200\\n\nA: serial=EMU0001\\n\nA: speed=480\\n\n"
    "A: version= 2.00\\n\n";
constexpr const char* kParentRecords =
    "P: /devices/pci0000:00/0000:00:14.0/usb1\n"
    "N: bus/usb/001/001\n"
    "E: BUSNUM=001\nE: DEVNAME=/dev/bus/usb/001/001\nE: DEVNUM=001\nE: DEVTYPE=usb_device\n"
    "E: DRIVER=usb\nE: MAJOR=189\nE: MINOR=0\nE: PRODUCT=1d6b/2/606\nE: SUBSYSTEM=usb\n"
    "E: TYPE=9/0/1\n"
    "A: bConfigurationValue=1\\n\nA: bDeviceClass=09\\n\nA: bNumConfigurations=1\\n\n"
    "A: busnum=1\\n\n"
    "H: descriptors=12010002090001406B1D020006060302010109021900010100E0000904000001090000000"
    "705810304000C\n"
    "A: dev=189:0\\n\nA: devnum=1\\n\nA: devpath=0\\n\nA: idProduct=0002\\n\n"
    "A: idVendor=1d6b\\n\nA: speed=480\\n\nA: version= 2.00\\n\n"
    "\n"
    "P: /devices/pci0000:00/0000:00:14.0\n"
    "E: DRIVER=xhci_hcd\nE: PCI_CLASS=C0330\nE: SUBSYSTEM=pci\n"
    "A: class=0x0c0330\\n\nA: device=0x1234\\n\nA: vendor=0x8086\\n\n";

// The emulated sensor behind the usbfs ioctls. Its handler runs on umockdev's thread; the test
// thread flips its switches (silence, unplug) under the same mutex.
class EmulatedDp200 {
 public:
  EmulatedDp200() {
    model_.info.width = 64;
    model_.info.height = 64;
    model_.info.serial = "EMU0001";
  }
  ~EmulatedDp200() {
    std::lock_guard lock(mutex_);
    for (Urb& u : in_flight_) Release(u);
    for (Urb& u : done_) Release(u);
  }

  static gboolean OnIoctl(UMockdevIoctlBase*, UMockdevIoctlClient* client, gpointer self) {
    return static_cast<EmulatedDp200*>(self)->Handle(client);
  }

  // Control requests get no answer (the host's timeout must fire).
  void SetControlSilent(bool silent) {
    std::lock_guard lock(mutex_);
    control_silent_ = silent;
  }
  // The sensor sends no frames for `duration` (its frame counter runs on).
  void SilenceFrames(std::chrono::milliseconds duration) {
    std::lock_guard lock(mutex_);
    silent_until_ = Clock::now() + duration;
  }
  // The cable is pulled: URBs in flight end with ESHUTDOWN, every later ioctl with ENODEV.
  void Unplug() {
    std::lock_guard lock(mutex_);
    unplugged_ = true;
    for (Urb& u : in_flight_) {
      u.urb()->status = -ESHUTDOWN;
      done_.push_back(u);
    }
    in_flight_.clear();
  }
  // A fresh device on the same port: power-on settings, not streaming, counter from 0.
  void Replug() {
    std::lock_guard lock(mutex_);
    unplugged_ = false;
    model_.settings = {};
    model_.streaming = false;
    pending_.clear();
    counter_ = 0;
  }

  TestDp200 Model() const {
    std::lock_guard lock(mutex_);
    return model_;
  }
  int BulkInFlight() const {
    std::lock_guard lock(mutex_);
    int n = 0;
    for (const Urb& u : in_flight_) n += u.bulk ? 1 : 0;
    return n;
  }
  int MaxBulkInFlight() const {
    std::lock_guard lock(mutex_);
    return max_bulk_in_flight_;
  }
  int Discarded() const {
    std::lock_guard lock(mutex_);
    return discarded_;
  }
  int FramesSent() const {
    std::lock_guard lock(mutex_);
    return frames_sent_;
  }
  int Unreaped() const {
    std::lock_guard lock(mutex_);
    return static_cast<int>(in_flight_.size() + done_.size());
  }

 private:
  struct Urb {
    UMockdevIoctlData* data = nullptr;    // the client's struct usbdevfs_urb (local copy)
    UMockdevIoctlData* buffer = nullptr;  // its buffer (local copy)
    bool bulk = false;
    usbdevfs_urb* urb() const { return reinterpret_cast<usbdevfs_urb*>(data->data); }
  };
  static void Release(Urb& u) {
    g_object_unref(u.buffer);
    g_object_unref(u.data);
  }
  static void Complete(UMockdevIoctlClient* client, long result, int error) {
    umockdev_ioctl_client_complete(client, result, error);
  }

  gboolean Handle(UMockdevIoctlClient* client) {
    std::lock_guard lock(mutex_);
    const gulong request = umockdev_ioctl_client_get_request(client);
    UMockdevIoctlData* arg = umockdev_ioctl_client_get_arg(client);
    switch (request) {
      case USBDEVFS_GET_CAPABILITIES: {
        UMockdevIoctlData* caps = umockdev_ioctl_data_resolve(arg, 0, sizeof(guint32), nullptr);
        *reinterpret_cast<guint32*>(caps->data) =
            USBDEVFS_CAP_ZERO_PACKET | USBDEVFS_CAP_BULK_CONTINUATION |
            USBDEVFS_CAP_NO_PACKET_SIZE_LIM | USBDEVFS_CAP_REAP_AFTER_DISCONNECT;
        g_object_unref(caps);
        Complete(client, 0, 0);
        return TRUE;
      }
      case USBDEVFS_CLAIMINTERFACE:
      case USBDEVFS_RELEASEINTERFACE:
      case USBDEVFS_CLEAR_HALT:
      case USBDEVFS_RESETEP:
      case USBDEVFS_DISCONNECT_CLAIM:
        Complete(client, unplugged_ ? -1 : 0, unplugged_ ? ENODEV : 0);
        return TRUE;
      case USBDEVFS_GETDRIVER:
      case USBDEVFS_IOCTL:  // no kernel driver is bound to the interface
        Complete(client, -1, unplugged_ ? ENODEV : ENODATA);
        return TRUE;
      case USBDEVFS_SUBMITURB:
        return Submit(client, arg);
      case USBDEVFS_REAPURB:
      case USBDEVFS_REAPURBNDELAY:
        return Reap(client, arg);
      case USBDEVFS_DISCARDURB: {
        const gulong address = *reinterpret_cast<gulong*>(arg->data);
        for (auto it = in_flight_.begin(); it != in_flight_.end(); ++it) {
          if (it->data->client_addr != address) continue;
          it->urb()->status = -ENOENT;
          it->urb()->actual_length = 0;
          done_.push_back(*it);
          in_flight_.erase(it);
          ++discarded_;
          Complete(client, 0, 0);
          return TRUE;
        }
        Complete(client, -1, EINVAL);
        return TRUE;
      }
      default:
        Complete(client, -1, ENOTTY);
        return TRUE;
    }
  }

  gboolean Submit(UMockdevIoctlClient* client, UMockdevIoctlData* arg) {
    if (unplugged_) {
      Complete(client, -1, ENODEV);
      return TRUE;
    }
    Urb u;
    u.data = umockdev_ioctl_data_resolve(arg, 0, sizeof(usbdevfs_urb), nullptr);
    u.buffer = umockdev_ioctl_data_resolve(u.data, offsetof(usbdevfs_urb, buffer),
                                           static_cast<gsize>(u.urb()->buffer_length), nullptr);
    usbdevfs_urb* urb = u.urb();
    urb->actual_length = 0;
    urb->status = 0;
    if (urb->type == USBDEVFS_URB_TYPE_CONTROL) {
      if (!control_silent_) {
        AnswerControl(u);
        done_.push_back(u);
      } else {
        in_flight_.push_back(u);
      }
    } else if (urb->type == USBDEVFS_URB_TYPE_BULK && urb->endpoint == kDp200BulkInEndpoint) {
      u.bulk = true;
      in_flight_.push_back(u);
      max_bulk_in_flight_ = std::max(max_bulk_in_flight_, BulkInFlightLocked());
    } else {
      Release(u);
      Complete(client, -1, EINVAL);
      return TRUE;
    }
    Complete(client, 0, 0);
    return TRUE;
  }

  int BulkInFlightLocked() const {
    int n = 0;
    for (const Urb& u : in_flight_) n += u.bulk ? 1 : 0;
    return n;
  }

  void AnswerControl(Urb& u) {
    usbdevfs_urb* urb = u.urb();
    const uint8_t* setup = u.buffer->data;
    ControlRequest r;
    r.request_type = setup[0];
    r.request = setup[1];
    r.value = static_cast<uint16_t>(setup[2] | (setup[3] << 8));
    r.index = static_cast<uint16_t>(setup[4] | (setup[5] << 8));
    r.length = static_cast<uint16_t>(setup[6] | (setup[7] << 8));
    if (!(r.request_type & 0x80)) r.data.assign(setup + 8, setup + 8 + r.length);
    const bool was_streaming = model_.streaming;
    const ControlInResult answer = model_.Handle(r);
    if (!answer.result.ok()) {
      urb->status = -EPIPE;  // STALL
      return;
    }
    if (model_.streaming && !was_streaming) {
      counter_ = 0;
      next_frame_ = Clock::now() + kFramePeriod;
    }
    if (r.request_type & 0x80) {
      const size_t n = std::min<size_t>(answer.data.size(), r.length);
      std::memcpy(u.buffer->data + 8, answer.data.data(), n);
      urb->actual_length = static_cast<int>(n);
    } else {
      urb->actual_length = r.length;
    }
  }

  // The sensor's clock: frames fall due every 33 ms and go out through the bulk URBs in flight.
  void Produce() {
    if (unplugged_ || !model_.streaming) return;
    const Clock::time_point now = Clock::now();
    while (now >= next_frame_) {
      next_frame_ += kFramePeriod;
      const uint32_t counter = counter_++;
      if (now < silent_until_) continue;
      pending_ = model_.Frame(counter);  // an unsent remainder is lost: a counter jump
      pending_at_ = 0;
      zlp_due_ = false;
      ++frames_sent_;
    }
    while ((pending_at_ < pending_.size() || zlp_due_) && !pending_.empty()) {
      auto it =
          std::find_if(in_flight_.begin(), in_flight_.end(), [](const Urb& u) { return u.bulk; });
      if (it == in_flight_.end()) return;
      Urb u = *it;
      in_flight_.erase(it);
      const size_t capacity = static_cast<size_t>(u.urb()->buffer_length);
      const size_t n = std::min(capacity, pending_.size() - pending_at_);
      std::memcpy(u.buffer->data, pending_.data() + pending_at_, n);
      u.urb()->actual_length = static_cast<int>(n);
      u.urb()->status = 0;
      done_.push_back(u);
      pending_at_ += n;
      if (zlp_due_) {
        zlp_due_ = false;
        pending_.clear();
      } else if (pending_at_ == pending_.size()) {
        if (n == capacity)
          zlp_due_ = true;  // a frame filling its last buffer ends with a zero-length packet
        else
          pending_.clear();
      }
    }
  }

  gboolean Reap(UMockdevIoctlClient* client, UMockdevIoctlData* arg) {
    Produce();
    if (done_.empty()) {
      Complete(client, -1, unplugged_ ? ENODEV : EAGAIN);
      return TRUE;
    }
    Urb u = done_.front();
    done_.pop_front();
    UMockdevIoctlData* where = umockdev_ioctl_data_resolve(arg, 0, sizeof(gpointer), nullptr);
    umockdev_ioctl_data_set_ptr(where, 0, u.data);  // *arg = the client's URB; flushed below
    Complete(client, 0, 0);
    g_object_unref(where);
    Release(u);
    return TRUE;
  }

  static constexpr auto kFramePeriod = std::chrono::microseconds(33'333);
  mutable std::mutex mutex_;  // guards everything below
  TestDp200 model_;
  std::deque<Urb> in_flight_;
  std::deque<Urb> done_;
  bool unplugged_ = false;
  bool control_silent_ = false;
  Clock::time_point silent_until_{};
  Clock::time_point next_frame_{};
  uint32_t counter_ = 0;
  std::vector<uint8_t> pending_;  // the frame going out
  size_t pending_at_ = 0;
  bool zlp_due_ = false;
  int max_bulk_in_flight_ = 0;
  int discarded_ = 0;
  int frames_sent_ = 0;
};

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
    g_signal_connect(handler_, "handle-ioctl", G_CALLBACK(&EmulatedDp200::OnIoctl), &device_);
    GError* error = nullptr;
    ASSERT_TRUE(umockdev_testbed_add_from_string(testbed_, kParentRecords, &error));
    // The handler is attached before the device appears (umockdev #173).
    ASSERT_TRUE(umockdev_testbed_attach_ioctl(testbed_, kDevNode, handler_, &error))
        << (error ? error->message : "");
    ASSERT_TRUE(umockdev_testbed_add_from_string(testbed_, kSensorRecord, &error))
        << (error ? error->message : "");
  }
  void TearDown() override {
    if (testbed_) umockdev_testbed_detach_ioctl(testbed_, kDevNode, nullptr);
    if (handler_) g_object_unref(handler_);
    if (testbed_) g_object_unref(testbed_);
  }

  void PullCable() {
    device_.Unplug();
    umockdev_testbed_uevent(testbed_, kSysPath, "remove");
    umockdev_testbed_remove_device(testbed_, kSysPath);
  }
  void PlugIn() {
    device_.Replug();
    GError* error = nullptr;
    ASSERT_TRUE(umockdev_testbed_add_from_string(testbed_, kSensorRecord, &error));
    umockdev_testbed_uevent(testbed_, kSysPath, "add");
  }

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
  Opened OpenSource(int transfers) {
    auto transport = std::make_unique<LibusbTransport>(TransportConfig());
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
  // Counter of a frame the device made, from its capture time (1 s + 33.333 ms per frame).
  static uint32_t CounterOf(const core::RangeImage& image) {
    return static_cast<uint32_t>((image.t_capture_ns / 1000 - 1'000'000) / 33'333);
  }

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
    const uint32_t counter = CounterOf(*frame.image);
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
  ExpectDeviceFrame(*frame.image, CounterOf(*frame.image));
  const LibusbStats usb = rig.transport->Stats();
  EXPECT_GE(usb.transfer_errors, 4u);  // every buffer timed out at least once
  EXPECT_EQ(usb.disconnects, 0u);
  const Dp200SourceStats stats = rig.source->Stats();
  EXPECT_GE(stats.assembler.dropped_frames, 15u);  // ~20 frames never sent, seen as a jump
  EXPECT_GE(stats.assembler.transfer_errors, 4u);
}

TEST_F(Dp200Umockdev, UnplugMidStreamThenReplugResumes) {
  Opened rig = OpenSource(/*transfers=*/4);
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
  while (frame.image && CounterOf(*frame.image) > 5) frame = NextWithin(*rig.source);
  replug.join();
  ASSERT_TRUE(frame.image) << frame.error;
  EXPECT_GE(Clock::now() - start, 350ms);
  ExpectDeviceFrame(*frame.image, CounterOf(*frame.image));
  const TestDp200 model = device_.Model();
  EXPECT_TRUE(model.streaming);
  EXPECT_EQ(model.settings.modulation_frequency_hz, 24'000'000u);  // sent again after reopen
  EXPECT_EQ(model.settings.cmr_count, 2u);
  const LibusbStats usb = rig.transport->Stats();
  EXPECT_EQ(usb.disconnects, 1u);
  EXPECT_EQ(usb.reconnects, 1u);
  EXPECT_EQ(usb.hotplug_left, 1u);  // udev's remove and add reached libusb's hot-plug
  EXPECT_EQ(usb.hotplug_arrived, 1u);
  EXPECT_EQ(rig.source->Stats().restarts, 1u);
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(NextWithin(*rig.source).image);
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
