#pragma once
// Ingest.Stream: one bidirectional stream per connected agent. The reaction validates and decodes
// each frame and queues it on its session's worker; acknowledgements come back from the store's
// writer thread after commit, through the stream's IngestLink.
#include "server/service_context.hpp"
#include "sightline/v1/ingest.grpc.pb.h"

namespace sightline::server {

class IngestService final : public v1::Ingest::CallbackService {
 public:
  explicit IngestService(ServiceContext context) : context_(context) {}
  grpc::ServerBidiReactor<v1::IngestRequest, v1::IngestResponse>* Stream(
      grpc::CallbackServerContext* context) override;

 private:
  ServiceContext context_;
};

}  // namespace sightline::server
