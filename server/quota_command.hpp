#pragma once
// `sightline-server quota set|clear|show`: per-tenant storage quotas in the server's database
// (server/tenant_quota.hpp). A running server applies a change at the tenant's next
// Sessions.Create.
#include <span>
#include <string>

namespace sightline::server {

// args are the words after "quota". Returns the process exit status (0, 1 on a database error,
// 2 on a usage error); output goes to stdout, errors to stderr.
int RunQuotaCommand(std::span<const std::string> args);

}  // namespace sightline::server
