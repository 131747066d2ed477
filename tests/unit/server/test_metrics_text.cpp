// /metrics text: the exposition format's rules that a scraper depends on (escaping, cumulative
// buckets, one sample per session and label set). The whole document is also parsed by
// prometheus_client's own parser against a live server in tests/integration/http.
#include <gtest/gtest.h>

#include <sstream>

#include "server/latency_histogram.hpp"
#include "server/metrics_text.hpp"

namespace sightline::server {
namespace {

std::string Line(const std::string& text, const std::string& prefix) {
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (line.rfind(prefix, 0) == 0) return line;
  return "";
}

TEST(MetricsText, EscapesLabelValues) {
  EXPECT_EQ(EscapeLabelValue("plain-name.1"), "plain-name.1");
  EXPECT_EQ(EscapeLabelValue("a\"b\\c\nd"), "a\\\"b\\\\c\\nd");
}

TEST(MetricsText, SessionsGetTheirOwnSeries) {
  MetricsSnapshot m;
  v1::Session s;
  s.set_name("robot-1");
  s.set_tenant("t\"x");
  s.set_state(v1::SESSION_STATE_OPEN);
  s.mutable_stats()->set_frames_received(150);
  s.mutable_stats()->set_frames_rejected(2);
  s.mutable_stats()->mutable_last_health()->set_inliers(300);
  s.mutable_stats()->mutable_last_health()->set_samples(400);
  m.sessions.push_back(s);
  s.set_name("robot-2");
  s.set_state(v1::SESSION_STATE_CLOSED);
  m.sessions.push_back(s);
  const std::string text = RenderMetrics(m);
  EXPECT_EQ(Line(text, "sightline_sessions{state=\"open\"}"),
            "sightline_sessions{state=\"open\"} 1");
  EXPECT_EQ(Line(text, "sightline_sessions{state=\"closed\"}"),
            "sightline_sessions{state=\"closed\"} 1");
  EXPECT_EQ(Line(text, "sightline_session_frames_received_total{session=\"robot-1\""),
            "sightline_session_frames_received_total{session=\"robot-1\",tenant=\"t\\\"x\"} 150");
  EXPECT_EQ(Line(text,
                 "sightline_session_frames_dropped_total{session=\"robot-2\",tenant=\"t\\\"x\","
                 "reason=\"rejected\"}"),
            "sightline_session_frames_dropped_total{session=\"robot-2\",tenant=\"t\\\"x\","
            "reason=\"rejected\"} 2");
  EXPECT_EQ(Line(text, "sightline_session_last_inlier_ratio{session=\"robot-1\""),
            "sightline_session_last_inlier_ratio{session=\"robot-1\",tenant=\"t\\\"x\"} 0.75");
  // Every family is announced once, before its samples.
  EXPECT_EQ(Line(text, "# TYPE sightline_session_frames_received_total"),
            "# TYPE sightline_session_frames_received_total counter");
}

TEST(MetricsText, CommitHistogramIsCumulative) {
  LatencyHistogram h;
  for (double s : {0.0005, 0.003, 0.003, 0.04, 7.0}) h.Record(s);
  MetricsSnapshot m;
  m.server_wide = true;
  m.commit_latency = h.Snapshot();
  const std::string text = RenderMetrics(m);
  EXPECT_EQ(Line(text, "sightline_database_commit_seconds_bucket{le=\"0.001\"}"),
            "sightline_database_commit_seconds_bucket{le=\"0.001\"} 1");
  EXPECT_EQ(Line(text, "sightline_database_commit_seconds_bucket{le=\"0.005\"}"),
            "sightline_database_commit_seconds_bucket{le=\"0.005\"} 3");
  EXPECT_EQ(Line(text, "sightline_database_commit_seconds_bucket{le=\"5\"}"),
            "sightline_database_commit_seconds_bucket{le=\"5\"} 4");
  EXPECT_EQ(Line(text, "sightline_database_commit_seconds_bucket{le=\"+Inf\"}"),
            "sightline_database_commit_seconds_bucket{le=\"+Inf\"} 5");
  EXPECT_EQ(Line(text, "sightline_database_commit_seconds_count"),
            "sightline_database_commit_seconds_count 5");
}

TEST(MetricsText, ServerWideSeriesOnlyWhenAllowed) {
  MetricsSnapshot m;
  m.all_open = 7;
  m.pose_subscribers = 3;
  m.http_requests = 42;
  const std::string tenant_view = RenderMetrics(m);
  for (const char* name : {"sightline_server_sessions", "sightline_pose_subscribers",
                           "sightline_database_bytes", "sightline_database_commits_total",
                           "sightline_database_commit_seconds", "sightline_http_requests_total"})
    EXPECT_EQ(tenant_view.find(name), std::string::npos) << name;
  m.server_wide = true;
  const std::string operator_view = RenderMetrics(m);
  EXPECT_EQ(Line(operator_view, "sightline_server_sessions{state=\"open\"}"),
            "sightline_server_sessions{state=\"open\"} 7");
  EXPECT_EQ(Line(operator_view, "sightline_pose_subscribers "), "sightline_pose_subscribers 3");
  EXPECT_EQ(Line(operator_view, "sightline_http_requests_total "),
            "sightline_http_requests_total 42");
}

}  // namespace
}  // namespace sightline::server
