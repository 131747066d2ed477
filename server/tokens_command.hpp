#pragma once
// `sightline-server tokens create|list|revoke`: bearer tokens in the server's database
// (docs/security.md). The secret is printed once, on create; only its SHA-256 is stored.
#include <span>
#include <string>

namespace sightline::server {

// args are the words after "tokens". Returns the process exit status (0, 1 on a database
// error, 2 on a usage error); output goes to stdout, errors to stderr.
int RunTokensCommand(std::span<const std::string> args);

}  // namespace sightline::server
