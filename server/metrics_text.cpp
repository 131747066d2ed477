#include "server/metrics_text.hpp"

#include <charconv>
#include <cmath>
#include <functional>

namespace sightline::server {
namespace {

std::string Number(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  char buffer[32];  // the shortest text that reads back as v: "0.005", not "0.0050000000000000001"
  const auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, v);
  return std::string(buffer, ec == std::errc() ? end : buffer);
}

class Writer {
 public:
  void Family(const char* name, const char* type, const char* help) {
    out_ += "# HELP ";
    out_ += name;
    out_ += ' ';
    out_ += help;
    out_ += "\n# TYPE ";
    out_ += name;
    out_ += ' ';
    out_ += type;
    out_ += '\n';
  }
  void Sample(const std::string& name, const std::string& labels, double value) {
    out_ += name;
    if (!labels.empty()) out_ += "{" + labels + "}";
    out_ += ' ';
    out_ += Number(value);
    out_ += '\n';
  }
  std::string Take() { return std::move(out_); }

 private:
  std::string out_;
};

std::string SessionLabels(const v1::Session& s) {
  return "session=\"" + EscapeLabelValue(s.name()) + "\",tenant=\"" + EscapeLabelValue(s.tenant()) +
         "\"";
}

// One metric family with one sample per session.
void PerSession(Writer* w, const MetricsSnapshot& m, const char* name, const char* type,
                const char* help, const std::function<double(const v1::Session&)>& value) {
  w->Family(name, type, help);
  for (const v1::Session& s : m.sessions) w->Sample(name, SessionLabels(s), value(s));
}

void ServerWide(Writer* out, const MetricsSnapshot& m) {
  Writer& w = *out;
  w.Family("sightline_server_sessions", "gauge", "Sessions of every tenant, by state.");
  w.Sample("sightline_server_sessions", "state=\"open\"", static_cast<double>(m.all_open));
  w.Sample("sightline_server_sessions", "state=\"closed\"", static_cast<double>(m.all_closed));
  w.Family("sightline_pose_subscribers", "gauge",
           "Live pose subscribers (gRPC Poses.Subscribe and HTTP event streams).");
  w.Sample("sightline_pose_subscribers", "", static_cast<double>(m.pose_subscribers));
  w.Family("sightline_database_bytes", "gauge", "Size of the SQLite database file and its WAL.");
  w.Sample("sightline_database_bytes", "", static_cast<double>(m.database_bytes));
  w.Family("sightline_database_commits_total", "counter", "Write transactions committed.");
  w.Sample("sightline_database_commits_total", "", static_cast<double>(m.commits));
  w.Family("sightline_database_failed_commits_total", "counter",
           "Write transactions that failed (their items were retried one by one).");
  w.Sample("sightline_database_failed_commits_total", "", static_cast<double>(m.failed_commits));
  w.Family("sightline_database_commit_seconds", "histogram",
           "Group commit latency, BEGIN to the return of COMMIT (fsync included).");
  for (size_t i = 0; i < LatencySnapshot::kBounds.size(); ++i)
    w.Sample("sightline_database_commit_seconds_bucket",
             "le=\"" + Number(LatencySnapshot::kBounds[i]) + "\"",
             static_cast<double>(m.commit_latency.cumulative[i]));
  w.Sample("sightline_database_commit_seconds_bucket", "le=\"+Inf\"",
           static_cast<double>(m.commit_latency.count));
  w.Sample("sightline_database_commit_seconds_sum", "", m.commit_latency.sum_s);
  w.Sample("sightline_database_commit_seconds_count", "",
           static_cast<double>(m.commit_latency.count));
  w.Family("sightline_http_requests_total", "counter", "HTTP requests served by the gateway.");
  w.Sample("sightline_http_requests_total", "", static_cast<double>(m.http_requests));
}

}  // namespace

std::string EscapeLabelValue(const std::string& value) {
  std::string out;
  out.reserve(value.size());
  for (const char c : value) {
    if (c == '\\')
      out += "\\\\";
    else if (c == '"')
      out += "\\\"";
    else if (c == '\n')
      out += "\\n";
    else
      out += c;
  }
  return out;
}

std::string RenderMetrics(const MetricsSnapshot& m) {
  Writer w;
  size_t open = 0;
  for (const v1::Session& s : m.sessions) open += s.state() == v1::SESSION_STATE_OPEN;
  w.Family("sightline_sessions", "gauge", "Sessions the scraper may read, by state.");
  w.Sample("sightline_sessions", "state=\"open\"", static_cast<double>(open));
  w.Sample("sightline_sessions", "state=\"closed\"", static_cast<double>(m.sessions.size() - open));
  if (m.server_wide) ServerWide(&w, m);

  auto stat = [](auto field) {
    return [field](const v1::Session& s) { return static_cast<double>(field(s.stats())); };
  };
  PerSession(&w, m, "sightline_session_frames_received_total", "counter",
             "Frames accepted for registration (duplicates excluded).",
             stat([](const v1::SessionStats& s) { return s.frames_received(); }));
  PerSession(&w, m, "sightline_session_frames_registered_total", "counter",
             "Frames whose ICP tracked.",
             stat([](const v1::SessionStats& s) { return s.frames_registered(); }));
  PerSession(&w, m, "sightline_session_frames_failed_total", "counter",
             "Frames whose ICP failed (the pose is the prediction).",
             stat([](const v1::SessionStats& s) { return s.frames_failed(); }));
  PerSession(&w, m, "sightline_session_frames_lost_total", "counter",
             "Frames whose first alignment failed the health check (since the server loaded the "
             "session).",
             stat([](const v1::SessionStats& s) { return s.frames_lost(); }));
  PerSession(&w, m, "sightline_session_frames_reanchored_total", "counter",
             "Lost frames that no re-alignment placed: re-anchored at the best estimate (since "
             "the server loaded the session).",
             stat([](const v1::SessionStats& s) { return s.frames_reanchored(); }));
  w.Family("sightline_session_frames_dropped_total", "counter",
           "Frames not registered: rejected as invalid, declared lost by the agent (gap), or "
           "refused because the session's queue was full (busy; the agent resends those).");
  for (const v1::Session& s : m.sessions) {
    const std::string labels = SessionLabels(s);
    w.Sample("sightline_session_frames_dropped_total", labels + ",reason=\"rejected\"",
             static_cast<double>(s.stats().frames_rejected()));
    w.Sample("sightline_session_frames_dropped_total", labels + ",reason=\"gap\"",
             static_cast<double>(s.stats().frames_gapped()));
    w.Sample("sightline_session_frames_dropped_total", labels + ",reason=\"busy\"",
             static_cast<double>(s.stats().frames_refused_busy()));
  }
  PerSession(&w, m, "sightline_session_duplicates_total", "counter",
             "Re-sent frames that were already stored.",
             stat([](const v1::SessionStats& s) { return s.duplicates(); }));
  PerSession(&w, m, "sightline_session_keyframes_total", "counter", "Keyframes.",
             stat([](const v1::SessionStats& s) { return s.keyframes(); }));
  PerSession(&w, m, "sightline_session_mesh_triangles", "gauge", "Triangles in the stored map.",
             stat([](const v1::SessionStats& s) { return s.mesh_triangles(); }));
  PerSession(&w, m, "sightline_session_icp_iterations_total", "counter",
             "ICP iterations over all registered frames.",
             stat([](const v1::SessionStats& s) { return s.icp_iterations_total(); }));
  w.Family("sightline_session_icp_milliseconds", "gauge",
           "Registration time per frame over the recent frames, by quantile.");
  for (const v1::Session& s : m.sessions) {
    w.Sample("sightline_session_icp_milliseconds", SessionLabels(s) + ",quantile=\"0.5\"",
             s.stats().icp_ms_median());
    w.Sample("sightline_session_icp_milliseconds", SessionLabels(s) + ",quantile=\"0.95\"",
             s.stats().icp_ms_p95());
  }
  PerSession(&w, m, "sightline_session_last_icp_iterations", "gauge",
             "ICP iterations of the newest frame.",
             [](const v1::Session& s) { return s.stats().last_health().iterations(); });
  PerSession(&w, m, "sightline_session_last_inlier_ratio", "gauge",
             "Inliers / samples of the newest frame's ICP.", [](const v1::Session& s) {
               const v1::PoseHealth& h = s.stats().last_health();
               return h.samples() ? static_cast<double>(h.inliers()) / h.samples() : 0.0;
             });
  PerSession(&w, m, "sightline_session_last_min_eigen_ratio", "gauge",
             "Degeneracy of the newest frame: smallest / largest eigenvalue of the 6x6 system "
             "(0 = a direction unconstrained).",
             [](const v1::Session& s) { return s.stats().last_health().min_eigen_ratio(); });
  PerSession(&w, m, "sightline_session_last_degenerate", "gauge",
             "1 when the newest frame's geometry left a direction unconstrained.",
             [](const v1::Session& s) { return s.stats().last_health().degenerate() ? 1.0 : 0.0; });
  PerSession(&w, m, "sightline_session_queue_depth", "gauge",
             "Frames waiting for the session's worker.",
             stat([](const v1::SessionStats& s) { return s.queue_depth(); }));
  PerSession(&w, m, "sightline_session_path_length_meters", "gauge",
             "Length of the trajectory so far.",
             stat([](const v1::SessionStats& s) { return s.path_length_m(); }));
  PerSession(&w, m, "sightline_session_open", "gauge", "1 while the session accepts frames.",
             [](const v1::Session& s) { return s.state() == v1::SESSION_STATE_OPEN ? 1.0 : 0.0; });
  return w.Take();
}

}  // namespace sightline::server
