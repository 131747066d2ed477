// The agent's spool recovery and reader: a spool directory (state file plus up to three segment
// files) built from the input, opened with agent::Spool::Open, then read out with NextAfter as
// the uplink does. Input: fuzz::Fields: state, seg-1, seg-1001, seg-2001 (an empty field: no
// such file). Checks: what the reader yields is in strictly increasing seq order after the acked
// prefix; gaps have 1 <= first <= last; a frame's seq is the record's; and after an append the
// new frame gets the seq the spool announced.
#include <cinttypes>
#include <cstdio>

#include "fuzz/fuzz_support.hpp"
#include "robot_agent/spool.hpp"

using namespace sightline;

namespace {

std::string SegmentName(uint64_t first_seq) {
  char name[48];
  std::snprintf(name, sizeof name, "seg-%020" PRIu64 ".log", first_seq);
  return name;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const fuzz::ScratchDir dir("spool");
  dir.Clear();
  fuzz::Fields fields(data, size);
  const std::string_view state = fields.Next();
  if (!state.empty()) dir.Write("state", state);
  for (uint64_t first : {1, 1001, 2001}) {
    const std::string_view segment = fields.Next();
    if (!segment.empty()) dir.Write(SegmentName(first), segment);
  }

  agent::SpoolConfig config;
  config.dir = dir.Path();
  config.session = "fuzz";
  config.source = "sim";
  config.max_bytes = 1 << 20;
  config.segment_max_bytes = 64 << 10;
  agent::SpoolOpenResult opened = agent::Spool::Open(config);
  if (!opened.ok()) {
    FUZZ_CHECK(!opened.spool && !opened.error.empty());
    return 0;
  }
  agent::Spool& spool = *opened.spool;
  const agent::SpoolStats stats = spool.Stats();
  FUZZ_CHECK(stats.next_seq > stats.acked_through);
  FUZZ_CHECK(spool.FirstUnackedSeq() > stats.acked_through);

  // Read everything out, as the uplink does after the server's Resume.
  uint64_t after = stats.acked_through;
  for (int step = 0; step < 5000; ++step) {
    const std::optional<agent::SpoolItem> item = spool.NextAfter(after);
    if (!item) break;
    FUZZ_CHECK(item->first_seq >= 1);
    FUZZ_CHECK(item->first_seq > after);
    FUZZ_CHECK(item->first_seq <= item->last_seq);
    FUZZ_CHECK(item->last_seq < spool.Stats().next_seq);
    if (!item->is_gap) {
      FUZZ_CHECK(item->first_seq == item->last_seq);
      FUZZ_CHECK(item->frame.seq() == item->first_seq);
    }
    after = item->last_seq;
  }
  // A new frame continues the numbering.
  const uint64_t next = spool.Stats().next_seq;
  v1::Frame frame;
  frame.set_width(1);
  frame.set_height(1);
  const agent::SpoolAppendResult appended = spool.Append(frame);
  FUZZ_CHECK(appended.seq == next);
  if (appended.error.empty() && spool.Sync().empty()) {
    const std::optional<agent::SpoolItem> item = spool.NextAfter(next - 1);
    FUZZ_CHECK(item && !item->is_gap && item->first_seq == next);
  }
  spool.Close();
  return 0;
}
