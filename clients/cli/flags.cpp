#include "clients/cli/flags.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>

namespace sightline::cli {
namespace {

const FlagSpec* FindSpec(std::span<const FlagSpec> specs, std::string_view name) {
  for (const FlagSpec& spec : specs)
    if (spec.name == name) return &spec;
  return nullptr;
}

bool ParseNumber(std::string_view text, double* value) {
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), *value);
  return !text.empty() && ec == std::errc() && end == text.data() + text.size() &&
         std::isfinite(*value);
}

}  // namespace

ParsedFlags ParseFlags(std::span<const std::string> args, std::span<const FlagSpec> specs) {
  ParsedFlags parsed;
  bool flags_ended = false;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    double unused;
    if (flags_ended || arg == "-" || arg.empty() || arg[0] != '-' || ParseNumber(arg, &unused)) {
      parsed.positional.push_back(arg);
      continue;
    }
    if (arg == "--") {
      flags_ended = true;
      continue;
    }
    if (arg == "--help" || arg == "-h") {
      parsed.help = true;
      continue;
    }
    // One-letter flags may also be given with one dash: `-o FILE` is `--o FILE`.
    const size_t dashes = arg.rfind("--", 0) == 0 ? 2 : 1;
    const size_t eq = arg.find('=');
    const std::string name =
        arg.substr(dashes, eq == std::string::npos ? std::string::npos : eq - dashes);
    if (dashes == 1 && name.size() != 1) {
      parsed.error = "unknown flag " + arg + " (flags are long: --name)";
      return parsed;
    }
    const FlagSpec* spec = FindSpec(specs, name);
    if (!spec) {
      parsed.error = "unknown flag --" + name;
      return parsed;
    }
    if (spec->value_name.empty()) {
      if (eq != std::string::npos) {
        parsed.error = "--" + name + " takes no value";
        return parsed;
      }
      parsed.values[name] = "";
      continue;
    }
    if (eq != std::string::npos) {
      parsed.values[name] = arg.substr(eq + 1);
    } else if (i + 1 < args.size()) {
      parsed.values[name] = args[++i];
    } else {
      parsed.error = "--" + name + " needs a value (" + std::string(spec->value_name) + ")";
      return parsed;
    }
  }
  return parsed;
}

FlagNumber GetDouble(const ParsedFlags& flags, std::string_view name, double fallback) {
  FlagNumber result{fallback, {}};
  const auto it = flags.values.find(name);
  if (it == flags.values.end()) return result;
  if (!ParseNumber(it->second, &result.value))
    result.error = "--" + std::string(name) + ": expected a number, got '" + it->second + "'";
  return result;
}

std::string FormatFlagHelp(std::span<const FlagSpec> specs) {
  std::vector<std::string> left;
  size_t width = 0;
  for (const FlagSpec& spec : specs) {
    // Appends instead of "literal" + string: GCC 12 warns falsely (-Wrestrict) on the latter.
    std::string l = spec.name.size() == 1 ? "  -" : "  --";
    l += spec.name;
    if (!spec.value_name.empty()) {
      l += ' ';
      l += spec.value_name;
    }
    width = std::max(width, l.size());
    left.push_back(std::move(l));
  }
  std::string out;
  for (size_t i = 0; i < specs.size(); ++i)
    out +=
        left[i] + std::string(width + 3 - left[i].size(), ' ') + std::string(specs[i].help) + "\n";
  return out;
}

std::string GetInt(const ParsedFlags& flags, std::string_view name, int fallback, int lo, int hi,
                   int* value) {
  *value = fallback;
  if (!flags.Has(name)) return {};
  const FlagNumber n = GetDouble(flags, name, fallback);
  if (!n.ok()) return n.error;
  if (n.value != std::floor(n.value) || n.value < lo || n.value > hi) {
    const std::string range = hi == std::numeric_limits<int>::max()
                                  ? ">= " + std::to_string(lo)
                                  : "in " + std::to_string(lo) + ".." + std::to_string(hi);
    return "--" + std::string(name) + ": expected an integer " + range + ", got '" +
           flags.values.find(name)->second + "'";
  }
  *value = static_cast<int>(n.value);
  return {};
}

}  // namespace sightline::cli
