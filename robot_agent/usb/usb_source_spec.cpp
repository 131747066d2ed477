#include "robot_agent/usb/usb_source_spec.hpp"

#include <charconv>

namespace sightline::agent::usb {
namespace {

bool ParseHex16(const std::string& text, uint16_t* value) {
  if (text.size() != 4) return false;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), *value, 16);
  return ec == std::errc() && ptr == text.data() + text.size();
}

bool ParseDecimal(const std::string& text, int lo, int hi, int* value) {
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), *value);
  return !text.empty() && ec == std::errc() && ptr == text.data() + text.size() && *value >= lo &&
         *value <= hi;
}

}  // namespace

bool IsUsbSpec(const std::string& spec) { return spec == "usb" || spec.rfind("usb:", 0) == 0; }

UsbSpecResult ParseUsbSpec(const std::string& spec) {
  UsbSpecResult result;
  const auto fail = [&] {
    result.error =
        "--source: expected usb, usb:VID:PID (hex, e.g. usb:1234:5678), usb:BUS/ADDRESS "
        "or usb:VID:PID@BUS/ADDRESS, got '" +
        spec + "'";
    return result;
  };
  if (spec == "usb") return result;
  if (spec.rfind("usb:", 0) != 0) return fail();
  std::string rest = spec.substr(4);
  if (rest.empty()) return fail();
  std::string ids = rest, place;
  if (const size_t at = rest.find('@'); at != std::string::npos) {
    ids = rest.substr(0, at);
    place = rest.substr(at + 1);
    if (ids.empty() || place.empty()) return fail();
  } else if (rest.find('/') != std::string::npos) {
    ids.clear();
    place = rest;
  }
  if (!ids.empty()) {
    const size_t colon = ids.find(':');
    if (colon == std::string::npos ||
        !ParseHex16(ids.substr(0, colon), &result.selector.vendor_id) ||
        !ParseHex16(ids.substr(colon + 1), &result.selector.product_id))
      return fail();
  }
  if (!place.empty()) {
    const size_t slash = place.find('/');
    int bus = 0, address = 0;
    if (slash == std::string::npos || !ParseDecimal(place.substr(0, slash), 1, 255, &bus) ||
        !ParseDecimal(place.substr(slash + 1), 1, 127, &address))
      return fail();
    result.selector.bus = bus;
    result.selector.address = address;
  }
  return result;
}

}  // namespace sightline::agent::usb
