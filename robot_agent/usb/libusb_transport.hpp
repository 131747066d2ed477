#pragma once
// The real UsbTransport, over libusb-1.0. One owned event thread pumps libusb events (transfer
// completions, hot-plug) and does the connection housekeeping: on an unplug it lets every
// transfer come back, closes the handle, and reopens the device with backoff (on a hot-plug
// arrival at once, else by polling). Bulk IN streaming uses a pool of asynchronous transfers
// resubmitted from their completion callback; StopStreaming cancels them all and waits until
// every callback has run before anything is freed.
#include <libusb.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <shared_mutex>
#include <string>
#include <thread>
#include <vector>

#include "robot_agent/usb/usb_transport.hpp"

namespace sightline::agent::usb {

// Which device to open: the first one with VID:PID, or the one at bus/address (which must have
// VID:PID too). After an unplug the same selector finds it again.
struct DeviceSelector {
  uint16_t vendor_id = kDp200PlaceholderVendorId;
  uint16_t product_id = kDp200PlaceholderProductId;
  std::optional<int> bus;      // with `address`: open exactly this device
  std::optional<int> address;  // device address on `bus`
};

struct LibusbConfig {
  DeviceSelector selector;
  int interface_number = kDp200Interface;
  int event_timeout_ms = 100;      // event thread wakes at least this often (stop latency)
  int reconnect_initial_ms = 100;  // first reopen attempt after an unplug
  int reconnect_max_ms = 2000;     // backoff doubles up to this
  int arrival_delay_ms = 50;       // a just-arrived device is opened after this (drivers settle)
  bool use_hotplug = true;  // false: find a returning device by polling even where hot-plug works
  std::function<void(const std::string&)> log;  // one line per event; may be empty
};

struct LibusbDeleters {
  void operator()(libusb_context* ctx) const { libusb_exit(ctx); }
  void operator()(libusb_device_handle* handle) const { libusb_close(handle); }
  void operator()(libusb_transfer* transfer) const { libusb_free_transfer(transfer); }
};
using ContextPtr = std::unique_ptr<libusb_context, LibusbDeleters>;
using HandlePtr = std::unique_ptr<libusb_device_handle, LibusbDeleters>;
using TransferPtr = std::unique_ptr<libusb_transfer, LibusbDeleters>;

// libusb error code (negative) or transfer status (>= 0) -> our status.
UsbStatus StatusFromLibusbError(int rc);
UsbStatus StatusFromTransfer(libusb_transfer_status status);

struct LibusbStats {
  uint64_t transfers_completed = 0;  // bulk transfers completed (any status)
  uint64_t transfer_errors = 0;      // completed with a status other than COMPLETED/CANCELLED
  uint64_t resubmit_failures = 0;
  uint64_t disconnects = 0;
  uint64_t reconnects = 0;
  uint64_t hotplug_arrived = 0;  // hot-plug notifications for a matching device
  uint64_t hotplug_left = 0;
  uint64_t halts_cleared = 0;  // bulk endpoint stalls cleared (libusb_clear_halt)
  int max_in_flight = 0;       // most bulk transfers submitted at once
};

class LibusbTransport : public UsbTransport {
 public:
  explicit LibusbTransport(LibusbConfig config);
  ~LibusbTransport() override;
  LibusbTransport(const LibusbTransport&) = delete;
  LibusbTransport& operator=(const LibusbTransport&) = delete;

  void SetDeviceCallback(DeviceCallback callback) override;
  UsbResult Open() override;
  void Close() override;
  bool Connected() const override { return connected_; }
  UsbResult ControlOut(const ControlRequest& request, int timeout_ms) override;
  ControlInResult ControlIn(const ControlRequest& request, int timeout_ms) override;
  UsbResult StartStreaming(const StreamConfig& config, BufferCallback callback) override;
  void StopStreaming() override;

  LibusbStats Stats() const;
  bool HasHotplug() const { return hotplug_handle_.has_value(); }
  int InFlight() const;  // bulk transfers submitted and not yet called back

 private:
  struct Slot {
    LibusbTransport* owner = nullptr;
    TransferPtr transfer;
    std::vector<uint8_t> buffer;
    bool active = false;   // submitted, its callback has not run yet (guarded by stream_mutex_)
    bool stalled = false;  // came back with a STALL: resubmitted once the halt is cleared
  };
  enum class HotplugKind { kArrived, kLeft };
  struct HotplugNote {
    HotplugKind kind;
    libusb_device* device;  // compared by address only, never dereferenced later
  };

  static void LIBUSB_CALL OnTransfer(libusb_transfer* transfer);
  static int LIBUSB_CALL OnHotplug(libusb_context* ctx, libusb_device* device,
                                   libusb_hotplug_event event, void* user_data);
  void HandleCompletion(Slot* slot);
  void EventLoop();
  void Maintain();
  void ClearHalt();
  UsbResult TryOpen();
  void CloseHandle();
  void Emit(DeviceEvent event);
  void Log(const std::string& line) const;
  UsbResult Fail(const char* what, int rc) const;

  LibusbConfig config_;
  ContextPtr context_;
  std::optional<libusb_hotplug_callback_handle> hotplug_handle_;
  std::thread event_thread_;  // owned: joined by Close()
  std::atomic<bool> stop_{false};
  std::atomic<bool> connected_{false};
  std::atomic<bool> lost_{false};  // set from callbacks: the device went away

  mutable std::shared_mutex handle_mutex_;  // guards handle_: shared for I/O, unique to close
  HandlePtr handle_;
  libusb_device* device_ = nullptr;  // of handle_ (guarded by handle_mutex_)

  mutable std::mutex stream_mutex_;  // guards slots_ (active flags), callback_, counters below
  std::condition_variable stream_idle_;
  std::vector<std::unique_ptr<Slot>> slots_;
  BufferCallback callback_;
  StreamConfig stream_config_;
  bool streaming_ = false;  // resubmit completed transfers
  bool halted_ = false;     // the bulk endpoint stalled: the event thread clears it
  int in_flight_ = 0;
  LibusbStats stats_;

  std::mutex notes_mutex_;  // guards notes_ (filled by the hot-plug callback)
  std::vector<HotplugNote> notes_;

  std::mutex device_callback_mutex_;  // guards device_callback_
  DeviceCallback device_callback_;

  // Event thread only.
  bool reconnecting_ = false;
  bool device_seen_ = false;  // opened once: a reopen no longer needs the same address
  std::chrono::steady_clock::time_point next_attempt_;
  int backoff_ms_ = 0;
  std::string last_open_error_;
};

}  // namespace sightline::agent::usb
