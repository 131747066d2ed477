#pragma once
// What the DP200 driver needs from USB, behind one interface: control transfers with a timeout,
// a stream of bulk IN transfers (N in flight, one callback per completed buffer) and device
// arrival/removal events. Two implementations: LibusbTransport (the real one) and FakeTransport
// (in memory, for unit tests). Errors are our own enum plus a message naming the libusb error.
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "robot_agent/usb/dp200_protocol.hpp"

namespace sightline::agent::usb {

enum class UsbStatus {
  kOk,
  kTimeout,    // no answer within the timeout
  kStall,      // the device refused the request (STALL / LIBUSB_ERROR_PIPE)
  kNoDevice,   // unplugged, or not open
  kOverflow,   // the device sent more than the buffer holds
  kCancelled,  // cancelled by us (stopping)
  kNotFound,   // no matching device to open
  kAccess,     // permission denied (udev rule missing?)
  kBusy,       // claimed by someone else
  kError,      // anything else
};
const char* UsbStatusName(UsbStatus status);

struct UsbResult {
  UsbStatus status = UsbStatus::kOk;
  std::string error;  // empty when ok; names the libusb error, e.g. "LIBUSB_ERROR_PIPE"
  bool ok() const { return status == UsbStatus::kOk; }
};

struct ControlInResult {
  UsbResult result;
  std::vector<uint8_t> data;  // what the device returned (at most the request's length)
};

struct StreamConfig {
  uint8_t endpoint = kDp200BulkInEndpoint;
  size_t transfer_size = 16 * 1024;  // bytes per bulk transfer buffer
  int transfers_in_flight = 8;       // buffers submitted at once (>= 1)
  int timeout_ms = 1000;             // per transfer; a timed-out transfer is resubmitted
};

// One completed bulk transfer, as the stream callback sees it.
struct TransferBuffer {
  UsbStatus status = UsbStatus::kOk;
  std::span<const uint8_t> data;  // actual length; valid only during the callback
  size_t capacity = 0;            // the buffer size it was submitted with
};

enum class DeviceEvent {
  kArrived,  // opened (or reopened after an unplug) and the interface claimed
  kLeft,     // gone: streaming ended, control calls return kNoDevice until kArrived
};

class UsbTransport {
 public:
  using BufferCallback = std::function<void(const TransferBuffer&)>;
  using DeviceCallback = std::function<void(DeviceEvent)>;

  virtual ~UsbTransport() = default;

  // Before Open(): called (from the transport's thread, never inside a libusb callback that
  // forbids I/O; it must only enqueue) on every arrival and removal.
  virtual void SetDeviceCallback(DeviceCallback callback) = 0;
  // Finds, opens and claims the device; afterwards the transport reconnects by itself after an
  // unplug. An error when no device is there at first.
  virtual UsbResult Open() = 0;
  // Stops streaming (if any), releases and closes. Idempotent.
  virtual void Close() = 0;
  virtual bool Connected() const = 0;

  // Control OUT: request.data is sent. Control IN: up to request.length bytes come back.
  virtual UsbResult ControlOut(const ControlRequest& request, int timeout_ms) = 0;
  virtual ControlInResult ControlIn(const ControlRequest& request, int timeout_ms) = 0;

  // Submits config.transfers_in_flight bulk IN transfers; each completed one is handed to
  // `callback` (on the transport's thread; it must not block) and resubmitted while streaming.
  // Streaming ends by StopStreaming() or when the device leaves.
  virtual UsbResult StartStreaming(const StreamConfig& config, BufferCallback callback) = 0;
  // Cancels every transfer and returns once all of their callbacks have run. Idempotent.
  virtual void StopStreaming() = 0;
};

}  // namespace sightline::agent::usb
