#pragma once
// `--ack-ledger FILE`: the agent's record of what the server acknowledged, for the fault tests
// (docs/reliability-tests.md). Every frame a cumulative acknowledgement newly covers becomes one
// line "SESSION EPOCH SEQ", appended with one write(2) per acknowledgement, so the lines are in
// the kernel before the agent acts on the ack: a later kill -9 of agent or server cannot lose
// them. The checker demands that every seq listed is stored exactly once.
#include <cstdint>
#include <mutex>
#include <string>

namespace sightline::agent {

class AckLedger {
 public:
  // Appends to `path` (created when missing). An empty path makes a ledger that records nothing.
  // `acked_through` is what earlier runs already recorded (the spool's acknowledged position).
  AckLedger(const std::string& path, std::string session, uint64_t epoch, uint64_t acked_through);
  ~AckLedger();
  AckLedger(const AckLedger&) = delete;
  AckLedger& operator=(const AckLedger&) = delete;

  bool ok() const { return path_.empty() || fd_ >= 0; }
  const std::string& error() const { return error_; }
  // The server has committed every seq <= committed_through of this epoch.
  void Record(uint64_t committed_through);

 private:
  const std::string path_;
  const std::string session_;
  const uint64_t epoch_;
  std::mutex mutex_;  // guards through_ and the file's writes
  uint64_t through_;
  int fd_ = -1;
  std::string error_;
};

}  // namespace sightline::agent
