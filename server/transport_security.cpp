#include "server/transport_security.hpp"

#include <grpcpp/security/server_credentials.h>

#include <fstream>
#include <sstream>

namespace sightline::server {

bool ReadFileText(const std::string& path, std::string* out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::ostringstream text;
  text << in.rdbuf();
  *out = text.str();
  return !out->empty();
}

std::shared_ptr<grpc::ServerCredentials> MakeServerCredentials(const ServerConfig& config,
                                                               std::string* error) {
  if (config.insecure_plaintext) return grpc::InsecureServerCredentials();
  grpc::SslServerCredentialsOptions::PemKeyCertPair pair;
  for (const auto& [flag, path, out] :
       {std::tuple{"--tls-cert", &config.tls_cert, &pair.cert_chain},
        std::tuple{"--tls-key", &config.tls_key, &pair.private_key}}) {
    if (!ReadFileText(*path, out)) {
      *error = std::string(flag) + ": cannot read '" + *path + "'";
      return nullptr;
    }
  }
  if (pair.cert_chain.find("-----BEGIN CERTIFICATE-----") == std::string::npos) {
    *error = "--tls-cert: '" + config.tls_cert + "' holds no PEM certificate";
    return nullptr;
  }
  if (pair.private_key.find("PRIVATE KEY-----") == std::string::npos) {
    *error = "--tls-key: '" + config.tls_key + "' holds no PEM private key";
    return nullptr;
  }
  grpc::SslServerCredentialsOptions options(GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE);
  if (!config.tls_client_ca.empty()) {
    if (!ReadFileText(config.tls_client_ca, &options.pem_root_certs) ||
        options.pem_root_certs.find("-----BEGIN CERTIFICATE-----") == std::string::npos) {
      *error = "--tls-client-ca: cannot read a PEM certificate from '" + config.tls_client_ca + "'";
      return nullptr;
    }
    options.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
  }
  options.pem_key_cert_pairs.push_back(std::move(pair));
  return grpc::SslServerCredentials(options);
}

}  // namespace sightline::server
