// The unary and server-streaming handlers' input checks, without gRPC: the first byte picks the
// request, the rest is its serialized message.
//   0: Sessions.Create -> CheckCreateSession; what passes must give a camera and noise model that
//      core accepts and tracker parameters whose resolved form passes again (as stored, reread).
//   1: Maps.GetMesh -> CheckMeshRequest, then what the query thread does with the query (crop and
//      decimate a fixed small mesh); the box is finite with min <= max, decimate <= 1000.
#include <cmath>

#include "core/mesh_decimation.hpp"
#include "fuzz/fuzz_support.hpp"
#include "proto/wire/convert.hpp"
#include "server/request_checks.hpp"

using namespace sightline;

namespace {

core::TriangleMesh SmallMesh() {
  core::TriangleMesh mesh;
  for (int v = 0; v < 6; ++v)
    for (int u = 0; u < 6; ++u) {
      mesh.vertices.emplace_back(0.2f * u, 0.2f * v, 1.0f + 0.05f * ((u * v) % 3));
      mesh.normals.emplace_back(0.0f, 0.0f, -1.0f);
    }
  for (int v = 0; v < 5; ++v)
    for (int u = 0; u < 5; ++u) {
      const int i = v * 6 + u;
      mesh.triangles.emplace_back(i, i + 1, i + 6);
      mesh.triangles.emplace_back(i + 1, i + 7, i + 6);
    }
  return mesh;
}

void CreateSession(const uint8_t* data, size_t size) {
  v1::CreateSessionRequest request;
  if (!request.ParseFromArray(data, static_cast<int>(size))) return;
  core::PipelineConfig tracker;
  const server::RequestCheck check = server::CheckCreateSession(request, &tracker);
  if (!check.ok()) {
    FUZZ_CHECK(check.code == 3 && !check.message.empty());
    return;
  }
  core::CameraModel camera;
  core::NoiseModel noise;
  FUZZ_CHECK(wire::FromProto(request.sensor().camera(), &camera).empty());
  FUZZ_CHECK(wire::FromProto(request.sensor().noise(), &noise).empty());
  FUZZ_CHECK(camera.width >= 1 && camera.height >= 1);
  FUZZ_CHECK(noise.Validate().empty());
  // The registry stores Resolved(tracker); a restarted server reads it back through FromProto.
  v1::CreateSessionRequest stored = request;
  *stored.mutable_tracker() = wire::Resolved(request.tracker());
  core::PipelineConfig reread;
  FUZZ_CHECK(server::CheckCreateSession(stored, &reread).ok());
}

void MeshRequest(const uint8_t* data, size_t size) {
  v1::MeshRequest request;
  if (!request.ParseFromArray(data, static_cast<int>(size))) return;
  server::MeshQuery query;
  const server::RequestCheck check = server::CheckMeshRequest(request, &query);
  if (!check.ok()) {
    FUZZ_CHECK(check.code == 3 && !check.message.empty());
    return;
  }
  FUZZ_CHECK(query.decimate >= 0 && query.decimate <= 1000);
  FUZZ_CHECK(query.max_chunk_triangles >= 1);
  static const core::TriangleMesh kMesh = SmallMesh();
  core::TriangleMesh mesh = kMesh;
  if (query.box) {
    FUZZ_CHECK(query.box->min().allFinite() && query.box->max().allFinite());
    FUZZ_CHECK((query.box->min().array() <= query.box->max().array()).all());
    mesh = core::CropToBox(mesh, *query.box);
  }
  if (query.decimate > 1)
    mesh = core::DecimateByClustering(mesh, core::ClusterCellForFactor(mesh, query.decimate));
  for (const Eigen::Vector3i& t : mesh.triangles)
    for (int k = 0; k < 3; ++k)
      FUZZ_CHECK(t[k] >= 0 && static_cast<size_t>(t[k]) < mesh.vertices.size());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  switch (data[0] % 2) {
    case 0:
      CreateSession(data + 1, size - 1);
      break;
    case 1:
      MeshRequest(data + 1, size - 1);
      break;
  }
  return 0;
}
