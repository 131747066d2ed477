#pragma once
// The USB protocol our DP200 driver speaks (docs/dp200-usb.md). The DP200's real protocol was
// never published: this one is ours, invented and documented, and a real device's protocol
// replaces this module (and only this module). Pure code: identifiers, control request
// encode/decode and the frame header, no libusb.
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace sightline::agent::usb {

// Placeholder identifiers (pid.codes-style test pair, NOT a real Canesta id): configurable with
// --source usb:VID:PID.
inline constexpr uint16_t kDp200PlaceholderVendorId = 0x1234;
inline constexpr uint16_t kDp200PlaceholderProductId = 0x5678;
inline constexpr int kDp200Interface = 0;
inline constexpr uint8_t kDp200BulkInEndpoint = 0x81;
inline constexpr uint16_t kDp200ProtocolVersion = 1;

// bmRequestType of our vendor requests, addressed to the interface (wIndex = interface number).
inline constexpr uint8_t kVendorOut = 0x41;  // host-to-device | vendor | interface
inline constexpr uint8_t kVendorIn = 0xC1;   // device-to-host | vendor | interface

enum class Dp200Request : uint8_t {
  kSetModulationFrequency = 0x01,  // OUT, u32 Hz: the unambiguous range is c / (2 f)
  kSetShutterTime = 0x02,          // OUT, u32 us: exposure, moves the measurable window
  kSetCmrCount = 0x03,             // OUT, u32: ambient-light (common-mode reset) cancellations
  kStartStreaming = 0x10,          // OUT, no data: frames start on the bulk IN endpoint
  kStopStreaming = 0x11,           // OUT, no data
  kGetDeviceInfo = 0x20,           // IN, kDeviceInfoSize bytes (Dp200DeviceInfo)
  kGetSettings = 0x21,             // IN, kSettingsSize bytes (Dp200Settings)
};

// One control transfer's setup fields and its data stage.
struct ControlRequest {
  uint8_t request_type = kVendorOut;
  uint8_t request = 0;
  uint16_t value = 0;
  uint16_t index = kDp200Interface;
  std::vector<uint8_t> data;  // OUT: the payload; IN: empty (the length is `length`)
  uint16_t length = 0;        // wLength
};

// What the device reports about itself (kGetDeviceInfo).
struct Dp200DeviceInfo {
  uint16_t protocol_version = kDp200ProtocolVersion;
  uint16_t width = 64;  // pixels
  uint16_t height = 64;
  uint32_t fov_h_microrad = 0;  // full horizontal field of view, micro-radians
  uint32_t fov_v_microrad = 0;
  std::string serial;  // printable ASCII, at most kSerialLength characters
};
inline constexpr size_t kSerialLength = 16;
inline constexpr size_t kDeviceInfoSize = 2 + 2 + 2 + 2 + 4 + 4 + kSerialLength;  // 32

// The device's capture settings (set by the OUT requests, read back by kGetSettings).
struct Dp200Settings {
  uint32_t modulation_frequency_hz = 20'000'000;  // 20 MHz: unambiguous range 7.49 m
  uint32_t shutter_time_us = 1000;                // exposure
  uint32_t cmr_count = 1;                         // ambient-light cancellations per frame
};
inline constexpr size_t kSettingsSize = 12;
// Limits the device accepts; the driver validates against them before sending.
inline constexpr uint32_t kMinModulationFrequencyHz = 1'000'000;
inline constexpr uint32_t kMaxModulationFrequencyHz = 200'000'000;
inline constexpr uint32_t kMaxShutterTimeUs = 1'000'000;
inline constexpr uint32_t kMaxCmrCount = 64;

// Empty when the device accepts these settings, else what is out of range.
std::string ValidateSettings(const Dp200Settings& settings);
// c / (2 f), metres.
double UnambiguousRangeM(uint32_t modulation_frequency_hz);

// Host side: the control requests the driver sends.
ControlRequest EncodeSetModulationFrequency(uint32_t hz);
ControlRequest EncodeSetShutterTime(uint32_t us);
ControlRequest EncodeSetCmrCount(uint32_t count);
ControlRequest EncodeStartStreaming();
ControlRequest EncodeStopStreaming();
ControlRequest EncodeGetDeviceInfo();
ControlRequest EncodeGetSettings();
// The u32 argument of a set request's data stage; nullopt when it is not 4 bytes.
std::optional<uint32_t> DecodeU32Payload(std::span<const uint8_t> data);

// Device replies <-> bytes (the device side encodes, the driver decodes; nullopt when the size
// or a field is wrong: a serial that is not printable ASCII, a zero width).
std::vector<uint8_t> EncodeDeviceInfo(const Dp200DeviceInfo& info);
std::optional<Dp200DeviceInfo> DecodeDeviceInfo(std::span<const uint8_t> bytes);
std::vector<uint8_t> EncodeSettings(const Dp200Settings& settings);
std::optional<Dp200Settings> DecodeSettings(std::span<const uint8_t> bytes);

// Frame header, little-endian, at the start of every frame on the bulk IN endpoint; the
// payload follows, width*height pixels of {u16 range, u16 intensity}. A frame starts at the
// start of a transfer and ends with a short packet (or a zero-length one).
inline constexpr uint32_t kFrameMagic = 0x46325044;  // "DP2F"
inline constexpr size_t kFrameHeaderSize = 32;
inline constexpr size_t kBytesPerPixel = 4;
// Raw range: fraction of the unambiguous range, range = raw / 65536 * c / (2 f); this value
// means "no measurement" (too dark, saturated).
inline constexpr uint16_t kRawRangeInvalid = 0xFFFF;

struct FrameHeader {
  uint32_t counter = 0;       // +1 per frame since streaming started (wraps at 2^32)
  uint64_t timestamp_us = 0;  // device clock at exposure start, microseconds
  uint32_t payload_size = 0;  // bytes after the header: width * height * kBytesPerPixel
  uint16_t width = 0;
  uint16_t height = 0;
  uint32_t modulation_frequency_hz = 0;  // the setting this frame was measured with
  uint32_t crc32c = 0;                   // CRC-32C of header bytes 0..27 and the payload
};

enum class HeaderError { kNone, kTooShort, kBadMagic, kBadSize };

struct HeaderDecodeResult {
  FrameHeader header;
  HeaderError error = HeaderError::kNone;
  bool ok() const { return error == HeaderError::kNone; }
};

// Parses the first kFrameHeaderSize bytes. kBadSize when payload_size != width*height*4 or a
// dimension is 0. The CRC is checked separately (FrameCrc), once the payload is in.
HeaderDecodeResult DecodeFrameHeader(std::span<const uint8_t> bytes);
// CRC-32C over the header's first 28 bytes and the payload: what header.crc32c must be.
uint32_t FrameCrc(std::span<const uint8_t> header_bytes, std::span<const uint8_t> payload);
// Device side: header (crc32c and payload_size filled in) followed by `payload`.
std::vector<uint8_t> EncodeFrame(FrameHeader header, std::span<const uint8_t> payload);

}  // namespace sightline::agent::usb
