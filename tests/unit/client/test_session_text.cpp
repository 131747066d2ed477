#include <gtest/gtest.h>

#include <map>
#include <sstream>
#include <vector>

#include "clients/client/session_text.hpp"

namespace sightline::client {
namespace {

v1::Session TestSession(const std::string& name) {
  v1::Session s;
  s.set_id("5d1c7a3e-0000-4000-8000-000000000001");
  s.set_name(name);
  s.set_state(v1::SESSION_STATE_OPEN);
  s.mutable_sensor()->set_name("dp200");
  s.mutable_sensor()->mutable_camera()->set_fx(52.5);
  s.mutable_sensor()->mutable_camera()->set_range_kind(v1::RANGE_KIND_RADIAL);
  s.mutable_sensor()->mutable_noise()->add_sigma_m(0.01);
  s.mutable_sensor()->mutable_noise()->add_sigma_m(0.025);
  s.mutable_tracker()->set_method(v1::TRACKING_METHOD_PAPER);
  s.mutable_tracker()->set_weighting(v1::WEIGHTING_INVERSE_SIGMA);
  s.mutable_tracker()->set_motion_prior(true);
  s.set_retention(v1::FRAME_RETENTION_KEYFRAMES);
  s.mutable_stats()->set_frames_registered(148);
  s.mutable_stats()->set_frames_failed(2);
  s.mutable_stats()->set_frames_rejected(1);
  s.mutable_stats()->set_path_length_m(2.0456);
  s.mutable_stats()->set_last_capture_time_ns(1765660000500000000);
  return s;
}

TEST(EnumValueText, DropsTheTypePrefixAndLowers) {
  EXPECT_EQ(EnumValueText("SessionState", "SESSION_STATE_OPEN"), "open");
  EXPECT_EQ(EnumValueText("Weighting", "WEIGHTING_INVERSE_SIGMA"), "inverse_sigma");
  EXPECT_EQ(EnumValueText("FrameEncoding", "FRAME_ENCODING_F32_ZSTD"), "f32_zstd");
  EXPECT_EQ(EnumValueText("SessionState", "OTHER"), "other");
}

TEST(FieldLines, ListsEveryLeafFieldWithDottedKeys) {
  const auto lines = FieldLines(TestSession("s1"));
  std::map<std::string, std::string> by_key(lines.begin(), lines.end());
  EXPECT_EQ(by_key.size(), lines.size()) << "a key appears twice";
  EXPECT_EQ(by_key["name"], "s1");
  EXPECT_EQ(by_key["state"], "open");
  EXPECT_EQ(by_key["sensor.name"], "dp200");
  EXPECT_EQ(by_key["sensor.camera.fx"], "52.5");
  EXPECT_EQ(by_key["sensor.camera.range_kind"], "radial");
  EXPECT_EQ(by_key["sensor.noise.sigma_m"], "0.01, 0.025");
  EXPECT_EQ(by_key["sensor.noise.bias_m"], "[]");
  EXPECT_EQ(by_key["tracker.method"], "paper");
  EXPECT_EQ(by_key["tracker.motion_prior"], "true");
  EXPECT_EQ(by_key["tracker.keyframes"], "false");  // zero values are shown too
  EXPECT_EQ(by_key["retention"], "keyframes");
  EXPECT_EQ(by_key["stats.frames_registered"], "148");
  EXPECT_EQ(by_key["stats.duplicates"], "0");
  EXPECT_EQ(by_key["stats.last_capture_time_ns"], "1765660000500000000 (2025-12-13T21:06:40.500Z)");
  EXPECT_EQ(by_key["created_unix_ns"], "0");
  // Every field of the messages involved, counted from types.proto: Session 10 (3 of them
  // messages), SensorDescription 3 (2 messages), Camera 7, NoiseModel 11, TrackerParameters 12
  // (1 message: tuning, a TrackerTuning of 46), SessionStats 20 (1 message: last_health, a
  // PoseHealth of 12): 7 + 1 + 7 + 11 + 11 + 46 + 19 + 12 leaves.
  EXPECT_EQ(lines.size(), 115u);
  // Declaration order: id first, tenant (after stats) last.
  EXPECT_EQ(lines.front().first, "id");
  EXPECT_EQ(lines.back().first, "tenant");
}

TEST(FieldText, AlignsValues) {
  std::istringstream text(FieldText(TestSession("s1")));
  size_t column = std::string::npos;
  for (std::string line; std::getline(text, line);) {
    const size_t colon = line.find(':');
    ASSERT_NE(colon, std::string::npos) << line;
    const size_t value = line.find_first_not_of(' ', colon + 1);
    if (column == std::string::npos) column = value;
    EXPECT_EQ(value, column) << line;
  }
}

TEST(SessionTable, HeaderOnlyWhenThereAreNoSessions) {
  const std::string table = SessionTable(v1::ListSessionsResponse());
  EXPECT_EQ(std::count(table.begin(), table.end(), '\n'), 1);
  EXPECT_EQ(table.rfind("NAME", 0), 0u);
}

TEST(SessionTable, OneAlignedRowPerSession) {
  v1::ListSessionsResponse response;
  *response.add_sessions() = TestSession("s1");
  v1::Session closed = TestSession("kitchen-run-2");
  closed.set_state(v1::SESSION_STATE_CLOSED);
  closed.mutable_stats()->set_last_capture_time_ns(0);
  *response.add_sessions() = closed;
  std::istringstream text(SessionTable(response));
  std::vector<std::string> lines;
  for (std::string line; std::getline(text, line);) lines.push_back(line);
  ASSERT_EQ(lines.size(), 3u);
  std::istringstream row(lines[1]);
  std::vector<std::string> cells;
  for (std::string w; row >> w;) cells.push_back(w);
  const std::vector<std::string> expected = {
      "s1", "open", "148", "2", "1", "2.046", "2025-12-13T21:06:40.500Z"};
  EXPECT_EQ(cells, expected);
  EXPECT_NE(lines[2].find("kitchen-run-2  closed"), std::string::npos) << lines[2];
  EXPECT_EQ(lines[2].substr(lines[2].size() - 1), "-");  // no capture yet
  // Numbers are right-aligned: the REGISTERED column ends at the same place in every line.
  const size_t end = lines[0].find("REGISTERED") + std::string("REGISTERED").size();
  EXPECT_EQ(lines[1].substr(end - 3, 3), "148");
  EXPECT_EQ(lines[2].substr(end - 3, 3), "148");
}

}  // namespace
}  // namespace sightline::client
