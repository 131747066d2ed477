#pragma once
// An emulated DP200 for libusb under umockdev: the device records for the testbed and
// EmulatedDp200, which answers the usbfs ioctls libusb issues (SUBMITURB / REAPURBNDELAY /
// DISCARDURB ...) the way our protocol's device would: control requests, frames on bulk IN 0x81
// at a fixed rate, stalls, silence, unplug and replug (usb.md §3.6). Test code.
#include <errno.h>
#include <linux/ioctl.h>
#include <linux/usbdevice_fs.h>
#include <umockdev.h>

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstring>
#include <deque>
#include <functional>
#include <mutex>
#include <vector>

#include "robot_agent/usb/dp200_protocol.hpp"
#include "robot_agent/usb/usb_transport.hpp"
#include "tests/unit/agent/test_dp200_device.hpp"

namespace sightline::agent::usb::testing {

using EmuClock = std::chrono::steady_clock;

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
  // Makes the payload of the `index`-th frame the device sends (0, 1, ... over its whole life,
  // across replugs) at the modulation frequency the host set; empty: TestDp200's pattern.
  using PayloadFn =
      std::function<std::vector<uint8_t>(uint64_t index, uint32_t modulation_frequency_hz)>;
  struct Options {
    uint16_t width = 64;
    uint16_t height = 64;
    uint32_t fov_h_microrad = 960'000;
    uint32_t fov_v_microrad = 960'000;
    std::chrono::microseconds frame_period{33'333};  // 30 frames/s
    PayloadFn payload;
  };

  EmulatedDp200() : EmulatedDp200(Options{}) {}
  explicit EmulatedDp200(Options options) : options_(std::move(options)) {
    model_.info.width = options_.width;
    model_.info.height = options_.height;
    model_.info.fov_h_microrad = options_.fov_h_microrad;
    model_.info.fov_v_microrad = options_.fov_v_microrad;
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
    silent_until_ = EmuClock::now() + duration;
  }
  // The bulk IN endpoint halts: its URBs end with a STALL until the host clears the halt.
  void HaltBulk() {
    std::lock_guard lock(mutex_);
    bulk_halted_ = true;
  }
  int ClearHalts() const {
    std::lock_guard lock(mutex_);
    return clear_halts_;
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
      case USBDEVFS_CLEAR_HALT:
        if (!unplugged_) {
          bulk_halted_ = false;
          ++clear_halts_;
        }
        Complete(client, unplugged_ ? -1 : 0, unplugged_ ? ENODEV : 0);
        return TRUE;
      case USBDEVFS_CLAIMINTERFACE:
      case USBDEVFS_RELEASEINTERFACE:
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
      next_frame_ = EmuClock::now() + options_.frame_period;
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
    if (bulk_halted_) {
      for (auto it = in_flight_.begin(); it != in_flight_.end();) {
        if (!it->bulk) {
          ++it;
          continue;
        }
        it->urb()->status = -EPIPE;
        done_.push_back(*it);
        it = in_flight_.erase(it);
      }
    }
    if (unplugged_ || !model_.streaming) return;
    const EmuClock::time_point now = EmuClock::now();
    while (now >= next_frame_) {
      next_frame_ += options_.frame_period;
      const uint32_t counter = counter_++;
      if (now < silent_until_) continue;
      pending_ = MakeFrame(counter);  // an unsent remainder is lost: a counter jump
      pending_at_ = 0;
      zlp_due_ = false;
      ++frames_sent_;
    }
    while ((pending_at_ < pending_.size() || zlp_due_) && !pending_.empty()) {
      auto it = std::find_if(in_flight_.begin(), in_flight_.end(),
                             [&](const Urb& u) { return u.bulk && !bulk_halted_; });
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

  std::vector<uint8_t> MakeFrame(uint32_t counter) {
    if (!options_.payload) return model_.Frame(counter);
    FrameHeader h;
    h.counter = counter;
    h.timestamp_us = 1'000'000 + static_cast<uint64_t>(options_.frame_period.count()) * counter;
    h.width = model_.info.width;
    h.height = model_.info.height;
    h.modulation_frequency_hz = model_.settings.modulation_frequency_hz;
    return EncodeFrame(h, options_.payload(payload_index_++, h.modulation_frequency_hz));
  }

  Options options_;
  uint64_t payload_index_ = 0;  // frames made with options_.payload, over the device's life
  mutable std::mutex mutex_;    // guards everything below
  TestDp200 model_;
  std::deque<Urb> in_flight_;
  std::deque<Urb> done_;
  bool unplugged_ = false;
  bool control_silent_ = false;
  bool bulk_halted_ = false;
  int clear_halts_ = 0;
  EmuClock::time_point silent_until_{};
  EmuClock::time_point next_frame_{};
  uint32_t counter_ = 0;
  std::vector<uint8_t> pending_;  // the frame going out
  size_t pending_at_ = 0;
  bool zlp_due_ = false;
  int max_bulk_in_flight_ = 0;
  int discarded_ = 0;
  int frames_sent_ = 0;
};

// Attaches `device` to a fresh testbed: the PCI parent and root hub, then the sensor.
inline bool AddEmulatedDp200(UMockdevTestbed* testbed, UMockdevIoctlBase* handler,
                             EmulatedDp200* device, std::string* error) {
  g_signal_connect(handler, "handle-ioctl", G_CALLBACK(&EmulatedDp200::OnIoctl), device);
  GError* e = nullptr;
  // The handler is attached before the device appears (umockdev #173).
  if (!umockdev_testbed_add_from_string(testbed, kParentRecords, &e) ||
      !umockdev_testbed_attach_ioctl(testbed, kDevNode, handler, &e) ||
      !umockdev_testbed_add_from_string(testbed, kSensorRecord, &e)) {
    *error = e ? e->message : "umockdev testbed setup failed";
    if (e) g_error_free(e);
    return false;
  }
  return true;
}

// The cable pulled and plugged back in: udev's remove/add reach libusb's hot-plug.
inline void PullCable(UMockdevTestbed* testbed, EmulatedDp200* device) {
  device->Unplug();
  umockdev_testbed_uevent(testbed, kSysPath, "remove");
  umockdev_testbed_remove_device(testbed, kSysPath);
}
inline bool PlugIn(UMockdevTestbed* testbed, EmulatedDp200* device) {
  device->Replug();
  GError* e = nullptr;
  if (!umockdev_testbed_add_from_string(testbed, kSensorRecord, &e)) {
    if (e) g_error_free(e);
    return false;
  }
  umockdev_testbed_uevent(testbed, kSysPath, "add");
  return true;
}

}  // namespace sightline::agent::usb::testing
