#include "server/request_checks.hpp"

#include "proto/wire/convert.hpp"

namespace sightline::server {
namespace {

constexpr int kInvalidArgument = 3;

RequestCheck Invalid(std::string message) { return {kInvalidArgument, std::move(message)}; }

}  // namespace

RequestCheck CheckHello(const v1::Hello& hello) {
  if (hello.boot_epoch() == 0 || hello.boot_epoch() > kMaxBootEpoch)
    return Invalid("hello: boot_epoch must be 1.." + std::to_string(kMaxBootEpoch));
  return {};
}

RequestCheck CheckFrame(const v1::Frame& frame) {
  if (frame.seq() == 0 || frame.seq() > kMaxSeq)
    return Invalid("frame seq must be 1.." + std::to_string(kMaxSeq));
  if (frame.capture_time_ns() < 0)
    return Invalid("frame " + std::to_string(frame.seq()) +
                   ": capture_time_ns must be >= 0 (ns since the Unix epoch or the sensor's "
                   "start), got " +
                   std::to_string(frame.capture_time_ns()));
  return {};
}

RequestCheck CheckGap(const v1::Gap& gap) {
  if (gap.from_seq() == 0 || gap.to_seq() < gap.from_seq() || gap.to_seq() > kMaxSeq)
    return Invalid("gap: need 1 <= from_seq <= to_seq <= " + std::to_string(kMaxSeq));
  return {};
}

RequestCheck CheckIngestRequest(const v1::IngestRequest& request) {
  switch (request.kind_case()) {
    case v1::IngestRequest::kHello:
      return CheckHello(request.hello());
    case v1::IngestRequest::kFrame:
      return CheckFrame(request.frame());
    case v1::IngestRequest::kGap:
      return CheckGap(request.gap());
    default:
      return Invalid("empty message: send a hello, frame or gap");
  }
}

RequestCheck CheckCreateSession(const v1::CreateSessionRequest& request,
                                core::PipelineConfig* tracker) {
  std::string error = wire::ValidateSessionName(request.name());
  if (error.empty()) error = wire::ValidateSensor(request.sensor());
  core::CameraModel camera;
  if (error.empty()) error = wire::FromProto(request.sensor().camera(), &camera);
  if (error.empty()) error = wire::FromProto(request.tracker(), camera, tracker);
  if (error.empty() && !v1::FrameRetention_IsValid(request.retention()))
    error = "unknown frame retention " + std::to_string(request.retention());
  if (!error.empty()) return Invalid(error);
  return {};
}

RequestCheck CheckMeshRequest(const v1::MeshRequest& request, MeshQuery* query) {
  MeshQuery q;
  if (request.has_box()) {
    const v1::Box& b = request.box();
    const Eigen::Vector3f lo(float(b.min_x()), float(b.min_y()), float(b.min_z()));
    const Eigen::Vector3f hi(float(b.max_x()), float(b.max_y()), float(b.max_z()));
    if (!lo.allFinite() || !hi.allFinite() || (lo.array() > hi.array()).any())
      return Invalid("box: need finite bounds with min <= max on every axis");
    q.box = Eigen::AlignedBox3f(lo, hi);
  }
  if (request.decimate() > 1000) return Invalid("decimate must be 0..1000");
  q.decimate = static_cast<int>(request.decimate());
  if (request.max_chunk_triangles()) q.max_chunk_triangles = request.max_chunk_triangles();
  if (!v1::MeshKind_IsValid(request.kind()))
    return Invalid("unknown mesh kind " + std::to_string(request.kind()));
  q.kind = request.kind();
  *query = q;
  return {};
}

}  // namespace sightline::server
