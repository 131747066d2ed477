#pragma once
// The listener's credentials (docs/security.md): TLS with the server's certificate, mutual TLS
// when a client CA is configured (a client certificate is then required and verified), or
// plaintext when explicitly asked for on a loopback address (ValidateConfig checks that).
#include <grpcpp/security/server_credentials.h>

#include <memory>
#include <string>

#include "server/server_config.hpp"

namespace sightline::server {

// Reads the PEM files named in `config`. Null with *error naming the file on failure.
std::shared_ptr<grpc::ServerCredentials> MakeServerCredentials(const ServerConfig& config,
                                                               std::string* error);

// The whole file; false when it cannot be read or is empty.
bool ReadFileText(const std::string& path, std::string* out);

}  // namespace sightline::server
