#include "server/http_json.hpp"

#include <google/protobuf/util/json_util.h>

namespace sightline::server {
namespace {

// Proto messages without 64-bit integers (camera, noise model, tracker parameters) in the
// standard proto3 JSON mapping, field names as in the .proto files.
nlohmann::json ProtoJson(const google::protobuf::Message& message) {
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;
  options.always_print_primitive_fields = true;
  std::string text;
  if (!google::protobuf::util::MessageToJsonString(message, &text, options).ok())
    return nlohmann::json::object();
  return nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
}

double Seconds(int64_t ns) { return static_cast<double>(ns) * 1e-9; }

}  // namespace

nlohmann::json HealthJson(const v1::PoseHealth& h) {
  return {{"tracked", h.tracked()},
          {"converged", h.converged()},
          {"keyframe", h.keyframe()},
          {"iterations", h.iterations()},
          {"inliers", h.inliers()},
          {"samples", h.samples()},
          {"inlier_ratio", h.samples() ? static_cast<double>(h.inliers()) / h.samples() : 0.0},
          {"rms_residual_m", h.rms_residual_m()},
          {"min_eigen_ratio", h.min_eigen_ratio()},
          {"degenerate", h.degenerate()},
          {"lost", h.lost()},
          {"reanchored", h.reanchored()},
          {"icp_ms", h.icp_ms()}};
}

nlohmann::json PoseJson(const v1::Pose& p) {
  nlohmann::json j = {{"epoch", p.epoch()},
                      {"seq", p.seq()},
                      {"t", Seconds(p.capture_time_ns())},
                      {"capture_time_ns", p.capture_time_ns()},
                      {"position", {p.tx(), p.ty(), p.tz()}},
                      {"quaternion", {p.qw(), p.qx(), p.qy(), p.qz()}},
                      {"health", HealthJson(p.health())}};
  if (p.information_size() == 36)
    j["information"] = std::vector<double>(p.information().begin(), p.information().end());
  return j;
}

nlohmann::json StatsJson(const v1::SessionStats& s) {
  const double span_s = Seconds(s.last_capture_time_ns() - s.first_capture_time_ns());
  return {{"frames_received", s.frames_received()},
          {"frames_registered", s.frames_registered()},
          {"frames_failed", s.frames_failed()},
          {"frames_rejected", s.frames_rejected()},
          {"frames_gapped", s.frames_gapped()},
          {"frames_refused_busy", s.frames_refused_busy()},
          {"frames_lost", s.frames_lost()},
          {"frames_reanchored", s.frames_reanchored()},
          {"duplicates", s.duplicates()},
          {"keyframes", s.keyframes()},
          {"mesh_pieces", s.mesh_pieces()},
          {"mesh_triangles", s.mesh_triangles()},
          {"icp_ms_median", s.icp_ms_median()},
          {"icp_ms_p95", s.icp_ms_p95()},
          {"icp_iterations_total", s.icp_iterations_total()},
          {"path_length_m", s.path_length_m()},
          {"queue_depth", s.queue_depth()},
          {"first_t", Seconds(s.first_capture_time_ns())},
          {"last_t", Seconds(s.last_capture_time_ns())},
          // Frames per second of sensor time over the session so far.
          {"rate_hz", span_s > 0 && s.frames_received() > 1
                          ? static_cast<double>(s.frames_received() - 1) / span_s
                          : 0.0},
          {"last_health", HealthJson(s.last_health())}};
}

nlohmann::json SessionJson(const v1::Session& s) {
  return {{"id", s.id()},
          {"name", s.name()},
          {"tenant", s.tenant()},
          {"state", s.state() == v1::SESSION_STATE_OPEN ? "open" : "closed"},
          {"created_t", Seconds(s.created_unix_ns())},
          {"updated_t", Seconds(s.updated_unix_ns())},
          {"sensor", ProtoJson(s.sensor())},
          {"tracker", ProtoJson(s.tracker())},
          {"retention", v1::FrameRetention_Name(s.retention())},
          {"stats", StatsJson(s.stats())}};
}

nlohmann::json TrajectoryJson(const std::string& session, const std::vector<v1::Pose>& poses) {
  nlohmann::json list = nlohmann::json::array();
  for (const v1::Pose& p : poses) list.push_back(PoseJson(p));
  return {{"session", session}, {"poses", std::move(list)}};
}

}  // namespace sightline::server
