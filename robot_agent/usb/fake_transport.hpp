#pragma once
// An in-memory UsbTransport for unit tests: a programmable device behind it answers control
// requests, the test hands in bulk buffers (as the device would complete them) and unplugs or
// replugs it. Everything runs on the caller's thread: Deliver() runs the stream callback before
// it returns, Unplug()/Replug() the device callback. Thread-safe for one test thread plus the
// code under test.
#include <functional>
#include <mutex>
#include <vector>

#include "robot_agent/usb/usb_transport.hpp"

namespace sightline::agent::usb {

class FakeTransport : public UsbTransport {
 public:
  // The device: answers one control request (OUT: data ignored in the result; IN: the bytes).
  using ControlHandler = std::function<ControlInResult(const ControlRequest&)>;

  explicit FakeTransport(ControlHandler handler) : handler_(std::move(handler)) {}

  void SetDeviceCallback(DeviceCallback callback) override;
  UsbResult Open() override;
  void Close() override;
  bool Connected() const override;
  UsbResult ControlOut(const ControlRequest& request, int timeout_ms) override;
  ControlInResult ControlIn(const ControlRequest& request, int timeout_ms) override;
  UsbResult StartStreaming(const StreamConfig& config, BufferCallback callback) override;
  void StopStreaming() override;

  // Test side. Completes one bulk transfer with `data` (more than the transfer size: an
  // overflow, as libusb reports it). False when nothing is streaming (the buffer is lost).
  bool Deliver(std::span<const uint8_t> data, UsbStatus status = UsbStatus::kOk);
  // Splits `bytes` into transfers of the stream's transfer size, the last one short (a
  // zero-length one when the size divides evenly), and delivers them.
  bool DeliverFrame(std::span<const uint8_t> bytes);
  void Unplug();                  // streaming ends, controls fail with kNoDevice, kLeft
  void Replug();                  // kArrived
  void SetPresent(bool present);  // whether Open() finds a device

  std::vector<ControlRequest> Requests() const;  // every control request, in order
  bool Streaming() const;
  StreamConfig LastStreamConfig() const;
  int StreamsStarted() const;

 private:
  ControlHandler handler_;
  mutable std::mutex mutex_;  // guards everything below
  DeviceCallback device_callback_;
  BufferCallback buffer_callback_;
  StreamConfig stream_config_;
  std::vector<ControlRequest> requests_;
  bool present_ = true;
  bool open_ = false;
  bool connected_ = false;
  bool streaming_ = false;
  int streams_started_ = 0;
};

}  // namespace sightline::agent::usb
