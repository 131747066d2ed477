#include "robot_agent/spool.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <utility>

namespace sightline::agent {
namespace {

namespace fs = std::filesystem;

constexpr char kStateMagic[] = "sightline-agent-spool 1";
constexpr char kStateFile[] = "state";
constexpr char kLockFile[] = "lock";
constexpr uint64_t kMinSegmentBytes = 4096;

std::string Errno() { return std::strerror(errno); }

std::string SegmentName(uint64_t first_seq) {
  char name[48];
  std::snprintf(name, sizeof name, "seg-%020" PRIu64 ".log", first_seq);
  return name;
}

bool IsSegmentName(const std::string& name) {
  return name.size() == 4 + 20 + 4 && name.rfind("seg-", 0) == 0 &&
         name.compare(name.size() - 4, 4, ".log") == 0;
}

bool WriteAll(int fd, const char* data, size_t size, uint64_t offset) {
  size_t done = 0;
  while (done < size) {
    const ssize_t n = pwrite(fd, data + done, size - done, static_cast<off_t>(offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<size_t>(n);
  }
  return true;
}

std::string SyncDirectory(const std::string& dir) {
  const int fd = open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return dir + ": " + Errno();
  const int rc = fsync(fd);
  const std::string error = rc == 0 ? "" : dir + ": fsync: " + Errno();
  close(fd);
  return error;
}

struct State {
  std::string session;
  std::string source;
  uint64_t epoch = 0;
  uint64_t next_seq = 1;
  uint64_t acked_through = 0;
  std::vector<SpoolGap> gaps;
};

// A seq of the state file: decimal digits only, at most `limit` (a sign, a suffix or a huge
// value is damage, not a number to wrap around).
bool ParseSeq(std::istringstream& in, uint64_t* seq, uint64_t limit = kMaxSpoolSeq) {
  std::string digits;
  if (!(in >> digits) || digits.size() > 19 ||
      digits.find_first_not_of("0123456789") != std::string::npos)
    return false;
  *seq = std::stoull(digits);
  return *seq <= limit;
}

// Parses the state file; empty error on success.
std::string ParseState(const std::string& path, State* state) {
  std::ifstream in(path);
  if (!in) return path + ": cannot read";
  std::string line;
  if (!std::getline(in, line) || line != kStateMagic)
    return path + ": not a spool state file (first line is not '" + kStateMagic + "')";
  int line_number = 1;
  while (std::getline(in, line)) {
    ++line_number;
    const size_t space = line.find(' ');
    const std::string key = line.substr(0, space);
    const std::string value = space == std::string::npos ? "" : line.substr(space + 1);
    std::istringstream numbers(value);
    const auto bad = [&] {
      return path + ":" + std::to_string(line_number) + ": bad '" + key + "'";
    };
    if (key == "session") {
      state->session = value;
    } else if (key == "source") {
      state->source = value;
    } else if (key == "epoch") {
      if (!(numbers >> state->epoch) || state->epoch == 0) return bad();
    } else if (key == "next_seq") {
      if (!ParseSeq(numbers, &state->next_seq, kMaxSpoolSeq + 1) || state->next_seq == 0)
        return bad();
    } else if (key == "acked_through") {
      if (!ParseSeq(numbers, &state->acked_through)) return bad();
    } else if (key == "gap") {
      SpoolGap gap;
      if (!ParseSeq(numbers, &gap.from_seq) || !ParseSeq(numbers, &gap.to_seq) ||
          gap.from_seq == 0 || gap.to_seq < gap.from_seq)
        return bad();
      state->gaps.push_back(gap);
    } else if (!key.empty()) {
      return path + ":" + std::to_string(line_number) + ": unknown key '" + key + "'";
    }
  }
  if (state->epoch == 0) return path + ": no epoch";
  return "";
}

}  // namespace

struct Spool::File {
  int fd = -1;
  explicit File(int descriptor) : fd(descriptor) {}
  ~File() {
    if (fd >= 0) close(fd);
  }
  File(const File&) = delete;
  File& operator=(const File&) = delete;
};

Spool::Spool(SpoolConfig config) : config_(std::move(config)) {
  segment_max_bytes_ =
      std::max(kMinSegmentBytes, std::min(config_.segment_max_bytes, config_.max_bytes / 4));
}

Spool::~Spool() { Close(); }

void Spool::Log(const std::string& message) const {
  if (config_.log) config_.log("spool " + config_.dir + ": " + message);
}

SpoolOpenResult Spool::Open(const SpoolConfig& config) {
  SpoolOpenResult result;
  if (config.dir.empty()) {
    result.error = "spool: no directory given";
    return result;
  }
  std::error_code ec;
  fs::create_directories(config.dir, ec);
  if (ec) {
    result.error = config.dir + ": cannot create the spool directory: " + ec.message();
    return result;
  }
  std::unique_ptr<Spool> spool(new Spool(config));
  const std::string lock_path = (fs::path(config.dir) / kLockFile).string();
  spool->lock_fd_ = open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (spool->lock_fd_ < 0) {
    result.error = lock_path + ": " + Errno();
    return result;
  }
  if (flock(spool->lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    result.error = config.dir + ": the spool is in use by another agent";
    return result;
  }
  const std::string error = spool->Recover();
  if (!error.empty()) {
    result.error = error;
    return result;
  }
  result.spool = std::move(spool);
  return result;
}

std::string Spool::Recover() {
  std::lock_guard lock(mutex_);
  const std::string state_path = (fs::path(config_.dir) / kStateFile).string();
  std::vector<std::string> segment_names;
  std::error_code ec;
  for (const fs::directory_entry& entry : fs::directory_iterator(config_.dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (IsSegmentName(name)) segment_names.push_back(name);
  }
  if (ec) return config_.dir + ": " + ec.message();
  std::sort(segment_names.begin(), segment_names.end());  // zero-padded: name order = seq order

  State state;
  if (fs::exists(state_path)) {
    const std::string error = ParseState(state_path, &state);
    if (!error.empty()) return error;
    if (state.session != config_.session)
      return config_.dir + ": the spool belongs to session '" + state.session + "', not '" +
             config_.session + "' (use another --spool)";
    if (state.source != config_.source)
      return config_.dir + ": the spool's frames come from --source " + state.source + ", not " +
             config_.source + " (use another --spool or --session)";
  } else {
    if (!segment_names.empty())
      return config_.dir + ": segment files but no state file; move them away to start afresh";
    state.session = config_.session;
    state.source = config_.source;
    state.epoch = static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                            std::chrono::system_clock::now().time_since_epoch())
                                            .count());
  }
  epoch_ = state.epoch;
  acked_through_ = state.acked_through;
  next_seq_ = std::max(state.next_seq, acked_through_ + 1);
  for (const SpoolGap& gap : state.gaps)
    if (gap.to_seq > acked_through_)
      AddGapLocked(std::max(gap.from_seq, acked_through_ + 1), gap.to_seq);

  uint64_t last_seq = acked_through_;  // the newest seq seen in a segment or gap so far
  for (const std::string& name : segment_names) {
    const std::string path = (fs::path(config_.dir) / name).string();
    const SegmentScan scan = ScanSpoolSegment(path, epoch_);
    if (!scan.error.empty()) return scan.error;
    uint64_t keep_bytes = scan.valid_bytes;
    if (!scan.damage.empty()) {
      Log(name + ": " + scan.damage + "; truncated to the " + std::to_string(scan.records.size()) +
          " valid records (" + std::to_string(scan.valid_bytes) + " of " +
          std::to_string(scan.file_bytes) + " bytes)");
      if (truncate(path.c_str(), static_cast<off_t>(keep_bytes)) != 0)
        return path + ": truncate: " + Errno();
    }
    Segment segment;
    segment.path = path;
    segment.bytes = keep_bytes;
    for (const SpoolRecordRef& ref : scan.records) {
      if (ref.seq <= acked_through_) continue;  // acked before the agent stopped
      if (ref.seq <= last_seq) {
        Log(name + ": seq " + std::to_string(ref.seq) + " repeats an older one; ignored");
        continue;
      }
      segment.records.push_back(ref);
      last_seq = ref.seq;
    }
    if (segment.records.empty()) {
      if (unlink(path.c_str()) != 0) return path + ": unlink: " + Errno();
      continue;
    }
    const int fd = open(path.c_str(), O_RDWR | O_CLOEXEC);
    if (fd < 0) return path + ": " + Errno();
    segment.file = std::make_shared<File>(fd);
    // A killed agent's last writes may still be in the page cache only: make them durable
    // before they are offered to the uplink.
    if (fsync(fd) != 0) return path + ": fsync: " + Errno();
    total_bytes_ += segment.bytes;
    segments_.push_back(std::move(segment));
  }
  for (const SpoolGap& gap : gaps_) last_seq = std::max(last_seq, gap.to_seq);

  // Holes inside the sequence (damage in a middle segment, or frames the state file counted that
  // are gone): frames that were spooled and lost. They become explicit gaps, never a silent jump
  // in seq. A torn tail is no hole: its frame was never fsync'ed, so never sent, and its seq is
  // given to the next frame.
  std::vector<SpoolGap> held;  // every frame and gap still held, as seq ranges
  for (const Segment& segment : segments_)
    for (const SpoolRecordRef& ref : segment.records) held.push_back({ref.seq, ref.seq});
  held.insert(held.end(), gaps_.begin(), gaps_.end());
  held.push_back({state.next_seq, state.next_seq});  // everything before it was appended
  std::sort(held.begin(), held.end(),
            [](const SpoolGap& a, const SpoolGap& b) { return a.from_seq < b.from_seq; });
  uint64_t expected = acked_through_ + 1;
  for (const SpoolGap& range : held) {
    if (range.from_seq > expected) {
      Log("frames " + std::to_string(expected) + ".." + std::to_string(range.from_seq - 1) +
          " were lost to damage; they will be sent as a gap");
      AddGapLocked(expected, range.from_seq - 1);
    }
    expected = std::max(expected, range.to_seq + 1);
  }
  next_seq_ = std::max(next_seq_, last_seq + 1);
  durable_through_ = next_seq_ - 1;
  back_is_active_ = !segments_.empty() && segments_.back().bytes < segment_max_bytes_;
  const std::string error = WriteStateLocked();
  if (!error.empty()) return error;
  return "";
}

std::string Spool::WriteStateLocked() {
  std::string text = std::string(kStateMagic) + "\n";
  text += "session " + config_.session + "\n";
  text += "source " + config_.source + "\n";
  text += "epoch " + std::to_string(epoch_) + "\n";
  text += "next_seq " + std::to_string(next_seq_) + "\n";
  text += "acked_through " + std::to_string(acked_through_) + "\n";
  for (const SpoolGap& gap : gaps_)
    text += "gap " + std::to_string(gap.from_seq) + " " + std::to_string(gap.to_seq) + "\n";
  const std::string path = (fs::path(config_.dir) / kStateFile).string();
  const std::string tmp = path + ".tmp";
  const int fd = open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return tmp + ": " + Errno();
  const bool written = WriteAll(fd, text.data(), text.size(), 0) && fsync(fd) == 0;
  const std::string write_error = written ? "" : tmp + ": write: " + Errno();
  close(fd);
  if (!write_error.empty()) return write_error;
  if (rename(tmp.c_str(), path.c_str()) != 0) return path + ": rename: " + Errno();
  return SyncDirectory(config_.dir);
}

void Spool::AddGapLocked(uint64_t from_seq, uint64_t to_seq) {
  if (to_seq < from_seq) return;
  // Gaps arrive in increasing order except during recovery; keep them sorted and merged.
  auto it = std::lower_bound(gaps_.begin(), gaps_.end(), from_seq,
                             [](const SpoolGap& g, uint64_t from) { return g.from_seq < from; });
  it = gaps_.insert(it, SpoolGap{from_seq, to_seq});
  std::deque<SpoolGap> merged;
  for (const SpoolGap& gap : gaps_) {
    if (!merged.empty() && gap.from_seq <= merged.back().to_seq + 1)
      merged.back().to_seq = std::max(merged.back().to_seq, gap.to_seq);
    else
      merged.push_back(gap);
  }
  gaps_ = std::move(merged);
}

SpoolAppendResult Spool::Append(v1::Frame frame) {
  std::lock_guard lock(mutex_);
  SpoolAppendResult result;
  result.seq = next_seq_;
  frame.set_seq(result.seq);
  const std::string record = EncodeSpoolRecord(epoch_, result.seq, frame.SerializeAsString());
  if (result.seq > kMaxSpoolSeq) {  // never in practice; a forged state file could get here
    result.error = "the spool has used up its sequence numbers";
    Log(result.error);
    return result;
  }
  const auto fail = [&](std::string error) {
    // The seq is consumed either way: the server learns of the loss through a gap.
    AddGapLocked(result.seq, result.seq);
    ++next_seq_;
    const std::string state_error = WriteStateLocked();
    result.error = state_error.empty() ? error : error + "; " + state_error;
    Log("frame " + std::to_string(result.seq) + " not spooled: " + result.error);
    return result;
  };
  if (closed_) return fail("the spool is closed");
  if (record.size() - kSpoolRecordHeaderBytes > kMaxSpoolPayloadBytes ||
      record.size() > config_.max_bytes)
    return fail("a record of " + std::to_string(record.size()) + " bytes exceeds the spool cap");

  // Cap policy: drop the oldest segments, their unacked frames becoming one gap.
  std::vector<std::string> doomed;
  while (!segments_.empty() && total_bytes_ + record.size() > config_.max_bytes) {
    Segment& oldest = segments_.front();
    if (!oldest.records.empty()) {
      const uint64_t from = oldest.records.front().seq;
      const uint64_t to = oldest.records.back().seq;
      dropped_frames_ += oldest.records.size();
      AddGapLocked(from, to);
      result.dropped = result.dropped ? SpoolGap{result.dropped->from_seq, to} : SpoolGap{from, to};
    }
    total_bytes_ -= oldest.bytes;
    doomed.push_back(oldest.path);
    if (segments_.size() == 1) back_is_active_ = false;
    segments_.pop_front();
  }
  if (!doomed.empty()) {
    // The gap is durable before the frames it stands for are deleted.
    const std::string error = WriteStateLocked();
    if (!error.empty()) Log("cannot persist the gap: " + error);
    for (const std::string& path : doomed) unlink(path.c_str());
    Log("full (cap " + std::to_string(config_.max_bytes) + " bytes): dropped frames " +
        std::to_string(result.dropped ? result.dropped->from_seq : 0) + ".." +
        std::to_string(result.dropped ? result.dropped->to_seq : 0) + ", sent as a gap");
  }

  if (!back_is_active_ || segments_.back().bytes + record.size() > segment_max_bytes_) {
    Segment segment;
    segment.path = (fs::path(config_.dir) / SegmentName(result.seq)).string();
    const int fd = open(segment.path.c_str(), O_RDWR | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) return fail(segment.path + ": " + Errno());
    segment.file = std::make_shared<File>(fd);
    const bool retire_full = back_is_active_ && segments_.back().records.empty();
    segments_.push_back(std::move(segment));
    back_is_active_ = true;
    dir_dirty_ = true;
    if (retire_full) DeleteEmptySegmentsLocked(/*include_active=*/false);  // acked while active
  }
  Segment& active = segments_.back();
  if (!WriteAll(active.file->fd, record.data(), record.size(), active.bytes)) {
    const std::string error = active.path + ": write: " + Errno();
    if (ftruncate(active.file->fd, static_cast<off_t>(active.bytes)) != 0) back_is_active_ = false;
    return fail(error);
  }
  active.records.push_back(SpoolRecordRef{
      result.seq, active.bytes, static_cast<uint32_t>(record.size() - kSpoolRecordHeaderBytes)});
  active.bytes += record.size();
  active.dirty = true;
  total_bytes_ += record.size();
  ++next_seq_;
  return result;
}

std::string Spool::Sync() {
  std::lock_guard sync_lock(sync_mutex_);
  std::vector<std::shared_ptr<File>> files;
  uint64_t appended_through = 0;
  bool sync_dir = false;
  {
    std::lock_guard lock(mutex_);
    for (Segment& segment : segments_)
      if (segment.dirty) {
        files.push_back(segment.file);
        segment.dirty = false;
      }
    appended_through = next_seq_ - 1;
    sync_dir = std::exchange(dir_dirty_, false);
    if (files.empty() && !sync_dir && durable_through_ >= appended_through) return "";
  }
  std::string error;
  for (const std::shared_ptr<File>& file : files)
    if (fsync(file->fd) != 0 && error.empty()) error = "fsync: " + Errno();
  if (sync_dir && error.empty()) error = SyncDirectory(config_.dir);
  std::function<void()> callback;
  {
    std::lock_guard lock(mutex_);
    if (!error.empty()) {
      // Try again next time: nothing is offered before it is on disk.
      for (Segment& segment : segments_)
        for (const std::shared_ptr<File>& file : files)
          if (segment.file == file) segment.dirty = true;
      dir_dirty_ = dir_dirty_ || sync_dir;
      return config_.dir + ": " + error;
    }
    if (appended_through > durable_through_) {
      durable_through_ = appended_through;
      callback = durable_callback_;
    }
  }
  if (callback) callback();
  return "";
}

std::optional<SpoolItem> Spool::NextAfter(uint64_t seq) {
  std::lock_guard lock(mutex_);
  while (true) {
    const SpoolGap* gap = nullptr;
    for (const SpoolGap& g : gaps_)
      if (g.to_seq > seq) {
        gap = &g;
        break;
      }
    Segment* segment = nullptr;
    const SpoolRecordRef* ref = nullptr;
    for (Segment& s : segments_) {
      if (s.records.empty() || s.records.back().seq <= seq) continue;
      const auto it =
          std::upper_bound(s.records.begin(), s.records.end(), seq,
                           [](uint64_t value, const SpoolRecordRef& r) { return value < r.seq; });
      segment = &s;
      ref = &*it;
      break;
    }
    if (gap && (!ref || std::max(gap->from_seq, seq + 1) < ref->seq)) {
      SpoolItem item;
      item.is_gap = true;
      item.first_seq = std::max(gap->from_seq, seq + 1);
      item.last_seq = ref ? std::min(gap->to_seq, ref->seq - 1) : gap->to_seq;
      return item;
    }
    if (!ref || ref->seq > durable_through_) return std::nullopt;
    std::string payload;
    std::string error = ReadSpoolRecord(segment->file->fd, epoch_, *ref, &payload);
    SpoolItem item;
    if (error.empty() && !item.frame.ParseFromString(payload))
      error = "record does not parse as a frame";
    if (error.empty()) {
      item.first_seq = item.last_seq = ref->seq;
      item.frame.set_seq(ref->seq);
      return item;
    }
    // Damaged on disk after it was written: never sent; the server learns of it as a gap.
    const uint64_t lost = ref->seq;
    Log(segment->path + ": frame " + std::to_string(lost) + ": " + error + "; sent as a gap");
    segment->records.erase(segment->records.begin() + (ref - &segment->records.front()));
    AddGapLocked(lost, lost);
    const std::string state_error = WriteStateLocked();
    if (!state_error.empty()) Log("cannot persist the gap: " + state_error);
  }
}

void Spool::Ack(uint64_t committed_through) {
  std::lock_guard lock(mutex_);
  if (committed_through <= acked_through_) return;
  acked_through_ = std::min(committed_through, next_seq_ - 1);
  while (!gaps_.empty() && gaps_.front().from_seq <= acked_through_) {
    if (gaps_.front().to_seq <= acked_through_)
      gaps_.pop_front();
    else
      gaps_.front().from_seq = acked_through_ + 1;
  }
  for (Segment& segment : segments_)
    while (!segment.records.empty() && segment.records.front().seq <= acked_through_)
      segment.records.pop_front();
  DeleteEmptySegmentsLocked(/*include_active=*/false);
}

void Spool::Forget(uint64_t seq) {
  std::lock_guard lock(mutex_);
  for (Segment& segment : segments_)
    for (auto it = segment.records.begin(); it != segment.records.end(); ++it)
      if (it->seq == seq) {
        segment.records.erase(it);
        DeleteEmptySegmentsLocked(/*include_active=*/false);
        return;
      }
}

void Spool::DeleteEmptySegmentsLocked(bool include_active) {
  std::vector<std::string> doomed;
  for (size_t i = 0; i < segments_.size();) {
    // The active segment stays while it takes appends: deleting and recreating it after every
    // ack of a live stream would cost a file and two fsyncs per frame.
    const bool active = back_is_active_ && i + 1 == segments_.size();
    if (!segments_[i].records.empty() || (active && !include_active)) {
      ++i;
      continue;
    }
    if (i + 1 == segments_.size()) back_is_active_ = false;
    doomed.push_back(segments_[i].path);
    total_bytes_ -= segments_[i].bytes;
    segments_.erase(segments_.begin() + static_cast<std::ptrdiff_t>(i));
  }
  if (doomed.empty()) return;
  // The state must know how far the numbering went before the records that show it go.
  const std::string error = WriteStateLocked();
  if (!error.empty()) {
    Log("cannot write the state file, keeping acked segments: " + error);
    return;  // the files stay; a reopen skips their acked records
  }
  for (const std::string& path : doomed)
    if (unlink(path.c_str()) != 0) Log(path + ": unlink: " + Errno());
}

uint64_t Spool::FirstUnackedSeq() const {
  std::lock_guard lock(mutex_);
  return acked_through_ + 1;
}

uint64_t Spool::FramesAppended() const {
  std::lock_guard lock(mutex_);
  return next_seq_ - 1;
}

bool Spool::AllAcked() const {
  std::lock_guard lock(mutex_);
  return acked_through_ + 1 >= next_seq_;
}

SpoolStats Spool::Stats() const {
  std::lock_guard lock(mutex_);
  SpoolStats stats;
  stats.epoch = epoch_;
  stats.next_seq = next_seq_;
  stats.acked_through = acked_through_;
  stats.durable_through = durable_through_;
  for (const Segment& segment : segments_) stats.frames += segment.records.size();
  for (const SpoolGap& gap : gaps_) stats.gap_seqs += gap.to_seq - gap.from_seq + 1;
  stats.bytes = total_bytes_;
  stats.segments = static_cast<int>(segments_.size());
  stats.dropped_frames = dropped_frames_;
  return stats;
}

void Spool::SetDurableCallback(std::function<void()> callback) {
  std::lock_guard lock(mutex_);
  durable_callback_ = std::move(callback);
}

std::string Spool::Close() {
  {
    std::lock_guard lock(mutex_);
    if (closed_) return "";
  }
  std::string error = Sync();
  std::lock_guard lock(mutex_);
  if (closed_) return error;
  closed_ = true;
  DeleteEmptySegmentsLocked(/*include_active=*/true);  // a fully acked spool leaves no segment
  const std::string state_error = WriteStateLocked();
  if (error.empty()) error = state_error;
  segments_.clear();
  back_is_active_ = false;
  if (lock_fd_ >= 0) {
    close(lock_fd_);  // releases the flock
    lock_fd_ = -1;
  }
  return error;
}

}  // namespace sightline::agent
