#pragma once
// The flags every service command takes (--server, --deadline-ms) and what they resolve to.
#include <string>

#include "clients/cli/flags.hpp"
#include "clients/client/call.hpp"

namespace sightline::cli {

inline constexpr FlagSpec kServerFlag = {
    "server", "HOST:PORT", "the server (default $SIGHTLINE_SERVER, else 127.0.0.1:50051)"};
inline constexpr FlagSpec kDeadlineFlag = {
    "deadline-ms", "MS", "give up when the server has not answered within MS ms (default 5000)"};
// Transport security and the token (docs/security.md): TLS unless --insecure-plaintext.
inline constexpr FlagSpec kCaFlag = {
    "ca", "FILE",
    "PEM CA that signed the server's certificate (default $SIGHTLINE_CA, else the "
    "system's)"};
inline constexpr FlagSpec kCertFlag = {
    "cert", "FILE", "PEM client certificate for mutual TLS (default $SIGHTLINE_CERT)"};
inline constexpr FlagSpec kKeyFlag = {"key", "FILE",
                                      "PEM private key of --cert (default $SIGHTLINE_KEY)"};
inline constexpr FlagSpec kTokenFileFlag = {
    "token-file", "FILE",
    "file holding the bearer token (default $SIGHTLINE_TOKEN_FILE, else $SIGHTLINE_TOKEN)"};
inline constexpr FlagSpec kInsecurePlaintextFlag = {
    "insecure-plaintext", "",
    "no TLS, for a development server on loopback (also $SIGHTLINE_INSECURE_PLAINTEXT=1)"};

// --server, else $SIGHTLINE_SERVER when set and non-empty, else client::kDefaultServer;
// --deadline-ms (>= 1); the security flags above (files read here). Returns a usage error,
// empty when fine.
std::string GetCallOptions(const ParsedFlags& flags, client::CallOptions* options);

// A usage error for a session NAME the server would refuse (wire::ValidateSessionName), empty
// when it is well-formed.
std::string CheckSessionName(const std::string& name);

// The one positional argument, a well-formed session NAME, written to *name. Returns a usage
// error, empty when fine.
std::string GetSessionName(const ParsedFlags& flags, std::string* name);

// --NAME as seconds (client::ParseSecondsToNs) written to *t_ns; `fallback` when absent.
// Returns a usage error, empty when fine.
std::string GetSecondsNs(const ParsedFlags& flags, std::string_view name, int64_t fallback,
                         int64_t* t_ns);

}  // namespace sightline::cli
