// The agent's spool segment reader: arbitrary bytes as a segment file (in memory), scanned by
// agent::ScanSpoolSegment for epoch 1. Checks: the valid prefix is made of back-to-back records
// from byte 0 with increasing seqs >= 1; damage is reported exactly when the prefix is not the
// whole file; every record yielded reads back through ReadSpoolRecord (CRC checked again) and
// re-encodes to exactly the bytes it was read from.
#include <cstring>

#include "fuzz/fuzz_support.hpp"
#include "robot_agent/spool_record.hpp"

using namespace sightline;

namespace {
constexpr uint64_t kEpoch = 1;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static fuzz::MemFile file("spool-segment");
  file.Write(data, size);
  const agent::SegmentScan scan = agent::ScanSpoolSegment(file.Path(), kEpoch);
  FUZZ_CHECK(scan.error.empty());
  FUZZ_CHECK(scan.file_bytes == size);
  FUZZ_CHECK(scan.valid_bytes <= scan.file_bytes);
  FUZZ_CHECK(scan.damage.empty() == (scan.valid_bytes == scan.file_bytes));

  const int fd = open(file.Path().c_str(), O_RDONLY | O_CLOEXEC);
  FUZZ_CHECK(fd >= 0);
  uint64_t offset = 0;
  uint64_t previous_seq = 0;
  std::string payload;
  for (const agent::SpoolRecordRef& ref : scan.records) {
    FUZZ_CHECK(ref.offset == offset);
    FUZZ_CHECK(ref.seq > previous_seq);
    FUZZ_CHECK(ref.payload_bytes <= agent::kMaxSpoolPayloadBytes);
    FUZZ_CHECK(ref.offset + ref.RecordBytes() <= size);
    FUZZ_CHECK(agent::ReadSpoolRecord(fd, kEpoch, ref, &payload).empty());
    FUZZ_CHECK(payload.size() == ref.payload_bytes);
    const std::string encoded = agent::EncodeSpoolRecord(kEpoch, ref.seq, payload);
    FUZZ_CHECK(encoded.size() == ref.RecordBytes());
    FUZZ_CHECK(std::memcmp(encoded.data(), data + ref.offset, encoded.size()) == 0);
    previous_seq = ref.seq;
    offset += ref.RecordBytes();
  }
  FUZZ_CHECK(offset == scan.valid_bytes);
  close(fd);
  return 0;
}
