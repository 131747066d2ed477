#pragma once
// The `--source usb...` spec: which DP200 to open.
//   usb                 the first device with the placeholder VID:PID (docs/dp200-usb.md)
//   usb:VID:PID         the first device with these ids (4 hex digits each), e.g. usb:1234:5678
//   usb:BUS/ADDRESS     the device at this bus and address (decimal, as lsusb prints them),
//                       which must have the placeholder ids; usb:VID:PID@BUS/ADDRESS for others
#include <string>

#include "robot_agent/usb/libusb_transport.hpp"

namespace sightline::agent::usb {

struct UsbSpecResult {
  DeviceSelector selector;
  std::string error;  // empty when the spec is valid
  bool ok() const { return error.empty(); }
};

// Whether `spec` names the usb source at all ("usb" or "usb:..."), valid or not.
bool IsUsbSpec(const std::string& spec);
UsbSpecResult ParseUsbSpec(const std::string& spec);

}  // namespace sightline::agent::usb
