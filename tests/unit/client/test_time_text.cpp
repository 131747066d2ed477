#include <gtest/gtest.h>

#include <limits>

#include "clients/client/time_text.hpp"

namespace sightline::client {
namespace {

TEST(ParseSecondsToNs, ReadsDecimalSecondsExactly) {
  EXPECT_EQ(ParseSecondsToNs("1765660000.123456789"), 1765660000123456789);
  EXPECT_EQ(ParseSecondsToNs("1765660000.5"), 1765660000500000000);
  EXPECT_EQ(ParseSecondsToNs("12"), 12'000'000'000);
  EXPECT_EQ(ParseSecondsToNs("12."), 12'000'000'000);
  EXPECT_EQ(ParseSecondsToNs(".25"), 250'000'000);
  EXPECT_EQ(ParseSecondsToNs("0"), 0);
  EXPECT_EQ(ParseSecondsToNs("0.000000001"), 1);
  // Past nanoseconds: truncated.
  EXPECT_EQ(ParseSecondsToNs("1.0000000019"), 1'000'000'001);
}

TEST(ParseSecondsToNs, RejectsWhatIsNotPlainSeconds) {
  for (const char* text : {"", ".", "-1", "+1", "1e9", "1.5s", " 1", "1 ", "1.2.3", "abc", "0x10"})
    EXPECT_FALSE(ParseSecondsToNs(text)) << "'" << text << "'";
}

TEST(ParseSecondsToNs, StopsAtTheInt64Range) {
  // int64 max is 9223372036.854775807 s.
  EXPECT_EQ(ParseSecondsToNs("9223372036.854775807"), std::numeric_limits<int64_t>::max());
  EXPECT_FALSE(ParseSecondsToNs("9223372036.854775808"));
  EXPECT_FALSE(ParseSecondsToNs("9223372037"));
  EXPECT_FALSE(ParseSecondsToNs("99999999999999999999999"));
}

TEST(SecondsText, PrintsAllNineDecimals) {
  EXPECT_EQ(SecondsText(1765660000123456789), "1765660000.123456789");
  EXPECT_EQ(SecondsText(0), "0.000000000");
  EXPECT_EQ(SecondsText(1), "0.000000001");
  EXPECT_EQ(SecondsText(-1), "-0.000000001");
  EXPECT_EQ(SecondsText(-1'500'000'000), "-1.500000000");
  EXPECT_EQ(SecondsText(std::numeric_limits<int64_t>::min()), "-9223372036.854775808");
}

TEST(SecondsText, RoundTripsThroughTheParser) {
  for (int64_t t : {int64_t{0}, int64_t{1}, int64_t{999'999'999}, int64_t{1765660000123456789},
                    std::numeric_limits<int64_t>::max()})
    EXPECT_EQ(ParseSecondsToNs(SecondsText(t)), t);
}

TEST(UtcText, IsIsoUtcWithMilliseconds) {
  // 1765660000 s is 2025-12-13 21:06:40 UTC (date -u -d @1765660000).
  EXPECT_EQ(UtcText(1765660000'500'000'000), "2025-12-13T21:06:40.500Z");
  EXPECT_EQ(UtcText(1'999'999), "1970-01-01T00:00:00.001Z");
  EXPECT_EQ(UtcText(-1'000'000), "1969-12-31T23:59:59.999Z");
  EXPECT_EQ(UtcText(0), "-");  // proto3's "not set"
}

}  // namespace
}  // namespace sightline::client
