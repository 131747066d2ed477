#include "clients/client/time_text.hpp"

#include <cstdio>
#include <ctime>
#include <limits>

namespace sightline::client {

std::optional<int64_t> ParseSecondsToNs(std::string_view text) {
  const size_t dot = text.find('.');
  const std::string_view whole = text.substr(0, dot);
  const std::string_view fraction =
      dot == std::string_view::npos ? std::string_view() : text.substr(dot + 1);
  if (whole.empty() && fraction.empty()) return std::nullopt;
  auto all_digits = [](std::string_view s) {
    for (char c : s)
      if (c < '0' || c > '9') return false;
    return true;
  };
  if (!all_digits(whole) || !all_digits(fraction)) return std::nullopt;
  constexpr int64_t kMaxSeconds = std::numeric_limits<int64_t>::max() / 1'000'000'000;
  int64_t seconds = 0;
  for (char c : whole) {
    seconds = seconds * 10 + (c - '0');
    if (seconds > kMaxSeconds) return std::nullopt;
  }
  int64_t nanos = 0;
  for (int i = 0; i < 9; ++i)
    nanos = nanos * 10 + (i < static_cast<int>(fraction.size()) ? fraction[i] - '0' : 0);
  if (seconds == kMaxSeconds && nanos > std::numeric_limits<int64_t>::max() % 1'000'000'000)
    return std::nullopt;
  return seconds * 1'000'000'000 + nanos;
}

std::string SecondsText(int64_t t_ns) {
  // Split on the magnitude so that negative times (never from a capture clock, but a server
  // may send anything) print as "-0.000000001", not as a mix of signs.
  const bool negative = t_ns < 0;
  const uint64_t magnitude =
      negative ? uint64_t{0} - static_cast<uint64_t>(t_ns) : static_cast<uint64_t>(t_ns);
  char buffer[48];
  std::snprintf(buffer, sizeof buffer, "%s%llu.%09llu", negative ? "-" : "",
                static_cast<unsigned long long>(magnitude / 1'000'000'000),
                static_cast<unsigned long long>(magnitude % 1'000'000'000));
  return buffer;
}

std::string UtcText(int64_t t_ns) {
  if (t_ns == 0) return "-";
  // Floor division, so that times before 1970 still get a millisecond in [0, 999].
  int64_t seconds = t_ns / 1'000'000'000;
  int64_t rest_ns = t_ns % 1'000'000'000;
  if (rest_ns < 0) {
    seconds -= 1;
    rest_ns += 1'000'000'000;
  }
  const std::time_t t = static_cast<std::time_t>(seconds);
  std::tm utc{};
  if (!gmtime_r(&t, &utc)) return SecondsText(t_ns);
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", utc.tm_year + 1900,
                utc.tm_mon + 1, utc.tm_mday, utc.tm_hour, utc.tm_min, utc.tm_sec,
                static_cast<int>(rest_ns / 1'000'000));
  return buffer;
}

}  // namespace sightline::client
