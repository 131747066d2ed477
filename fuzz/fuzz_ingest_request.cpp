// One Ingest.Stream message as the reaction handles it, without gRPC or a session: bytes ->
// v1::IngestRequest -> server::CheckIngestRequest, then for a frame wire::DecodeFrame against a
// fixed 16x12 camera (what HandleFrame does next). Input: a serialized v1.IngestRequest.
// Checks: a refusal is INVALID_ARGUMENT with a message; what passes satisfies the documented
// invariants (kind set, boot_epoch > 0, seq >= 1, 1 <= from_seq <= to_seq).
#include "fuzz/fuzz_support.hpp"
#include "proto/wire/frame_codec.hpp"
#include "server/request_checks.hpp"

using namespace sightline;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  v1::IngestRequest request;
  if (!request.ParseFromArray(data, static_cast<int>(size))) return 0;
  const server::RequestCheck check = server::CheckIngestRequest(request);
  if (!check.ok()) {
    FUZZ_CHECK(check.code == 3);
    FUZZ_CHECK(!check.message.empty());
    return 0;
  }
  switch (request.kind_case()) {
    case v1::IngestRequest::kHello:
      FUZZ_CHECK(request.hello().boot_epoch() > 0);
      break;
    case v1::IngestRequest::kGap:
      FUZZ_CHECK(request.gap().from_seq() >= 1);
      FUZZ_CHECK(request.gap().from_seq() <= request.gap().to_seq());
      break;
    case v1::IngestRequest::kFrame: {
      FUZZ_CHECK(request.frame().seq() >= 1);
      core::CameraModel camera;
      camera.width = 16;
      camera.height = 12;
      core::RangeImage image;
      const wire::FrameError error = wire::DecodeFrame(request.frame(), camera, &image);
      if (error.ok())
        FUZZ_CHECK(image.range_m.size() == 16u * 12u);
      else
        FUZZ_CHECK(error.code == 3 || error.code == 15);
      break;
    }
    default:
      FUZZ_CHECK(!"an empty request passed the check");
  }
  return 0;
}
