#include "robot_agent/usb/libusb_transport.hpp"

#include <algorithm>
#include <cstdio>

namespace sightline::agent::usb {
namespace {

using Clock = std::chrono::steady_clock;

std::string Hex4(uint16_t v) {
  char text[8];
  std::snprintf(text, sizeof text, "%04x", v);
  return text;
}

std::string SelectorText(const DeviceSelector& s) {
  std::string text = Hex4(s.vendor_id) + ":" + Hex4(s.product_id);
  if (s.bus && s.address)
    text += " at bus " + std::to_string(*s.bus) + " address " + std::to_string(*s.address);
  return text;
}

bool Resubmittable(UsbStatus status) {
  // libuvc's policy: a timeout or an overflow loses one buffer, not the stream.
  return status == UsbStatus::kOk || status == UsbStatus::kTimeout ||
         status == UsbStatus::kOverflow;
}

}  // namespace

UsbStatus StatusFromLibusbError(int rc) {
  switch (rc) {
    case LIBUSB_SUCCESS:
      return UsbStatus::kOk;
    case LIBUSB_ERROR_TIMEOUT:
      return UsbStatus::kTimeout;
    case LIBUSB_ERROR_PIPE:
      return UsbStatus::kStall;
    case LIBUSB_ERROR_NO_DEVICE:
      return UsbStatus::kNoDevice;
    case LIBUSB_ERROR_OVERFLOW:
      return UsbStatus::kOverflow;
    case LIBUSB_ERROR_NOT_FOUND:
      return UsbStatus::kNotFound;
    case LIBUSB_ERROR_ACCESS:
      return UsbStatus::kAccess;
    case LIBUSB_ERROR_BUSY:
      return UsbStatus::kBusy;
    default:
      return UsbStatus::kError;
  }
}

UsbStatus StatusFromTransfer(libusb_transfer_status status) {
  switch (status) {
    case LIBUSB_TRANSFER_COMPLETED:
      return UsbStatus::kOk;
    case LIBUSB_TRANSFER_TIMED_OUT:
      return UsbStatus::kTimeout;
    case LIBUSB_TRANSFER_STALL:
      return UsbStatus::kStall;
    case LIBUSB_TRANSFER_NO_DEVICE:
      return UsbStatus::kNoDevice;
    case LIBUSB_TRANSFER_OVERFLOW:
      return UsbStatus::kOverflow;
    case LIBUSB_TRANSFER_CANCELLED:
      return UsbStatus::kCancelled;
    case LIBUSB_TRANSFER_ERROR:
      return UsbStatus::kError;
  }
  return UsbStatus::kError;
}

LibusbTransport::LibusbTransport(LibusbConfig config) : config_(std::move(config)) {}

LibusbTransport::~LibusbTransport() { Close(); }

void LibusbTransport::Log(const std::string& line) const {
  if (config_.log) config_.log(line);
}

UsbResult LibusbTransport::Fail(const char* what, int rc) const {
  return {StatusFromLibusbError(rc), std::string(what) + ": " + libusb_error_name(rc)};
}

void LibusbTransport::SetDeviceCallback(DeviceCallback callback) {
  std::lock_guard lock(device_callback_mutex_);
  device_callback_ = std::move(callback);
}

UsbResult LibusbTransport::Open() {
  if (context_) return {UsbStatus::kBusy, "already open"};
  libusb_context* ctx = nullptr;
  if (const int rc = libusb_init(&ctx); rc != LIBUSB_SUCCESS) return Fail("libusb_init", rc);
  context_.reset(ctx);
  if (!config_.use_hotplug) {
    Log("hot-plug not used: polling for the device after an unplug");
  } else if (libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG)) {
    const bool exact = config_.selector.bus && config_.selector.address;
    libusb_hotplug_callback_handle handle = 0;
    const int rc = libusb_hotplug_register_callback(
        ctx,
        static_cast<libusb_hotplug_event>(LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED |
                                          LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT),
        LIBUSB_HOTPLUG_NO_FLAGS, exact ? LIBUSB_HOTPLUG_MATCH_ANY : config_.selector.vendor_id,
        exact ? LIBUSB_HOTPLUG_MATCH_ANY : config_.selector.product_id, LIBUSB_HOTPLUG_MATCH_ANY,
        &LibusbTransport::OnHotplug, this, &handle);
    if (rc == LIBUSB_SUCCESS)
      hotplug_handle_ = handle;
    else
      Log(std::string("hot-plug unavailable, polling instead: ") + libusb_error_name(rc));
  } else {
    Log("libusb has no hot-plug support here: polling for the device instead");
  }
  UsbResult opened = TryOpen();
  if (!opened.ok()) {
    if (hotplug_handle_) libusb_hotplug_deregister_callback(ctx, *hotplug_handle_);
    hotplug_handle_.reset();
    context_.reset();
    return opened;
  }
  stop_ = false;
  event_thread_ = std::thread([this] { EventLoop(); });
  return {};
}

UsbResult LibusbTransport::TryOpen() {
  libusb_device** list = nullptr;
  const ssize_t count = libusb_get_device_list(context_.get(), &list);
  if (count < 0) return Fail("libusb_get_device_list", static_cast<int>(count));
  const DeviceSelector& s = config_.selector;
  libusb_device* found = nullptr;
  for (ssize_t i = 0; i < count && !found; ++i) {
    libusb_device_descriptor descriptor{};
    if (libusb_get_device_descriptor(list[i], &descriptor) != LIBUSB_SUCCESS) continue;
    if (descriptor.idVendor != s.vendor_id || descriptor.idProduct != s.product_id) continue;
    if (s.bus && libusb_get_bus_number(list[i]) != *s.bus) continue;
    // The address changes on a replug: after the first open only the bus has to match.
    if (s.address && device_seen_ == false && libusb_get_device_address(list[i]) != *s.address)
      continue;
    found = list[i];
  }
  if (!found) {
    libusb_free_device_list(list, /*unref_devices=*/1);
    return {UsbStatus::kNotFound, "no USB device " + SelectorText(s)};
  }
  libusb_device_handle* raw = nullptr;
  const int open_rc = libusb_open(found, &raw);
  libusb_free_device_list(list, /*unref_devices=*/1);  // the handle keeps its device referenced
  if (open_rc != LIBUSB_SUCCESS) return Fail("libusb_open", open_rc);
  HandlePtr handle(raw);
  const int iface = config_.interface_number;
  const int active = libusb_kernel_driver_active(raw, iface);
  if (active == 1) {
    if (const int rc = libusb_detach_kernel_driver(raw, iface); rc != LIBUSB_SUCCESS)
      return Fail("libusb_detach_kernel_driver", rc);
    Log("detached the kernel driver bound to interface " + std::to_string(iface));
  } else if (active < 0 && active != LIBUSB_ERROR_NOT_SUPPORTED) {
    Log(std::string("libusb_kernel_driver_active: ") + libusb_error_name(active));
  }
  int claim_rc = libusb_claim_interface(raw, iface);
  for (int retry = 0; claim_rc == LIBUSB_ERROR_BUSY && retry < 3; ++retry) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    claim_rc = libusb_claim_interface(raw, iface);
  }
  if (claim_rc != LIBUSB_SUCCESS) return Fail("libusb_claim_interface", claim_rc);
  {
    std::unique_lock lock(handle_mutex_);
    device_ = libusb_get_device(raw);
    handle_ = std::move(handle);
  }
  device_seen_ = true;
  lost_ = false;
  connected_ = true;
  return {};
}

void LibusbTransport::CloseHandle() {
  std::unique_lock lock(handle_mutex_);
  if (!handle_) return;
  const int rc = libusb_release_interface(handle_.get(), config_.interface_number);
  if (rc != LIBUSB_SUCCESS && rc != LIBUSB_ERROR_NO_DEVICE && rc != LIBUSB_ERROR_NOT_FOUND)
    Log(std::string("libusb_release_interface: ") + libusb_error_name(rc));
  handle_.reset();
  device_ = nullptr;
}

void LibusbTransport::Close() {
  if (!context_) return;
  StopStreaming();
  stop_ = true;
  if (event_thread_.joinable()) event_thread_.join();
  if (hotplug_handle_) libusb_hotplug_deregister_callback(context_.get(), *hotplug_handle_);
  hotplug_handle_.reset();
  CloseHandle();
  connected_ = false;
  {
    std::lock_guard lock(stream_mutex_);
    slots_.clear();  // none in flight: StopStreaming drained them
  }
  context_.reset();
}

UsbResult LibusbTransport::ControlOut(const ControlRequest& request, int timeout_ms) {
  std::shared_lock lock(handle_mutex_);
  if (!handle_ || !connected_) return {UsbStatus::kNoDevice, "control OUT: the device is gone"};
  std::vector<uint8_t> data = request.data;  // libusb wants a mutable buffer
  const int rc = libusb_control_transfer(
      handle_.get(), request.request_type, request.request, request.value, request.index,
      data.data(), static_cast<uint16_t>(data.size()), static_cast<unsigned>(timeout_ms));
  if (rc == LIBUSB_ERROR_NO_DEVICE) lost_ = true;
  if (rc < 0) return Fail("control OUT", rc);
  if (static_cast<size_t>(rc) != data.size())
    return {UsbStatus::kError, "control OUT: " + std::to_string(rc) + " of " +
                                   std::to_string(data.size()) + " bytes sent"};
  return {};
}

ControlInResult LibusbTransport::ControlIn(const ControlRequest& request, int timeout_ms) {
  ControlInResult result;
  std::shared_lock lock(handle_mutex_);
  if (!handle_ || !connected_) {
    result.result = {UsbStatus::kNoDevice, "control IN: the device is gone"};
    return result;
  }
  result.data.resize(request.length);
  const int rc = libusb_control_transfer(handle_.get(), request.request_type, request.request,
                                         request.value, request.index, result.data.data(),
                                         request.length, static_cast<unsigned>(timeout_ms));
  if (rc == LIBUSB_ERROR_NO_DEVICE) lost_ = true;
  if (rc < 0) {
    result.result = Fail("control IN", rc);
    result.data.clear();
    return result;
  }
  result.data.resize(static_cast<size_t>(rc));
  return result;
}

UsbResult LibusbTransport::StartStreaming(const StreamConfig& config, BufferCallback callback) {
  if (config.transfers_in_flight < 1 || config.transfer_size == 0 ||
      config.transfer_size > (1u << 24))
    return {UsbStatus::kError, "stream: bad transfer count or size"};
  std::shared_lock handle_lock(handle_mutex_);
  if (!handle_ || !connected_) return {UsbStatus::kNoDevice, "stream: the device is gone"};
  std::lock_guard lock(stream_mutex_);
  if (streaming_ || in_flight_ > 0) return {UsbStatus::kBusy, "stream: already streaming"};
  slots_.clear();
  for (int i = 0; i < config.transfers_in_flight; ++i) {
    auto slot = std::make_unique<Slot>();
    slot->owner = this;
    slot->transfer.reset(libusb_alloc_transfer(0));
    if (!slot->transfer) {
      slots_.clear();
      return {UsbStatus::kError, "stream: libusb_alloc_transfer failed"};
    }
    slot->buffer.resize(config.transfer_size);
    libusb_fill_bulk_transfer(slot->transfer.get(), handle_.get(), config.endpoint,
                              slot->buffer.data(), static_cast<int>(slot->buffer.size()),
                              &LibusbTransport::OnTransfer, slot.get(),
                              static_cast<unsigned>(config.timeout_ms));
    slots_.push_back(std::move(slot));
  }
  stream_config_ = config;
  callback_ = std::move(callback);
  streaming_ = true;
  for (auto& slot : slots_) {
    const int rc = libusb_submit_transfer(slot->transfer.get());
    if (rc != LIBUSB_SUCCESS) {
      // What was submitted comes back through StopStreaming's drain; report the first failure.
      streaming_ = false;
      if (rc == LIBUSB_ERROR_NO_DEVICE) lost_ = true;
      for (auto& other : slots_)
        if (other->active) libusb_cancel_transfer(other->transfer.get());
      return Fail("stream: libusb_submit_transfer", rc);
    }
    slot->active = true;
    ++in_flight_;
  }
  stats_.max_in_flight = std::max(stats_.max_in_flight, in_flight_);
  return {};
}

void LibusbTransport::StopStreaming() {
  std::unique_lock lock(stream_mutex_);
  streaming_ = false;  // from here on no callback resubmits
  // Cancel, then wait until every callback has run (libfreenect's and libuvc's teardown). The
  // event thread runs the callbacks; a cancel that raced a callback is repeated.
  while (in_flight_ > 0) {
    for (auto& slot : slots_)
      if (slot->active) libusb_cancel_transfer(slot->transfer.get());
    stream_idle_.wait_for(lock, std::chrono::milliseconds(50), [&] { return in_flight_ == 0; });
  }
  slots_.clear();
  callback_ = nullptr;
}

void LIBUSB_CALL LibusbTransport::OnTransfer(libusb_transfer* transfer) {
  Slot* slot = static_cast<Slot*>(transfer->user_data);
  slot->owner->HandleCompletion(slot);
}

void LibusbTransport::HandleCompletion(Slot* slot) {
  libusb_transfer* t = slot->transfer.get();
  const UsbStatus status = StatusFromTransfer(t->status);
  TransferBuffer buffer;
  buffer.status = status;
  buffer.data = std::span<const uint8_t>(t->buffer, static_cast<size_t>(t->actual_length));
  buffer.capacity = static_cast<size_t>(t->length);
  bool streaming = false;
  {
    std::lock_guard lock(stream_mutex_);
    ++stats_.transfers_completed;
    if (status != UsbStatus::kOk && status != UsbStatus::kCancelled) ++stats_.transfer_errors;
    streaming = streaming_;
  }
  // callback_ is only replaced while nothing is in flight, so it is stable here.
  if (status != UsbStatus::kCancelled && callback_) callback_(buffer);
  // NO_DEVICE, a generic error, or a cancel we did not ask for: the device is gone.
  if (status == UsbStatus::kNoDevice || status == UsbStatus::kError ||
      (status == UsbStatus::kCancelled && streaming))
    lost_ = true;
  std::lock_guard lock(stream_mutex_);
  if (streaming_ && !lost_ && Resubmittable(status)) {
    const int rc = libusb_submit_transfer(t);
    if (rc == LIBUSB_SUCCESS) return;
    ++stats_.resubmit_failures;
    if (rc == LIBUSB_ERROR_NO_DEVICE) lost_ = true;
    Log(std::string("resubmitting a bulk transfer: ") + libusb_error_name(rc));
  } else if (status == UsbStatus::kStall && streaming_ && !lost_) {
    // libusb_clear_halt is synchronous: not from here. The event thread clears it and
    // resubmits (libuvc's policy for STALL, done outside the callback).
    slot->stalled = true;
    halted_ = true;
  }
  slot->active = false;
  --in_flight_;
  stream_idle_.notify_all();
}

int LIBUSB_CALL LibusbTransport::OnHotplug(libusb_context* /*ctx*/, libusb_device* device,
                                           libusb_hotplug_event event, void* user_data) {
  // Only note it: no I/O from inside event handling (libusb #299, #408).
  auto* self = static_cast<LibusbTransport*>(user_data);
  std::lock_guard lock(self->notes_mutex_);
  self->notes_.push_back(
      {event == LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED ? HotplugKind::kArrived : HotplugKind::kLeft,
       device});
  return 0;  // stay registered
}

void LibusbTransport::EventLoop() {
  while (!stop_) {
    timeval tv{0, config_.event_timeout_ms * 1000};
    const int rc = libusb_handle_events_timeout_completed(context_.get(), &tv, nullptr);
    if (rc != LIBUSB_SUCCESS && rc != LIBUSB_ERROR_INTERRUPTED) {
      Log(std::string("libusb_handle_events: ") + libusb_error_name(rc));
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    Maintain();
  }
}

void LibusbTransport::Emit(DeviceEvent event) {
  DeviceCallback callback;
  {
    std::lock_guard lock(device_callback_mutex_);
    callback = device_callback_;
  }
  if (callback) callback(event);
}

void LibusbTransport::Maintain() {
  const Clock::time_point now = Clock::now();
  std::vector<HotplugNote> notes;
  {
    std::lock_guard lock(notes_mutex_);
    notes.swap(notes_);
  }
  for (const HotplugNote& note : notes) {
    {
      std::lock_guard lock(stream_mutex_);
      ++(note.kind == HotplugKind::kLeft ? stats_.hotplug_left : stats_.hotplug_arrived);
    }
    if (note.kind == HotplugKind::kLeft) {
      std::shared_lock lock(handle_mutex_);
      if (device_ && note.device == device_) {
        lost_ = true;
        Log("hot-plug: the device left");
      }
    } else if (reconnecting_) {
      next_attempt_ =
          std::min(next_attempt_, now + std::chrono::milliseconds(config_.arrival_delay_ms));
    }
  }
  ClearHalt();
  if (lost_ && connected_) {
    connected_ = false;
    reconnecting_ = true;
    backoff_ms_ = config_.reconnect_initial_ms;
    next_attempt_ = now + std::chrono::milliseconds(backoff_ms_);
    last_open_error_.clear();
    {
      std::lock_guard lock(stream_mutex_);
      ++stats_.disconnects;
      streaming_ = false;
      for (auto& slot : slots_)
        if (slot->active) libusb_cancel_transfer(slot->transfer.get());
    }
    Log("device " + SelectorText(config_.selector) + " disconnected; reconnecting");
    Emit(DeviceEvent::kLeft);
  }
  if (!reconnecting_) return;
  {
    std::lock_guard lock(stream_mutex_);
    if (in_flight_ > 0) return;  // transfers still reference the old handle
  }
  CloseHandle();
  if (now < next_attempt_) return;
  const UsbResult opened = TryOpen();
  if (!opened.ok()) {
    if (opened.error != last_open_error_) Log("reopen: " + opened.error + " (retrying)");
    last_open_error_ = opened.error;
    backoff_ms_ = std::min(backoff_ms_ * 2, config_.reconnect_max_ms);
    next_attempt_ = now + std::chrono::milliseconds(backoff_ms_);
    return;
  }
  reconnecting_ = false;
  {
    std::lock_guard lock(stream_mutex_);
    ++stats_.reconnects;
  }
  Log("device " + SelectorText(config_.selector) + " reconnected");
  Emit(DeviceEvent::kArrived);
}

void LibusbTransport::ClearHalt() {
  uint8_t endpoint = 0;
  {
    std::lock_guard lock(stream_mutex_);
    if (!halted_ || !streaming_ || lost_) return;
    halted_ = false;
    endpoint = stream_config_.endpoint;
  }
  {
    std::shared_lock lock(handle_mutex_);
    if (!handle_) return;
    const int rc = libusb_clear_halt(handle_.get(), endpoint);
    if (rc == LIBUSB_ERROR_NO_DEVICE) lost_ = true;
    if (rc != LIBUSB_SUCCESS) {
      Log(std::string("bulk IN endpoint stalled; libusb_clear_halt: ") + libusb_error_name(rc));
      if (rc != LIBUSB_ERROR_NO_DEVICE) {
        std::lock_guard stream_lock(stream_mutex_);
        halted_ = true;  // try again on the next round
      }
      return;
    }
  }
  std::lock_guard lock(stream_mutex_);
  ++stats_.halts_cleared;
  Log("bulk IN endpoint stalled; halt cleared, stream resumed");
  for (auto& slot : slots_) {
    if (!slot->stalled || !streaming_) continue;
    slot->stalled = false;
    const int rc = libusb_submit_transfer(slot->transfer.get());
    if (rc != LIBUSB_SUCCESS) {
      ++stats_.resubmit_failures;
      if (rc == LIBUSB_ERROR_NO_DEVICE) lost_ = true;
      Log(std::string("resubmitting a bulk transfer: ") + libusb_error_name(rc));
      continue;
    }
    slot->active = true;
    ++in_flight_;
  }
}

LibusbStats LibusbTransport::Stats() const {
  std::lock_guard lock(stream_mutex_);
  return stats_;
}

int LibusbTransport::InFlight() const {
  std::lock_guard lock(stream_mutex_);
  return in_flight_;
}

}  // namespace sightline::agent::usb
