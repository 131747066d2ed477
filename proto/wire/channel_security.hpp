#pragma once
// How the agent and the CLI reach a server (docs/security.md): TLS, verifying the server's
// certificate against a CA; a client certificate for mutual TLS when given; the bearer token on
// every call. Plaintext only when explicitly asked for (--insecure-plaintext).
#include <grpcpp/channel.h>
#include <grpcpp/support/channel_arguments.h>

#include <memory>
#include <string>

namespace sightline::wire {

// Where the credentials come from: file names (each from a flag, else its environment
// variable: $SIGHTLINE_CA, $SIGHTLINE_CERT, $SIGHTLINE_KEY, $SIGHTLINE_TOKEN_FILE) and the
// token itself from $SIGHTLINE_TOKEN when no token file is named. Never a secret on the
// command line.
struct SecuritySources {
  bool plaintext = false;  // --insecure-plaintext
  std::string ca_file;     // PEM roots for the server's certificate; "" = the system's
  std::string cert_file;   // PEM client certificate (mutual TLS); with key_file
  std::string key_file;
  std::string token_file;  // the bearer token, one line
  std::string token_env;   // $SIGHTLINE_TOKEN, used when token_file is ""
};

struct ChannelSecurity {
  bool plaintext = false;
  std::string ca_pem;
  std::string cert_pem;
  std::string key_pem;
  std::string token;  // "" = no authorization header
};

// Reads the files. "" on success, else one line naming the flag and file.
std::string LoadChannelSecurity(const SecuritySources& sources, ChannelSecurity* out);

// A channel to `target` with `args`, TLS (or plaintext) per `security`, and an interceptor that
// adds "authorization: Bearer TOKEN" to every call when there is a token.
std::shared_ptr<grpc::Channel> MakeSecureChannel(const std::string& target,
                                                 const ChannelSecurity& security,
                                                 grpc::ChannelArguments args);

}  // namespace sightline::wire
