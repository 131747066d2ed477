#include "server/sessions_service.hpp"

#include "server/call_auth.hpp"

namespace sightline::server {
namespace {

grpc::Status StatusOf(const RegistryResult& r) {
  return r.ok() ? grpc::Status::OK : grpc::Status(static_cast<grpc::StatusCode>(r.code), r.message);
}

constexpr uint32_t kMaxCameraWidth = 640;
constexpr uint32_t kMaxCameraHeight = 480;

grpc::Status Busy() {
  return grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED, "the server is busy, retry later");
}

// Authenticates the call and authorises `action` on session `name` (none for "" with List and
// Create); the principal goes to *principal. Not OK: the call ends with that status.
grpc::Status Admit(const ServiceContext& service, grpc::CallbackServerContext* context,
                   Action action, const std::string& name, Principal* principal) {
  const AuthResult auth = AuthenticateCall(*service.auth, *context, service.call_limiter);
  if (!auth.status.ok()) return ToStatus(auth.status);
  *principal = auth.principal;
  const std::shared_ptr<Session> session = name.empty() ? nullptr : service.registry->Find(name);
  const std::optional<SessionOwnership> ownership = OwnershipOf(session.get());
  return ToStatus(Authorize(*principal, action, name, ownership ? &*ownership : nullptr));
}

}  // namespace

grpc::ServerUnaryReactor* SessionsService::Create(grpc::CallbackServerContext* context,
                                                  const v1::CreateSessionRequest* request,
                                                  v1::Session* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  Principal principal;
  if (grpc::Status s = Admit(context_, context, Action::kCreateSession, "", &principal); !s.ok()) {
    reactor->Finish(s);
    return reactor;
  }
  // Image size limit (docs/security.md): frames must match the camera, so this bounds them.
  if (request->sensor().camera().width() > kMaxCameraWidth ||
      request->sensor().camera().height() > kMaxCameraHeight) {
    reactor->Finish(grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                                 "camera: at most " + std::to_string(kMaxCameraWidth) + "x" +
                                     std::to_string(kMaxCameraHeight) + " pixels"));
    return reactor;
  }
  SessionRegistry* registry = context_.registry;
  if (!context_.pool->Post([=] {
        const RegistryResult r = registry->Create(*request, principal.tenant, principal.subject);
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
  Principal principal;
  if (grpc::Status s = Admit(context_, context, Action::kGetSession, request->name(), &principal);
      !s.ok()) {
    reactor->Finish(s);
    return reactor;
  }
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
  Principal principal;
  if (grpc::Status s = Admit(context_, context, Action::kListSessions, "", &principal); !s.ok()) {
    reactor->Finish(s);
    return reactor;
  }
  for (const auto& session : context_.registry->List())
    if (session->row().tenant == principal.tenant) *response->add_sessions() = session->Describe();
  reactor->Finish(grpc::Status::OK);
  return reactor;
}

grpc::ServerUnaryReactor* SessionsService::Close(grpc::CallbackServerContext* context,
                                                 const v1::CloseSessionRequest* request,
                                                 v1::Session* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  Principal principal;
  if (grpc::Status s = Admit(context_, context, Action::kCloseSession, request->name(), &principal);
      !s.ok()) {
    reactor->Finish(s);
    return reactor;
  }
  SessionRegistry* registry = context_.registry;
  if (!context_.pool->Post([=] {
        const RegistryResult r = registry->Close(request->name());
        if (r.ok()) *response = r.session->Describe();
        reactor->Finish(StatusOf(r));
      }))
    reactor->Finish(Busy());
  return reactor;
}

grpc::ServerUnaryReactor* SessionsService::Delete(grpc::CallbackServerContext* context,
                                                  const v1::DeleteSessionRequest* request,
                                                  v1::DeleteSessionResponse* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  Principal principal;
  if (grpc::Status s =
          Admit(context_, context, Action::kDeleteSession, request->name(), &principal);
      !s.ok()) {
    reactor->Finish(s);
    return reactor;
  }
  SessionRegistry* registry = context_.registry;
  if (!context_.pool->Post([=] {
        const RegistryResult r = registry->Delete(request->name(), principal.tenant);
        if (r.ok()) {
          response->set_name(request->name());
          response->set_bytes_freed(static_cast<uint64_t>(r.bytes_freed));
        }
        reactor->Finish(StatusOf(r));
      }))
    reactor->Finish(Busy());
  return reactor;
}

}  // namespace sightline::server
