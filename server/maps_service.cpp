#include "server/maps_service.hpp"

#include <cmath>
#include <mutex>
#include <vector>

#include "proto/wire/convert.hpp"
#include "server/call_auth.hpp"
#include "server/map_mesh.hpp"
#include "server/pose_at.hpp"
#include "server/request_checks.hpp"

namespace sightline::server {
namespace {

grpc::Status NotFound(const std::string& name) {
  return grpc::Status(grpc::StatusCode::NOT_FOUND, "no session named '" + name + "'");
}
grpc::Status Busy() {
  return grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED, "the server is busy, retry later");
}
grpc::Status StorageError(const std::string& error) {
  if (error.find("interrupted") != std::string::npos || error.find("budget") != std::string::npos)
    return grpc::Status(grpc::StatusCode::DEADLINE_EXCEEDED,
                        "the query took longer than the server allows");
  return grpc::Status(grpc::StatusCode::INTERNAL, "storage: " + error);
}

// Appends `mesh` to the chunk list, starting a new chunk when the current one would exceed
// `max_triangles`.
void AppendChunks(const core::TriangleMesh& mesh, size_t max_triangles,
                  std::vector<v1::MeshChunk>* chunks) {
  if (mesh.triangles.empty()) return;
  if (chunks->empty() ||
      static_cast<size_t>(chunks->back().triangles_size() / 3) + mesh.triangles.size() >
          max_triangles)
    chunks->emplace_back();
  v1::MeshChunk* chunk = &chunks->back();
  const uint32_t base = static_cast<uint32_t>(chunk->positions_size() / 3);
  for (const Eigen::Vector3f& v : mesh.vertices)
    for (int k = 0; k < 3; ++k) chunk->add_positions(v[k]);
  if (mesh.HasNormals())
    for (const Eigen::Vector3f& n : mesh.normals)
      for (int k = 0; k < 3; ++k) chunk->add_normals(n[k]);
  for (const Eigen::Vector3i& t : mesh.triangles)
    for (int k = 0; k < 3; ++k) chunk->add_triangles(base + static_cast<uint32_t>(t[k]));
}

// Authenticates the call and authorises reading the map of session `name`: OK, or the status
// the call must end with (another tenant's session is NOT_FOUND, as a missing one).
grpc::Status AdmitRead(const ServiceContext& service, grpc::CallbackServerContext* context,
                       const std::string& name) {
  const AuthResult auth = AuthenticateCall(*service.auth, *context, service.call_limiter);
  if (!auth.status.ok()) return ToStatus(auth.status);
  const std::optional<SessionOwnership> ownership = OwnershipOf(service.registry->Find(name).get());
  return ToStatus(
      Authorize(auth.principal, Action::kReadMap, name, ownership ? &*ownership : nullptr));
}

class MeshReactor final : public grpc::ServerWriteReactor<v1::MeshChunk> {
 public:
  MeshReactor(ServiceContext context, const v1::MeshRequest* request,
              const grpc::Status& admitted) {
    if (!admitted.ok()) {
      Finish(admitted);
      return;
    }
    const std::shared_ptr<Session> session = context.registry->Find(request->session());
    if (!session) {
      Finish(NotFound(request->session()));
      return;
    }
    MeshQuery query;
    if (const RequestCheck check = CheckMeshRequest(*request, &query); !check.ok()) {
      Finish(grpc::Status(static_cast<grpc::StatusCode>(check.code), check.message));
      return;
    }
    const std::optional<Eigen::AlignedBox3f> box = query.box;
    const int decimate = query.decimate;
    const size_t max_triangles = query.max_chunk_triangles;
    const v1::MeshKind kind = ResolveMeshKind(query.kind, session->row().tracker);
    Store* store = context.store;
    const int64_t session_id = session->id();
    if (!context.pool->Post([this, store, session_id, kind, box, decimate, max_triangles] {
          std::vector<core::TriangleMesh> pieces;
          const std::string error = LoadMapMesh(*store, session_id, kind, box, decimate, &pieces);
          if (!error.empty()) return Finish(StorageError(error));
          std::vector<v1::MeshChunk> chunks;
          for (const core::TriangleMesh& mesh : pieces) AppendChunks(mesh, max_triangles, &chunks);
          if (chunks.empty()) chunks.emplace_back();  // an empty map is one empty, last chunk
          for (size_t i = 0; i < chunks.size(); ++i) {
            chunks[i].set_chunk_index(static_cast<uint32_t>(i));
            chunks[i].set_last(i + 1 == chunks.size());
          }
          {
            std::lock_guard lock(mutex_);
            chunks_ = std::move(chunks);
          }
          StartWrite(&chunks_[0]);
        }))
      Finish(Busy());
  }

  void OnWriteDone(bool ok) override {
    if (!ok) return Finish(grpc::Status(grpc::StatusCode::UNAVAILABLE, "write failed"));
    std::lock_guard lock(mutex_);
    if (++next_ < chunks_.size()) return StartWrite(&chunks_[next_]);
    Finish(grpc::Status::OK);
  }
  void OnDone() override { delete this; }

 private:
  std::mutex mutex_;  // guards chunks_, next_
  std::vector<v1::MeshChunk> chunks_;
  size_t next_ = 0;
};

}  // namespace

namespace {

// Finds the session, then runs `query(session_id)` on a query thread (it reads SQLite, which a
// reaction must not); the call finishes with the status the query returns.
template <typename Query>
grpc::ServerUnaryReactor* OnQueryThread(grpc::CallbackServerContext* context,
                                        const ServiceContext& service, const std::string& name,
                                        Query query) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  if (const grpc::Status admitted = AdmitRead(service, context, name); !admitted.ok()) {
    reactor->Finish(admitted);
    return reactor;
  }
  const std::shared_ptr<Session> session = service.registry->Find(name);
  if (!session) {
    reactor->Finish(NotFound(name));
    return reactor;
  }
  if (!service.pool->Post([reactor, query, id = session->id()] { reactor->Finish(query(id)); }))
    reactor->Finish(Busy());
  return reactor;
}

}  // namespace

grpc::ServerUnaryReactor* MapsService::GetTrajectory(grpc::CallbackServerContext* context,
                                                     const v1::TrajectoryRequest* request,
                                                     v1::Trajectory* response) {
  Store* store = context_.store;
  return OnQueryThread(context, context_, request->session(), [=](int64_t id) {
    std::vector<v1::Pose> poses;
    const std::string error = store->LoadTrajectory(
        id, request->start_time_ns(), request->end_time_ns() ? request->end_time_ns() : INT64_MAX,
        request->with_information(), &poses);
    if (!error.empty()) return StorageError(error);
    for (v1::Pose& p : poses) *response->add_poses() = std::move(p);
    return grpc::Status::OK;
  });
}

grpc::ServerUnaryReactor* MapsService::GetPoseAt(grpc::CallbackServerContext* context,
                                                 const v1::PoseAtRequest* request,
                                                 v1::PoseAtResponse* response) {
  Store* store = context_.store;
  return OnQueryThread(context, context_, request->session(), [=](int64_t id) {
    PoseAt found = FindPoseAt(*store, id, request->time_ns());
    if (found.code == 13) return StorageError(found.message);
    if (!found.ok()) return grpc::Status(static_cast<grpc::StatusCode>(found.code), found.message);
    *response->mutable_pose() = std::move(found.pose);
    response->set_before_seq(found.before_seq);
    response->set_after_seq(found.after_seq);
    return grpc::Status::OK;
  });
}

grpc::ServerWriteReactor<v1::MeshChunk>* MapsService::GetMesh(grpc::CallbackServerContext* context,
                                                              const v1::MeshRequest* request) {
  return new MeshReactor(context_, request, AdmitRead(context_, context, request->session()));
}

grpc::ServerUnaryReactor* MapsService::GetStats(grpc::CallbackServerContext* context,
                                                const v1::StatsRequest* request,
                                                v1::SessionStats* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  if (const grpc::Status admitted = AdmitRead(context_, context, request->session());
      !admitted.ok()) {
    reactor->Finish(admitted);
    return reactor;
  }
  const std::shared_ptr<Session> session = context_.registry->Find(request->session());
  if (!session) {
    reactor->Finish(NotFound(request->session()));
    return reactor;
  }
  *response = session->Stats();
  reactor->Finish(grpc::Status::OK);
  return reactor;
}

}  // namespace sightline::server
