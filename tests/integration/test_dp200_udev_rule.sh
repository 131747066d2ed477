#!/usr/bin/env bash
# deploy/udev/99-sightline-dp200.rules matches the device the driver opens by default: the
# placeholder VID:PID of robot_agent/usb/dp200_protocol.hpp, a usb_device node, group access.
# Usage: bash test_dp200_udev_rule.sh <path-to-sightline> <project-root>
set -euo pipefail
ROOT=$2
RULE=$ROOT/deploy/udev/99-sightline-dp200.rules
HEADER=$ROOT/robot_agent/usb/dp200_protocol.hpp
fail() { echo "FAIL: $*" >&2; exit 1; }
[ -f "$RULE" ] || fail "missing $RULE"
vid=$(sed -n 's/.*kDp200PlaceholderVendorId = 0x\([0-9a-fA-F]\{4\}\);.*/\1/p' "$HEADER" | tr A-F a-f)
pid=$(sed -n 's/.*kDp200PlaceholderProductId = 0x\([0-9a-fA-F]\{4\}\);.*/\1/p' "$HEADER" | tr A-F a-f)
[ -n "$vid" ] && [ -n "$pid" ] || fail "no placeholder ids in $HEADER"
rules=$(grep -v '^#' "$RULE" | grep -v '^[[:space:]]*$')
[ "$(echo "$rules" | wc -l)" -eq 1 ] || fail "expected one rule line"
echo "check: the rule matches $vid:$pid usb_device nodes and grants group access"
for want in 'SUBSYSTEM=="usb"' 'ENV{DEVTYPE}=="usb_device"' "ATTR{idVendor}==\"$vid\"" \
  "ATTR{idProduct}==\"$pid\"" 'MODE="0660"' 'GROUP="plugdev"' 'TAG+="uaccess"'; do
  [[ "$rules" == *"$want"* ]] || fail "the rule lacks $want"
done
# Assignments use '=' / '+=', matches '=='; a rule with a stray single '=' on a match key is the
# usual mistake (udev then ignores the key).
for key in SUBSYSTEM 'ENV{DEVTYPE}' 'ATTR{idVendor}' 'ATTR{idProduct}'; do
  [[ "$rules" == *"$key=="* ]] || fail "$key must be a match (==)"
done
if command -v udevadm >/dev/null && udevadm verify --help >/dev/null 2>&1; then
  udevadm verify "$RULE" || fail "udevadm verify"
fi
echo "PASS"
