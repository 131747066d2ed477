#include "server/pose_at.hpp"

#include <Eigen/Geometry>
#include <optional>

#include "proto/wire/convert.hpp"

namespace sightline::server {

v1::Pose InterpolatePose(const v1::Pose& a, const v1::Pose& b, int64_t t_ns) {
  const double span = static_cast<double>(b.capture_time_ns() - a.capture_time_ns());
  const double s = span > 0 ? static_cast<double>(t_ns - a.capture_time_ns()) / span : 0.0;
  const Eigen::Isometry3d Ta = wire::FromPose(a), Tb = wire::FromPose(b);
  const Eigen::Quaterniond q =
      Eigen::Quaterniond(Ta.rotation()).slerp(s, Eigen::Quaterniond(Tb.rotation()));
  const Eigen::Vector3d t = (1 - s) * Ta.translation() + s * Tb.translation();
  v1::Pose out = s < 0.5 ? a : b;
  out.set_capture_time_ns(t_ns);
  out.set_tx(t.x());
  out.set_ty(t.y());
  out.set_tz(t.z());
  out.set_qw(q.w());
  out.set_qx(q.x());
  out.set_qy(q.y());
  out.set_qz(q.z());
  return out;
}

PoseAt FindPoseAt(const Store& store, int64_t session_id, int64_t t_ns) {
  PoseAt result;
  std::optional<v1::Pose> before, after;
  if (std::string error = store.LoadPosesAround(session_id, t_ns, &before, &after);
      !error.empty()) {
    result.code = 13;  // INTERNAL
    result.message = error;
    return result;
  }
  if (!before || !after) {
    result.code = 11;  // OUT_OF_RANGE
    result.message = !before && !after
                         ? "the session has no poses yet"
                         : std::string("t is ") +
                               (before ? "after the newest" : "before the first") + " pose (" +
                               std::to_string((before ? before : after)->capture_time_ns() * 1e-9) +
                               " s)";
    return result;
  }
  result.pose = InterpolatePose(*before, *after, t_ns);
  result.before_seq = before->seq();
  result.after_seq = after->seq();
  return result;
}

}  // namespace sightline::server
