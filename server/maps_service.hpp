#pragma once
// Maps: trajectory, pose at a time, mesh in a box, statistics. Reads run on the query threads
// against their own SQLite connections, so they work while the session is live.
#include "server/service_context.hpp"
#include "sightline/v1/maps.grpc.pb.h"

namespace sightline::server {

class MapsService final : public v1::Maps::CallbackService {
 public:
  explicit MapsService(ServiceContext context) : context_(context) {}

  grpc::ServerUnaryReactor* GetTrajectory(grpc::CallbackServerContext* context,
                                          const v1::TrajectoryRequest* request,
                                          v1::Trajectory* response) override;
  grpc::ServerUnaryReactor* GetPoseAt(grpc::CallbackServerContext* context,
                                      const v1::PoseAtRequest* request,
                                      v1::PoseAtResponse* response) override;
  grpc::ServerWriteReactor<v1::MeshChunk>* GetMesh(grpc::CallbackServerContext* context,
                                                   const v1::MeshRequest* request) override;
  grpc::ServerUnaryReactor* GetStats(grpc::CallbackServerContext* context,
                                     const v1::StatsRequest* request,
                                     v1::SessionStats* response) override;

 private:
  ServiceContext context_;
};

}  // namespace sightline::server
