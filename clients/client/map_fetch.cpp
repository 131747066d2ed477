#include "clients/client/map_fetch.hpp"

#include "clients/client/channel.hpp"
#include "clients/client/mesh_query.hpp"
#include "sightline/v1/maps.grpc.pb.h"

namespace sightline::client {

std::string FetchTrajectory(const CallOptions& options, const v1::TrajectoryRequest& request,
                            v1::Trajectory* trajectory) {
  const auto stub = v1::Maps::NewStub(MakeChannel(options.server, options.security));
  const auto context = MakeCallContext(options.deadline_ms);
  const grpc::Status status = stub->GetTrajectory(context.get(), request, trajectory);
  return status.ok() ? "" : DescribeError(status, options);
}

std::string FetchMesh(const CallOptions& options, const v1::MeshRequest& request,
                      core::TriangleMesh* mesh, int* chunks) {
  const auto stub = v1::Maps::NewStub(MakeChannel(options.server, options.security));
  const auto context = MakeCallContext(options.deadline_ms);
  const auto reader = stub->GetMesh(context.get(), request);
  MeshAssembler assembler;
  v1::MeshChunk chunk;
  std::string bad_chunk;
  while (bad_chunk.empty() && reader->Read(&chunk)) bad_chunk = assembler.Add(chunk);
  if (!bad_chunk.empty()) {
    context->TryCancel();
    while (reader->Read(&chunk)) {
    }
    reader->Finish();
    return bad_chunk;
  }
  const grpc::Status status = reader->Finish();
  if (!status.ok()) return DescribeError(status, options);
  if (std::string incomplete = assembler.CheckComplete(); !incomplete.empty()) return incomplete;
  *chunks = assembler.chunks();
  *mesh = assembler.TakeMesh();
  return "";
}

}  // namespace sightline::client
