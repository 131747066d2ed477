#pragma once
// CRC-32C (Castagnoli), the checksum of frames on the wire and of the agent's spool records.
#include <cstddef>
#include <cstdint>

namespace sightline::wire {

// CRC of `size` bytes; pass a previous result as `crc` to continue over a second buffer.
uint32_t Crc32c(const void* data, size_t size, uint32_t crc = 0);

}  // namespace sightline::wire
