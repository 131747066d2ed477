// sightline-agent's command line: required flags, one-line errors, defaults.
#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <vector>

#include "robot_agent/agent_flags.hpp"

namespace sightline::agent {
namespace {

AgentFlagsResult Parse(std::vector<std::string> args) {
  return ParseAgentFlags(args, /*state_home=*/"", /*home=*/"/home/robot");
}

const std::vector<std::string> kMinimal = {"--server", "127.0.0.1:5000", "--session",
                                           "run-1",    "--source",       "sim"};

std::vector<std::string> With(std::vector<std::string> extra) {
  std::vector<std::string> args = kMinimal;
  args.insert(args.end(), extra.begin(), extra.end());
  return args;
}

TEST(AgentFlags, DefaultsOfAMinimalCommandLine) {
  const AgentFlagsResult parsed = Parse(kMinimal);
  ASSERT_TRUE(parsed.ok()) << parsed.error;
  const AgentOptions& o = parsed.options;
  EXPECT_EQ(o.server, "127.0.0.1:5000");
  EXPECT_EQ(o.session, "run-1");
  EXPECT_EQ(o.source, "sim");
  EXPECT_EQ(o.frames, 0);
  EXPECT_EQ(o.rate_hz, 0);
  EXPECT_EQ(o.spool_dir, "/home/robot/.local/state/sightline/agent/run-1");
  EXPECT_EQ(o.spool_max_bytes, 256ull << 20);
  EXPECT_TRUE(o.filter.validity_window);
  EXPECT_TRUE(o.filter.bias_correction);
  EXPECT_FALSE(o.filter.median);
  EXPECT_EQ(o.tracker.method(), v1::TRACKING_METHOD_UNSPECIFIED);
  EXPECT_EQ(ParseAgentFlags(kMinimal, "/state", "/home/robot").options.spool_dir,
            "/state/sightline/agent/run-1");
}

TEST(AgentFlags, EveryFlag) {
  const AgentFlagsResult parsed = Parse(
      With({"--frames=40", "--rate", "10", "--spool", "/tmp/s", "--spool-max-mb", "64", "--median",
            "3x3x3", "--method", "paper", "--no-bias", "--retention", "keyframes"}));
  ASSERT_TRUE(parsed.ok()) << parsed.error;
  const AgentOptions& o = parsed.options;
  EXPECT_EQ(o.frames, 40);
  EXPECT_EQ(o.rate_hz, 10);
  EXPECT_EQ(o.spool_dir, "/tmp/s");
  EXPECT_EQ(o.spool_max_bytes, 64ull << 20);
  ASSERT_TRUE(o.filter.median);
  EXPECT_EQ(o.filter.median->size_t, 3);
  EXPECT_EQ(o.tracker.method(), v1::TRACKING_METHOD_PAPER);
  EXPECT_EQ(o.retention, v1::FRAME_RETENTION_KEYFRAMES);
  EXPECT_FALSE(o.filter.bias_correction);
  EXPECT_TRUE(o.filter.validity_window);
  EXPECT_EQ(Parse(With({"--rate", "max"})).options.rate_hz, 0);
}

TEST(AgentFlags, TrackerConfigFileSetsTheSessionsParameters) {
  const std::string dir = ::testing::TempDir();
  const std::string good = dir + "/agent-tracker.json", bad = dir + "/agent-tracker-bad.json";
  std::ofstream(good) << R"({"tuning": {"recovery_keyframes": 2}, "model": false})";
  std::ofstream(bad) << R"({"tuning": {"recovery_keyframe": 2}})";
  const AgentFlagsResult parsed = Parse(With({"--tracker-config", good}));
  ASSERT_TRUE(parsed.ok()) << parsed.error;
  EXPECT_EQ(parsed.options.tracker.tuning().recovery_keyframes(), 2u);
  EXPECT_FALSE(parsed.options.tracker.model());
  // --[no-]model still applies on top of the file.
  EXPECT_TRUE(Parse(With({"--tracker-config", good, "--model"})).options.tracker.model());
  for (const std::vector<std::string>& args :
       {With({"--tracker-config", bad}), With({"--tracker-config", dir + "/none.json"}),
        With({"--tracker-config", good, "--method", "paper"})}) {
    const AgentFlagsResult r = Parse(args);
    EXPECT_FALSE(r.ok()) << args.back();
    EXPECT_NE(r.error.find("tracker-config"), std::string::npos) << r.error;
  }
}

TEST(AgentFlags, BadFlagsGiveOneLineErrors) {
  const std::vector<std::vector<std::string>> bad = {
      {"--session", "a", "--source", "sim"},  // no --server
      With({"--server", "nohost"}),           // overrides with a bad one
      With({"--frames", "0"}),
      With({"--frames", "ten"}),
      With({"--rate", "-3"}),
      With({"--rate", "fast"}),
      With({"--spool-max-mb", "0"}),
      With({"--median", "3x2x1"}),
      With({"--median", "big"}),
      With({"--method", "icp"}),
      With({"--retention", "some"}),
      With({"--sensor", "tum"}),  // sim has its own sensor
      With({"--bogus"}),
      With({"stray"}),
      With({"--no-bias=1"}),
      {"--server", "h:1", "--session", "bad name", "--source", "sim"},
      {"--server", "h:1", "--session", "a", "--source", "usb:12:34"},
      {"--server", "h:1", "--session", "a", "--source", "replay:"},
      {"--server", "h:1", "--session", "a", "--source"},
  };
  for (const std::vector<std::string>& args : bad) {
    const AgentFlagsResult parsed = Parse(args);
    std::string line;
    for (const std::string& a : args) line += a + " ";
    EXPECT_FALSE(parsed.ok()) << line;
    EXPECT_EQ(parsed.error.find('\n'), std::string::npos) << parsed.error;
  }
}

TEST(AgentFlags, Help) {
  EXPECT_TRUE(Parse({"--help"}).help);
  EXPECT_NE(AgentUsage().find("--spool-max-mb"), std::string::npos);
}

}  // namespace
}  // namespace sightline::agent
