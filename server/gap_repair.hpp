#pragma once
// The gaps of one boot epoch as start-up repairs them: each in 1..max_seq, none overlapping
// another, none covering a stored frame. Databases written before the ingest range checks
// (issue 32) hold reversed, overflowed and overlapping gap rows; this is what they meant.
#include <cstdint>
#include <vector>

namespace sightline::server {

struct SeqRange {
  int64_t from = 0;  // as stored: a signed column, so an overflowed end reads negative
  int64_t to = 0;
  bool operator==(const SeqRange&) const = default;
};

// `gaps` as stored, in any order; `stored_seqs` the seqs of the epoch's stored frames, ascending.
// A gap whose end overflowed (negative) or passed max_seq ends at max_seq, since no frame can
// have a later seq; one that starts outside 1..max_seq or ends before it starts covers nothing
// and goes. Overlapping and touching gaps are merged, and stored frames cut them. Ascending.
std::vector<SeqRange> RepairGaps(std::vector<SeqRange> gaps,
                                 const std::vector<int64_t>& stored_seqs, int64_t max_seq);

}  // namespace sightline::server
