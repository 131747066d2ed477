#include "robot_agent/usb/usb_transport.hpp"

namespace sightline::agent::usb {

const char* UsbStatusName(UsbStatus status) {
  switch (status) {
    case UsbStatus::kOk:
      return "ok";
    case UsbStatus::kTimeout:
      return "timeout";
    case UsbStatus::kStall:
      return "stall";
    case UsbStatus::kNoDevice:
      return "no device";
    case UsbStatus::kOverflow:
      return "overflow";
    case UsbStatus::kCancelled:
      return "cancelled";
    case UsbStatus::kNotFound:
      return "not found";
    case UsbStatus::kAccess:
      return "access denied";
    case UsbStatus::kBusy:
      return "busy";
    case UsbStatus::kError:
      return "error";
  }
  return "?";
}

}  // namespace sightline::agent::usb
