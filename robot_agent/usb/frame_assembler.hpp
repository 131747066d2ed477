#pragma once
// Builds DP200 frames (dp200_protocol.hpp) from the stream of completed bulk IN transfers. A frame
// starts at the start of a transfer and ends at the end of one; it may span several. Damage of
// any kind (short, dropped, corrupt or oversize transfers) is counted and skipped: a frame is
// emitted only when its header, its size and its CRC-32C agree. Pure; not thread-safe (one owner,
// the transport's event thread).
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "robot_agent/usb/dp200_protocol.hpp"

namespace sightline::agent::usb {

struct AssemblerConfig {
  size_t max_payload_bytes = 1024 * 1024 * kBytesPerPixel;  // larger declared payloads: oversize
};

struct AssembledFrame {
  FrameHeader header;
  std::vector<uint8_t> payload;  // header.payload_size bytes of {u16 range, u16 intensity}
};

struct AssemblerStats {
  uint64_t frames = 0;           // emitted
  uint64_t transfers = 0;        // buffers seen (any status)
  uint64_t skipped_bytes = 0;    // bytes outside any frame (no header where one must start)
  uint64_t bad_headers = 0;      // a header whose sizes disagree
  uint64_t oversize = 0;         // declared payload above max_payload_bytes
  uint64_t truncated = 0;        // a frame cut short (short transfer, or a new header began)
  uint64_t overrun = 0;          // a frame's last transfer carried bytes beyond its payload
  uint64_t crc_errors = 0;       // header + payload CRC-32C mismatch
  uint64_t transfer_errors = 0;  // transfers that completed with an error status
  uint64_t dropped_frames = 0;   // counter jumps: frames the device sent that never arrived
};

class FrameAssembler {
 public:
  explicit FrameAssembler(AssemblerConfig config = {}) : config_(config) {}

  // One completed transfer: `data` is what arrived (actual length), `capacity` the buffer size
  // (a transfer shorter than its buffer ended the device's frame). Returns the frame it
  // completes, if any.
  std::optional<AssembledFrame> Push(std::span<const uint8_t> data, size_t capacity);
  // A transfer that failed (timeout, stall, overflow, ...): whatever frame was in progress is
  // incomplete and dropped.
  void PushError();
  // Forget the frame in progress and the last counter (streaming restarted, device replugged).
  void Reset();

  const AssemblerStats& Stats() const { return stats_; }

 private:
  void StartFrame(const FrameHeader& header, std::span<const uint8_t> transfer);
  std::optional<AssembledFrame> Finish();

  AssemblerConfig config_;
  AssemblerStats stats_;
  bool in_frame_ = false;
  std::vector<uint8_t> header_bytes_;  // of the frame in progress
  FrameHeader header_;
  std::vector<uint8_t> payload_;
  std::optional<uint32_t> last_counter_;
};

}  // namespace sightline::agent::usb
