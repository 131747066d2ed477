#pragma once
// Sessions: create / get / list / close. Get and List answer from memory in the reaction;
// Create, Close and Delete write through the store on a query thread.
#include "server/service_context.hpp"
#include "sightline/v1/sessions.grpc.pb.h"

namespace sightline::server {

class SessionsService final : public v1::Sessions::CallbackService {
 public:
  explicit SessionsService(ServiceContext context) : context_(context) {}

  grpc::ServerUnaryReactor* Create(grpc::CallbackServerContext* context,
                                   const v1::CreateSessionRequest* request,
                                   v1::Session* response) override;
  grpc::ServerUnaryReactor* Get(grpc::CallbackServerContext* context,
                                const v1::GetSessionRequest* request,
                                v1::Session* response) override;
  grpc::ServerUnaryReactor* List(grpc::CallbackServerContext* context,
                                 const v1::ListSessionsRequest* request,
                                 v1::ListSessionsResponse* response) override;
  grpc::ServerUnaryReactor* Close(grpc::CallbackServerContext* context,
                                  const v1::CloseSessionRequest* request,
                                  v1::Session* response) override;
  grpc::ServerUnaryReactor* Delete(grpc::CallbackServerContext* context,
                                   const v1::DeleteSessionRequest* request,
                                   v1::DeleteSessionResponse* response) override;

 private:
  ServiceContext context_;
};

}  // namespace sightline::server
