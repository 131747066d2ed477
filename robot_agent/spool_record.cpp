#include "robot_agent/spool_record.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <bit>
#include <cerrno>
#include <cstring>

#include "proto/wire/crc32c.hpp"

namespace sightline::agent {
namespace {

static_assert(std::endian::native == std::endian::little, "spool records are little-endian");

struct Header {
  uint32_t payload_bytes = 0;
  uint32_t crc = 0;
  uint64_t epoch = 0;
  uint64_t seq = 0;
};

Header ParseHeader(const char* bytes) {
  Header h;
  std::memcpy(&h.payload_bytes, bytes, 4);
  std::memcpy(&h.crc, bytes + 4, 4);
  std::memcpy(&h.epoch, bytes + 8, 8);
  std::memcpy(&h.seq, bytes + 16, 8);
  return h;
}

// Reads exactly `size` bytes at `offset`; false on a short read or an error.
bool ReadAt(int fd, uint64_t offset, char* out, size_t size) {
  size_t done = 0;
  while (done < size) {
    const ssize_t n = pread(fd, out + done, size - done, static_cast<off_t>(offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<size_t>(n);
  }
  return true;
}

}  // namespace

uint32_t SpoolRecordCrc(uint64_t epoch, uint64_t seq, std::string_view payload) {
  char key[16];
  std::memcpy(key, &epoch, 8);
  std::memcpy(key + 8, &seq, 8);
  return wire::Crc32c(payload.data(), payload.size(), wire::Crc32c(key, sizeof key));
}

std::string EncodeSpoolRecord(uint64_t epoch, uint64_t seq, std::string_view payload) {
  std::string out(kSpoolRecordHeaderBytes + payload.size(), '\0');
  const uint32_t length = static_cast<uint32_t>(payload.size());
  const uint32_t crc = SpoolRecordCrc(epoch, seq, payload);
  std::memcpy(out.data(), &length, 4);
  std::memcpy(out.data() + 4, &crc, 4);
  std::memcpy(out.data() + 8, &epoch, 8);
  std::memcpy(out.data() + 16, &seq, 8);
  std::memcpy(out.data() + kSpoolRecordHeaderBytes, payload.data(), payload.size());
  return out;
}

SegmentScan ScanSpoolSegment(const std::string& path, uint64_t expected_epoch) {
  SegmentScan scan;
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    scan.error = path + ": " + std::strerror(errno);
    return scan;
  }
  const off_t end = lseek(fd, 0, SEEK_END);
  if (end < 0) {
    scan.error = path + ": " + std::strerror(errno);
    close(fd);
    return scan;
  }
  scan.file_bytes = static_cast<uint64_t>(end);
  std::string payload;
  uint64_t offset = 0;
  uint64_t previous_seq = 0;
  while (offset < scan.file_bytes) {
    const uint64_t left = scan.file_bytes - offset;
    const std::string at = " at byte " + std::to_string(offset);
    if (left < kSpoolRecordHeaderBytes) {
      scan.damage = "torn record header" + at + " (" + std::to_string(left) + " bytes)";
      break;
    }
    char header_bytes[kSpoolRecordHeaderBytes];
    if (!ReadAt(fd, offset, header_bytes, sizeof header_bytes)) {
      scan.damage = "unreadable record header" + at;
      break;
    }
    const Header h = ParseHeader(header_bytes);
    if (h.payload_bytes > kMaxSpoolPayloadBytes) {
      scan.damage = "record length " + std::to_string(h.payload_bytes) + " is absurd" + at;
      break;
    }
    if (h.payload_bytes > left - kSpoolRecordHeaderBytes) {
      scan.damage = "torn record" + at + " (" + std::to_string(h.payload_bytes) +
                    " payload bytes declared, " + std::to_string(left - kSpoolRecordHeaderBytes) +
                    " present)";
      break;
    }
    payload.resize(h.payload_bytes);
    if (!ReadAt(fd, offset + kSpoolRecordHeaderBytes, payload.data(), payload.size())) {
      scan.damage = "unreadable record payload" + at;
      break;
    }
    if (SpoolRecordCrc(h.epoch, h.seq, payload) != h.crc) {
      scan.damage = "CRC mismatch" + at;
      break;
    }
    if (h.epoch != expected_epoch) {
      scan.damage = "record of epoch " + std::to_string(h.epoch) + at + ", the spool's is " +
                    std::to_string(expected_epoch);
      break;
    }
    if (h.seq == 0 || h.seq <= previous_seq || h.seq > kMaxSpoolSeq) {
      scan.damage = "seq " + std::to_string(h.seq) + " after " + std::to_string(previous_seq) + at;
      break;
    }
    scan.records.push_back({h.seq, offset, h.payload_bytes});
    previous_seq = h.seq;
    offset += kSpoolRecordHeaderBytes + h.payload_bytes;
    scan.valid_bytes = offset;
  }
  close(fd);
  return scan;
}

std::string ReadSpoolRecord(int fd, uint64_t expected_epoch, const SpoolRecordRef& ref,
                            std::string* payload) {
  char header_bytes[kSpoolRecordHeaderBytes];
  if (!ReadAt(fd, ref.offset, header_bytes, sizeof header_bytes))
    return "unreadable record header at byte " + std::to_string(ref.offset);
  const Header h = ParseHeader(header_bytes);
  if (h.payload_bytes != ref.payload_bytes || h.seq != ref.seq || h.epoch != expected_epoch)
    return "record header at byte " + std::to_string(ref.offset) + " changed since it was written";
  payload->resize(h.payload_bytes);
  if (!ReadAt(fd, ref.offset + kSpoolRecordHeaderBytes, payload->data(), payload->size()))
    return "unreadable record payload at byte " + std::to_string(ref.offset);
  if (SpoolRecordCrc(h.epoch, h.seq, *payload) != h.crc)
    return "CRC mismatch at byte " + std::to_string(ref.offset);
  return "";
}

}  // namespace sightline::agent
