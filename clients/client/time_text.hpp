#pragma once
// Capture times (int64 nanoseconds since the Unix epoch) as text people type and read. Exact:
// a double holds a 2026 time in seconds only to ~0.2 us, so these never go through one.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace sightline::client {

// "1765660000.5" -> 1765660000500000000. Digits with an optional fraction; digits past the
// ninth decimal are dropped (truncated). Empty, signed, exponent forms, other characters or
// anything past int64 nanoseconds give nullopt.
std::optional<int64_t> ParseSecondsToNs(std::string_view text);

// 1765660000500000000 -> "1765660000.500000000": seconds with all nine decimals, exact.
std::string SecondsText(int64_t t_ns);

// 1765660000500000000 -> "2025-12-13T21:06:40.500Z" (UTC, milliseconds); 0 -> "-".
std::string UtcText(int64_t t_ns);

}  // namespace sightline::client
