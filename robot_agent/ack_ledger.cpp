#include "robot_agent/ack_ledger.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace sightline::agent {

AckLedger::AckLedger(const std::string& path, std::string session, uint64_t epoch,
                     uint64_t acked_through)
    : path_(path), session_(std::move(session)), epoch_(epoch), through_(acked_through) {
  if (path_.empty()) return;
  fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd_ < 0) error_ = "--ack-ledger " + path_ + ": " + std::strerror(errno);
}

AckLedger::~AckLedger() {
  if (fd_ >= 0) ::close(fd_);
}

void AckLedger::Record(uint64_t committed_through) {
  if (fd_ < 0) return;
  std::lock_guard lock(mutex_);
  if (committed_through <= through_) return;
  std::string lines;
  const std::string prefix = session_ + " " + std::to_string(epoch_) + " ";
  for (uint64_t seq = through_ + 1; seq <= committed_through; ++seq)
    lines += prefix + std::to_string(seq) + "\n";
  through_ = committed_through;
  const char* p = lines.data();
  size_t left = lines.size();
  while (left > 0) {
    const ssize_t n = ::write(fd_, p, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;  // a test aid: a full disk here shows as missing lines, never a crash
    p += n;
    left -= static_cast<size_t>(n);
  }
}

}  // namespace sightline::agent
