#include "proto/wire/channel_security.hpp"

#include <grpcpp/create_channel.h>
#include <grpcpp/security/credentials.h>
#include <grpcpp/support/client_interceptor.h>

#include <fstream>
#include <sstream>
#include <vector>

namespace sightline::wire {
namespace {

bool ReadFile(const std::string& path, std::string* out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::ostringstream text;
  text << in.rdbuf();
  *out = text.str();
  return true;
}

class BearerInterceptor final : public grpc::experimental::Interceptor {
 public:
  explicit BearerInterceptor(const std::string& header) : header_(header) {}
  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(
            grpc::experimental::InterceptionHookPoints::PRE_SEND_INITIAL_METADATA))
      methods->GetSendInitialMetadata()->insert({"authorization", header_});
    methods->Proceed();
  }

 private:
  const std::string header_;
};

class BearerInterceptorFactory final
    : public grpc::experimental::ClientInterceptorFactoryInterface {
 public:
  explicit BearerInterceptorFactory(std::string token) : header_("Bearer " + std::move(token)) {}
  grpc::experimental::Interceptor* CreateClientInterceptor(
      grpc::experimental::ClientRpcInfo*) override {
    return new BearerInterceptor(header_);
  }

 private:
  const std::string header_;
};

}  // namespace

std::string LoadChannelSecurity(const SecuritySources& sources, ChannelSecurity* out) {
  *out = {};
  out->plaintext = sources.plaintext;
  if (sources.plaintext &&
      (!sources.ca_file.empty() || !sources.cert_file.empty() || !sources.key_file.empty()))
    return "--insecure-plaintext cannot be combined with --ca, --cert or --key";
  if (sources.cert_file.empty() != sources.key_file.empty())
    return "--cert and --key go together (a client certificate and its private key)";
  for (const auto& [flag, path, pem] : {std::tuple{"--ca", &sources.ca_file, &out->ca_pem},
                                        std::tuple{"--cert", &sources.cert_file, &out->cert_pem},
                                        std::tuple{"--key", &sources.key_file, &out->key_pem}}) {
    if (path->empty()) continue;
    if (!ReadFile(*path, pem) || pem->find("-----BEGIN ") == std::string::npos)
      return std::string(flag) + ": cannot read a PEM file from '" + *path + "'";
  }
  if (!sources.token_file.empty()) {
    if (!ReadFile(sources.token_file, &out->token))
      return "--token-file: cannot read '" + sources.token_file + "'";
  } else {
    out->token = sources.token_env;
  }
  while (!out->token.empty() &&
         (out->token.back() == '\n' || out->token.back() == '\r' || out->token.back() == ' '))
    out->token.pop_back();
  if (!sources.token_file.empty() && out->token.empty())
    return "--token-file: '" + sources.token_file + "' is empty";
  if (out->token.find_first_of("\r\n") != std::string::npos) return "the token must be one line";
  return "";
}

std::shared_ptr<grpc::Channel> MakeSecureChannel(const std::string& target,
                                                 const ChannelSecurity& security,
                                                 grpc::ChannelArguments args) {
  std::shared_ptr<grpc::ChannelCredentials> credentials;
  if (security.plaintext) {
    credentials = grpc::InsecureChannelCredentials();
  } else {
    grpc::SslCredentialsOptions options;
    options.pem_root_certs = security.ca_pem;
    options.pem_cert_chain = security.cert_pem;
    options.pem_private_key = security.key_pem;
    credentials = grpc::SslCredentials(options);
  }
  std::vector<std::unique_ptr<grpc::experimental::ClientInterceptorFactoryInterface>> creators;
  if (!security.token.empty())
    creators.push_back(std::make_unique<BearerInterceptorFactory>(security.token));
  return grpc::experimental::CreateCustomChannelWithInterceptors(target, credentials, args,
                                                                 std::move(creators));
}

}  // namespace sightline::wire
