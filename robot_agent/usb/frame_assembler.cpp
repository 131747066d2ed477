#include "robot_agent/usb/frame_assembler.hpp"

#include <algorithm>

namespace sightline::agent::usb {

std::optional<AssembledFrame> FrameAssembler::Push(std::span<const uint8_t> data, size_t capacity) {
  ++stats_.transfers;
  const bool short_transfer = data.size() < capacity;
  if (data.empty()) {
    // A zero-length packet ends the frame in progress (its size was a multiple of the buffer).
    if (in_frame_) {
      in_frame_ = false;
      ++stats_.truncated;  // complete frames end in the transfer that fills their payload
    }
    return std::nullopt;
  }
  const HeaderDecodeResult decoded = DecodeFrameHeader(data);
  if (decoded.error == HeaderError::kNone || decoded.error == HeaderError::kBadSize) {
    // A new frame starts here: one in progress was cut short (its tail never came).
    if (in_frame_) {
      in_frame_ = false;
      ++stats_.truncated;
    }
    if (!decoded.ok()) {
      ++stats_.bad_headers;
      return std::nullopt;
    }
    if (decoded.header.payload_size > config_.max_payload_bytes) {
      ++stats_.oversize;
      return std::nullopt;  // its continuation transfers have no header: skipped as such
    }
    StartFrame(decoded.header, data);
  } else if (in_frame_) {
    const size_t wanted = header_.payload_size - payload_.size();
    if (data.size() > wanted) {
      in_frame_ = false;
      ++stats_.overrun;
      return std::nullopt;
    }
    payload_.insert(payload_.end(), data.begin(), data.end());
  } else {
    stats_.skipped_bytes += data.size();
    return std::nullopt;
  }
  if (!in_frame_) return std::nullopt;
  if (payload_.size() == header_.payload_size) return Finish();
  if (short_transfer) {  // the device ended the frame before its payload was complete
    in_frame_ = false;
    ++stats_.truncated;
  }
  return std::nullopt;
}

void FrameAssembler::StartFrame(const FrameHeader& header, std::span<const uint8_t> transfer) {
  header_ = header;
  header_bytes_.assign(transfer.begin(), transfer.begin() + kFrameHeaderSize);
  const std::span<const uint8_t> rest = transfer.subspan(kFrameHeaderSize);
  if (rest.size() > header.payload_size) {
    ++stats_.overrun;
    return;
  }
  payload_.clear();
  payload_.reserve(header.payload_size);
  payload_.insert(payload_.end(), rest.begin(), rest.end());
  in_frame_ = true;
}

std::optional<AssembledFrame> FrameAssembler::Finish() {
  in_frame_ = false;
  if (FrameCrc(header_bytes_, payload_) != header_.crc32c) {
    ++stats_.crc_errors;
    return std::nullopt;
  }
  if (last_counter_) {
    const uint32_t step = header_.counter - *last_counter_;  // modulo 2^32
    // A counter that went back (or did not move) is a restarted device: not a loss.
    if (step >= 1 && step < (1u << 31)) stats_.dropped_frames += step - 1;
  }
  last_counter_ = header_.counter;
  ++stats_.frames;
  AssembledFrame frame;
  frame.header = header_;
  frame.payload = std::move(payload_);
  payload_ = {};
  return frame;
}

void FrameAssembler::PushError() {
  ++stats_.transfers;
  ++stats_.transfer_errors;
  if (in_frame_) {
    in_frame_ = false;
    ++stats_.truncated;
  }
}

void FrameAssembler::Reset() {
  in_frame_ = false;
  payload_.clear();
  last_counter_.reset();
}

}  // namespace sightline::agent::usb
