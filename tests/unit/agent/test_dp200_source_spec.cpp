// `--source usb[...]`: the spec picks the device; the DP200 settings flags are validated once,
// at the command line, and apply to the usb source only.
#include <gtest/gtest.h>

#include "robot_agent/agent_flags.hpp"
#include "robot_agent/usb/usb_source_spec.hpp"

namespace sightline::agent::usb {
namespace {

TEST(Dp200SourceSpec, DefaultIsThePlaceholderPair) {
  const UsbSpecResult r = ParseUsbSpec("usb");
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(r.selector.vendor_id, kDp200PlaceholderVendorId);
  EXPECT_EQ(r.selector.product_id, kDp200PlaceholderProductId);
  EXPECT_FALSE(r.selector.bus);
}

TEST(Dp200SourceSpec, VidPidAndBusAddress) {
  const UsbSpecResult ids = ParseUsbSpec("usb:abcd:00Ef");
  ASSERT_TRUE(ids.ok()) << ids.error;
  EXPECT_EQ(ids.selector.vendor_id, 0xabcd);
  EXPECT_EQ(ids.selector.product_id, 0x00ef);
  const UsbSpecResult place = ParseUsbSpec("usb:3/17");
  ASSERT_TRUE(place.ok()) << place.error;
  EXPECT_EQ(place.selector.vendor_id, kDp200PlaceholderVendorId);
  EXPECT_EQ(place.selector.bus, 3);
  EXPECT_EQ(place.selector.address, 17);
  const UsbSpecResult both = ParseUsbSpec("usb:1209:0001@1/2");
  ASSERT_TRUE(both.ok()) << both.error;
  EXPECT_EQ(both.selector.vendor_id, 0x1209);
  EXPECT_EQ(both.selector.address, 2);
}

TEST(Dp200SourceSpec, MalformedSpecsAreRefused) {
  for (const char* bad :
       {"usb:", "usb:1234", "usb:12345:5678", "usb:12g4:5678", "usb:1234:", "usb:0/2", "usb:1/0",
        "usb:1/128", "usb:1/", "usb:1234:5678@", "usb:@1/2", "usbx"}) {
    EXPECT_FALSE(ParseUsbSpec(bad).ok()) << bad;
  }
  EXPECT_TRUE(IsUsbSpec("usb:zz"));
  EXPECT_FALSE(IsUsbSpec("usbx"));
}

AgentFlagsResult Parse(std::vector<std::string> extra) {
  std::vector<std::string> args = {"--server", "127.0.0.1:5000", "--session", "s"};
  args.insert(args.end(), extra.begin(), extra.end());
  return ParseAgentFlags(args, "/state", "/home/x");
}

TEST(Dp200SourceSpec, AgentFlagsCarryTheDeviceSettings) {
  const AgentFlagsResult r = Parse({"--source", "usb:1234:5678", "--modulation-mhz", "44",
                                    "--shutter-us", "2500", "--cmr", "3"});
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(r.options.source, "usb:1234:5678");
  EXPECT_EQ(r.options.dp200.modulation_frequency_hz, 44'000'000u);
  EXPECT_EQ(r.options.dp200.shutter_time_us, 2500u);
  EXPECT_EQ(r.options.dp200.cmr_count, 3u);
  const AgentFlagsResult defaults = Parse({"--source", "usb"});
  ASSERT_TRUE(defaults.ok()) << defaults.error;
  EXPECT_EQ(defaults.options.dp200.modulation_frequency_hz,
            Dp200Settings{}.modulation_frequency_hz);
}

TEST(Dp200SourceSpec, AgentFlagsRefuseBadDeviceSettings) {
  EXPECT_NE(Parse({"--source", "usb:12:34"}).error.find("usb:VID:PID"), std::string::npos);
  EXPECT_NE(Parse({"--source", "sim", "--cmr", "2"}).error.find("usb only"), std::string::npos);
  EXPECT_FALSE(Parse({"--source", "usb", "--modulation-mhz", "0.5"}).ok());
  EXPECT_FALSE(Parse({"--source", "usb", "--shutter-us", "0"}).ok());
  EXPECT_FALSE(Parse({"--source", "usb", "--cmr", "65"}).ok());
  EXPECT_FALSE(Parse({"--source", "usb", "--sensor", "tum"}).ok());
}

}  // namespace
}  // namespace sightline::agent::usb
