#include "server/sessions_service.hpp"

namespace sightline::server {
namespace {

grpc::Status StatusOf(const RegistryResult& r) {
  return r.ok() ? grpc::Status::OK : grpc::Status(static_cast<grpc::StatusCode>(r.code), r.message);
}

grpc::Status Busy() {
  return grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED, "the server is busy, retry later");
}

}  // namespace

grpc::ServerUnaryReactor* SessionsService::Create(grpc::CallbackServerContext* context,
                                                  const v1::CreateSessionRequest* request,
                                                  v1::Session* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  SessionRegistry* registry = context_.registry;
  if (!context_.pool->Post([=] {
        const RegistryResult r = registry->Create(*request);
        if (r.ok()) *response = r.session->Describe();
        reactor->Finish(StatusOf(r));
      }))
    reactor->Finish(Busy());
  return reactor;
}

grpc::ServerUnaryReactor* SessionsService::Get(grpc::CallbackServerContext* context,
                                               const v1::GetSessionRequest* request,
                                               v1::Session* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  const std::shared_ptr<Session> session = context_.registry->Find(request->name());
  if (!session) {
    reactor->Finish(
        grpc::Status(grpc::StatusCode::NOT_FOUND, "no session named '" + request->name() + "'"));
    return reactor;
  }
  *response = session->Describe();
  reactor->Finish(grpc::Status::OK);
  return reactor;
}

grpc::ServerUnaryReactor* SessionsService::List(grpc::CallbackServerContext* context,
                                                const v1::ListSessionsRequest*,
                                                v1::ListSessionsResponse* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  for (const auto& session : context_.registry->List())
    *response->add_sessions() = session->Describe();
  reactor->Finish(grpc::Status::OK);
  return reactor;
}

grpc::ServerUnaryReactor* SessionsService::Close(grpc::CallbackServerContext* context,
                                                 const v1::CloseSessionRequest* request,
                                                 v1::Session* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  SessionRegistry* registry = context_.registry;
  if (!context_.pool->Post([=] {
        const RegistryResult r = registry->Close(request->name());
        if (r.ok()) *response = r.session->Describe();
        reactor->Finish(StatusOf(r));
      }))
    reactor->Finish(Busy());
  return reactor;
}

}  // namespace sightline::server
