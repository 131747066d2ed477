#pragma once
// The RPC handlers' input checks that depend on the request message alone: no gRPC, session or
// store needed. The handlers run them before anything else touches the request; fuzz/ and the
// unit tests call them directly. Codes are google.rpc.Code values (0 = OK).
#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

#include "core/tracking_pipeline.hpp"
#include "sightline/v1/ingest.pb.h"
#include "sightline/v1/maps.pb.h"
#include "sightline/v1/sessions.pb.h"

namespace sightline::server {

struct RequestCheck {
  int code = 0;  // google.rpc.Code
  std::string message;
  bool ok() const { return code == 0; }
};

// The largest seq a frame or gap may carry: 2^53 - 1, exact in every JSON client's numbers
// (JavaScript, Python's float), and far below the store's signed 64-bit columns, so sums over
// gaps and `seq + 1` cannot overflow (9.5 million years at 30 Hz).
inline constexpr uint64_t kMaxSeq = (uint64_t{1} << 53) - 1;
// The largest boot epoch: what the store's signed 64-bit column holds.
inline constexpr uint64_t kMaxBootEpoch = uint64_t{INT64_MAX};

// Ingest.Stream, per message kind. A frame's payload is checked later by wire::DecodeFrame
// against the session's camera; here only what needs no session.
RequestCheck CheckHello(const v1::Hello& hello);  // 1 <= boot_epoch <= kMaxBootEpoch
// 1 <= seq <= kMaxSeq, capture_time_ns >= 0 (a negative time was stored, then left out of every
// export, which reads from time 0)
RequestCheck CheckFrame(const v1::Frame& frame);
RequestCheck CheckGap(const v1::Gap& gap);  // 1 <= from_seq <= to_seq <= kMaxSeq
// The kind is set and its check passes.
RequestCheck CheckIngestRequest(const v1::IngestRequest& request);

// Sessions.Create: name, sensor, tracker parameters and retention; on success `tracker` holds
// the pipeline configuration the parameters give.
RequestCheck CheckCreateSession(const v1::CreateSessionRequest& request,
                                core::PipelineConfig* tracker);

// Maps.GetMesh: what a valid request asks for.
struct MeshQuery {
  std::optional<Eigen::AlignedBox3f> box;  // absent: the whole map
  int decimate = 0;                        // 0 or 1: full resolution
  size_t max_chunk_triangles = 65536;
  v1::MeshKind kind = v1::MESH_KIND_UNSPECIFIED;  // the caller resolves UNSPECIFIED per session
};
RequestCheck CheckMeshRequest(const v1::MeshRequest& request, MeshQuery* query);

}  // namespace sightline::server
