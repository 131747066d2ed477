#pragma once
// A tiny flag parser for the subcommands: long flags `--name value` or `--name=value`, switches
// `--name`, positional arguments, `--` ending flags, and `--help`/`-h`. A one-letter flag may be
// written with one dash too (`-o FILE`).
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace sightline::cli {

struct FlagSpec {
  std::string_view name;        // without the leading "--"
  std::string_view value_name;  // e.g. "S"; empty for a switch that takes no value
  std::string_view help;        // one line
};

struct ParsedFlags {
  std::map<std::string, std::string, std::less<>> values;  // given flags; "" for switches
  std::vector<std::string> positional;
  bool help = false;  // --help or -h was given
  std::string error;  // empty on success, e.g. "unknown flag --maxdiff"

  bool ok() const { return error.empty(); }
  bool Has(std::string_view name) const { return values.find(name) != values.end(); }
};

// Parses `args` against `specs`. Unknown flags, a missing value, or a value given to a switch
// are errors. Anything not starting with "--" (and "-" alone, and negative numbers) is positional.
ParsedFlags ParseFlags(std::span<const std::string> args, std::span<const FlagSpec> specs);

struct FlagNumber {
  double value = 0;
  std::string error;  // e.g. "--delta: expected a number, got 'abc'"
  bool ok() const { return error.empty(); }
};

// The value of flag `name` as a finite number, or `fallback` when the flag is absent.
FlagNumber GetDouble(const ParsedFlags& flags, std::string_view name, double fallback);

// Integer flag `name` in [lo, hi] written to *value (`fallback` when absent); returns an error
// message, empty when fine. hi = INT_MAX means no upper bound.
std::string GetInt(const ParsedFlags& flags, std::string_view name, int fallback, int lo, int hi,
                   int* value);

// Lines "  --name VALUE   help" for a usage message, aligned.
std::string FormatFlagHelp(std::span<const FlagSpec> specs);

}  // namespace sightline::cli
