// Start-up repair of one epoch's gaps (server/gap_repair.hpp), case by case.
#include <gtest/gtest.h>

#include <cstdint>
#include <limits>

#include "server/gap_repair.hpp"

namespace sightline::server {
namespace {

constexpr int64_t kMax = (int64_t{1} << 53) - 1;

TEST(GapRepair, SoundGapsStayAsTheyAre) {
  EXPECT_EQ(RepairGaps({{5, 9}, {2, 3}}, {1, 4, 10}, kMax),
            (std::vector<SeqRange>{{2, 3}, {5, 9}}));
  EXPECT_EQ(RepairGaps({}, {1, 2}, kMax), std::vector<SeqRange>{});
}

TEST(GapRepair, OverlappingAndTouchingGapsMerge) {
  EXPECT_EQ(RepairGaps({{2, 6}, {4, 9}, {10, 12}, {20, 21}}, {}, kMax),
            (std::vector<SeqRange>{{2, 12}, {20, 21}}));
}

TEST(GapRepair, StoredFramesCutGaps) {
  EXPECT_EQ(RepairGaps({{2, 10}}, {1, 2, 5, 10, 11}, kMax),
            (std::vector<SeqRange>{{3, 4}, {6, 9}}));
  EXPECT_EQ(RepairGaps({{3, 3}}, {3}, kMax), std::vector<SeqRange>{});
}

TEST(GapRepair, OverflowedEndsStopAtTheLargestSeqAndEmptyGapsGo) {
  const int64_t overflowed = std::numeric_limits<int64_t>::min() + 3;  // 2^63 + 3 read back
  EXPECT_EQ(
      RepairGaps({{4, overflowed}, {2, std::numeric_limits<int64_t>::max()}}, {1, 2, 3}, kMax),
      (std::vector<SeqRange>{{4, kMax}}));
  EXPECT_EQ(RepairGaps({{4, overflowed}}, {1, 2, 3}, kMax), (std::vector<SeqRange>{{4, kMax}}));
  EXPECT_EQ(RepairGaps({{9, 5}, {0, 3}, {-7, 2}, {kMax + 1, kMax + 5}}, {}, kMax),
            std::vector<SeqRange>{});
}

}  // namespace
}  // namespace sightline::server
