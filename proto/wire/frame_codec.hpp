#pragma once
// Range images <-> v1.Frame: float32 little-endian pixels, optionally zstd-compressed, with a
// CRC-32C over the decoded bytes. Decoding validates everything a peer could get wrong, so the
// server never registers a malformed frame and never allocates what a header merely claims.
#include <cstdint>
#include <string>

#include "core/camera_model.hpp"
#include "core/range_image.hpp"
#include "sightline/v1/ingest.pb.h"

namespace sightline::wire {

inline constexpr int kMaxFrameDimension = 4096;         // per side
inline constexpr int64_t kMaxFramePixels = 1280 * 960;  // 4x VGA; larger frames are refused

v1::Frame EncodeFrame(const core::RangeImage& image, uint64_t seq, bool compress = true);

// Why a frame was refused, with the status code the server answers.
struct FrameError {
  int code = 0;  // google.rpc.Code; 0 = OK
  std::string message;
  bool ok() const { return code == 0; }
};

// Decodes and checks a frame against the session's camera: size, encoding, payload lengths,
// checksum, values (range finite and >= 0, or NaN; intensity finite).
FrameError DecodeFrame(const v1::Frame& frame, const core::CameraModel& camera,
                       core::RangeImage* out);

// The CRC-32C a frame carries for these decoded pixel buffers.
uint32_t FrameChecksum(const core::RangeImage& image);

}  // namespace sightline::wire
