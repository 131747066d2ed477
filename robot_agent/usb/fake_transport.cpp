#include "robot_agent/usb/fake_transport.hpp"

#include <algorithm>

namespace sightline::agent::usb {
namespace {

UsbResult NoDevice() { return {UsbStatus::kNoDevice, "no device (fake)"}; }

}  // namespace

void FakeTransport::SetDeviceCallback(DeviceCallback callback) {
  std::lock_guard lock(mutex_);
  device_callback_ = std::move(callback);
}

UsbResult FakeTransport::Open() {
  std::lock_guard lock(mutex_);
  if (!present_) return {UsbStatus::kNotFound, "no matching device (fake)"};
  open_ = true;
  connected_ = true;
  return {};
}

void FakeTransport::Close() {
  std::lock_guard lock(mutex_);
  streaming_ = false;
  buffer_callback_ = nullptr;
  open_ = false;
  connected_ = false;
}

bool FakeTransport::Connected() const {
  std::lock_guard lock(mutex_);
  return connected_;
}

UsbResult FakeTransport::ControlOut(const ControlRequest& request, int /*timeout_ms*/) {
  std::lock_guard lock(mutex_);
  if (!connected_) return NoDevice();
  requests_.push_back(request);
  return handler_(request).result;
}

ControlInResult FakeTransport::ControlIn(const ControlRequest& request, int /*timeout_ms*/) {
  std::lock_guard lock(mutex_);
  if (!connected_) return {NoDevice(), {}};
  requests_.push_back(request);
  ControlInResult result = handler_(request);
  if (result.data.size() > request.length) result.data.resize(request.length);
  return result;
}

UsbResult FakeTransport::StartStreaming(const StreamConfig& config, BufferCallback callback) {
  std::lock_guard lock(mutex_);
  if (!connected_) return NoDevice();
  if (streaming_) return {UsbStatus::kBusy, "already streaming"};
  if (config.transfers_in_flight < 1 || config.transfer_size == 0)
    return {UsbStatus::kError, "bad stream config"};
  stream_config_ = config;
  buffer_callback_ = std::move(callback);
  streaming_ = true;
  ++streams_started_;
  return {};
}

void FakeTransport::StopStreaming() {
  std::lock_guard lock(mutex_);
  streaming_ = false;
  buffer_callback_ = nullptr;
}

bool FakeTransport::Deliver(std::span<const uint8_t> data, UsbStatus status) {
  BufferCallback callback;
  size_t capacity = 0;
  {
    std::lock_guard lock(mutex_);
    if (!streaming_) return false;
    callback = buffer_callback_;
    capacity = stream_config_.transfer_size;
  }
  TransferBuffer buffer;
  buffer.capacity = capacity;
  buffer.status = status;
  buffer.data = data.subspan(0, std::min(data.size(), capacity));
  if (data.size() > capacity) buffer.status = UsbStatus::kOverflow;
  callback(buffer);
  return true;
}

bool FakeTransport::DeliverFrame(std::span<const uint8_t> bytes) {
  size_t size = 0;
  {
    std::lock_guard lock(mutex_);
    if (!streaming_) return false;
    size = stream_config_.transfer_size;
  }
  size_t at = 0;
  while (bytes.size() - at >= size) {
    if (!Deliver(bytes.subspan(at, size))) return false;
    at += size;
  }
  return Deliver(bytes.subspan(at));  // short, or zero-length
}

void FakeTransport::Unplug() {
  DeviceCallback callback;
  {
    std::lock_guard lock(mutex_);
    present_ = false;
    if (!connected_) return;
    connected_ = false;
    streaming_ = false;
    buffer_callback_ = nullptr;
    callback = device_callback_;
  }
  if (callback) callback(DeviceEvent::kLeft);
}

void FakeTransport::Replug() {
  DeviceCallback callback;
  {
    std::lock_guard lock(mutex_);
    present_ = true;
    if (!open_ || connected_) return;
    connected_ = true;
    callback = device_callback_;
  }
  if (callback) callback(DeviceEvent::kArrived);
}

void FakeTransport::SetPresent(bool present) {
  std::lock_guard lock(mutex_);
  present_ = present;
}

std::vector<ControlRequest> FakeTransport::Requests() const {
  std::lock_guard lock(mutex_);
  return requests_;
}
bool FakeTransport::Streaming() const {
  std::lock_guard lock(mutex_);
  return streaming_;
}
StreamConfig FakeTransport::LastStreamConfig() const {
  std::lock_guard lock(mutex_);
  return stream_config_;
}
int FakeTransport::StreamsStarted() const {
  std::lock_guard lock(mutex_);
  return streams_started_;
}

}  // namespace sightline::agent::usb
