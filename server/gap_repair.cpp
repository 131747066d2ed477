#include "server/gap_repair.hpp"

#include <algorithm>

namespace sightline::server {

std::vector<SeqRange> RepairGaps(std::vector<SeqRange> gaps,
                                 const std::vector<int64_t>& stored_seqs, int64_t max_seq) {
  std::vector<SeqRange> valid;
  for (SeqRange g : gaps) {
    if (g.from < 1 || g.from > max_seq) continue;
    if (g.to < 0 || g.to > max_seq) g.to = max_seq;
    if (g.to < g.from) continue;
    valid.push_back(g);
  }
  std::sort(valid.begin(), valid.end(),
            [](const SeqRange& a, const SeqRange& b) { return a.from < b.from; });
  std::vector<SeqRange> merged;
  for (const SeqRange& g : valid)
    if (!merged.empty() && g.from <= merged.back().to + 1)
      merged.back().to = std::max(merged.back().to, g.to);
    else
      merged.push_back(g);
  std::vector<SeqRange> out;
  auto frame = stored_seqs.begin();
  for (SeqRange g : merged) {
    frame = std::lower_bound(frame, stored_seqs.end(), g.from);
    for (; frame != stored_seqs.end() && *frame <= g.to; ++frame) {
      if (*frame > g.from) out.push_back({g.from, *frame - 1});
      g.from = *frame + 1;
    }
    if (g.from <= g.to) out.push_back(g);
  }
  return out;
}

}  // namespace sightline::server
