#pragma once
// One record of the agent's spool segment files (docs/agent.md):
//   [u32 len][u32 crc32c][u64 epoch][u64 seq][payload: len bytes, a serialized v1.Frame]
// little-endian; the CRC-32C covers epoch, seq and payload, so a damaged header is caught too.
// Scanning a segment yields the longest valid prefix and says where and why it stopped.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace sightline::agent {

inline constexpr size_t kSpoolRecordHeaderBytes = 24;
// A record longer than this is damage, not data: the largest frame is about 10 MB raw.
inline constexpr uint32_t kMaxSpoolPayloadBytes = 64u << 20;
// A seq above this is damage: 2^62 frames outlast any robot, and the bound keeps seq + 1 and
// the gap arithmetic far from overflow.
inline constexpr uint64_t kMaxSpoolSeq = 1ull << 62;

// CRC-32C of the little-endian epoch and seq followed by the payload.
uint32_t SpoolRecordCrc(uint64_t epoch, uint64_t seq, std::string_view payload);

// The bytes of one record.
std::string EncodeSpoolRecord(uint64_t epoch, uint64_t seq, std::string_view payload);

// Where a record sits in its segment file.
struct SpoolRecordRef {
  uint64_t seq = 0;
  uint64_t offset = 0;  // of the header, bytes from the start of the file
  uint32_t payload_bytes = 0;
  uint64_t RecordBytes() const { return kSpoolRecordHeaderBytes + payload_bytes; }
};

struct SegmentScan {
  std::vector<SpoolRecordRef> records;  // the valid prefix, seq strictly increasing
  uint64_t valid_bytes = 0;             // length of that prefix
  uint64_t file_bytes = 0;              // length of the file
  std::string damage;  // empty when the whole file is valid; else what stopped the scan
  std::string error;   // the file could not be read at all
};

// Reads every record of the segment at `path` (one record in memory at a time), checking
// length, CRC, epoch == `expected_epoch` and increasing seq. Stops at the first bad record.
SegmentScan ScanSpoolSegment(const std::string& path, uint64_t expected_epoch);

// Reads the payload of `ref` from the open file `fd` and checks it against the CRC again (the
// disk may have changed since the scan). Empty error when `payload` is good.
std::string ReadSpoolRecord(int fd, uint64_t expected_epoch, const SpoolRecordRef& ref,
                            std::string* payload);

}  // namespace sightline::agent
