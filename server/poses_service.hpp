#pragma once
// Poses.Subscribe: live poses of a session, latest-pose coalescing for slow readers.
#include "server/service_context.hpp"
#include "sightline/v1/poses.grpc.pb.h"

namespace sightline::server {

class PosesService final : public v1::Poses::CallbackService {
 public:
  explicit PosesService(ServiceContext context) : context_(context) {}
  grpc::ServerWriteReactor<v1::Pose>* Subscribe(grpc::CallbackServerContext* context,
                                                const v1::SubscribeRequest* request) override;

 private:
  ServiceContext context_;
};

}  // namespace sightline::server
