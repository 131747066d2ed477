#pragma once
// Who a call is and what it may do (docs/security.md). Bearer tokens are random 256-bit secrets
// bound to one tenant and a set of scopes, stored as SHA-256 hashes in the database. Every
// handler decides per call, from that call's own token: Authenticator::Authenticate turns the
// `authorization` value into a Principal, Authorize checks one action on one session. The gRPC
// services (server/call_auth.hpp) and any other front end (an HTTP gateway) call these same
// functions; none of them trusts anything remembered on the connection.
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "server/sqlite_db.hpp"

namespace sightline::server {

// Scope bits. `ingest`: create sessions and stream frames into the sessions it created (or
// sessions without an owner) of its tenant. `read`: list, query and subscribe in its tenant.
// `admin`: everything in its tenant. No scope reaches another tenant. `metrics`: scrape /metrics
// with the server-wide series (database, subscribers, HTTP), which a tenant's own read or admin
// token does not see, since they describe every tenant's load; an admin of tenant "default"
// sees them too.
inline constexpr uint32_t kScopeIngest = 1;
inline constexpr uint32_t kScopeRead = 2;
inline constexpr uint32_t kScopeAdmin = 4;
inline constexpr uint32_t kScopeMetrics = 8;

// "ingest,read" -> bits; 0 with *error set for an empty list or an unknown name.
uint32_t ParseScopes(std::string_view text, std::string* error);
// Bits -> "ingest,read" (in the order ingest, read, admin, metrics).
std::string ScopesText(uint32_t scopes);

// The tenant a call acts for, and how much it may do there.
struct Principal {
  std::string tenant;
  uint32_t scopes = 0;
  int64_t token_id = 0;  // the tokens row; 0 for the --no-auth development principal
  std::string subject;   // the token's name: owner of the sessions it creates
};

// A gRPC status code (0 = OK) and a message that never contains a token.
struct AuthStatus {
  int code = 0;
  std::string message;
  bool ok() const { return code == 0; }
};

struct AuthResult {
  AuthStatus status;
  Principal principal;  // meaningful when status.ok()
};

// What a call does. Each needs one of the scopes listed in Authorize.
enum class Action {
  kListSessions,   // read | admin
  kGetSession,     // read | admin | ingest
  kCreateSession,  // ingest | admin
  kCloseSession,   // admin, or ingest on its own session
  kDeleteSession,  // admin
  kIngest,         // admin, or ingest on its own session
  kReadMap,        // read | admin (trajectory, pose at t, mesh, stats)
  kSubscribe,      // read | admin
  kScrapeMetrics,  // read | admin | metrics
};

// The session facts authorisation looks at.
struct SessionOwnership {
  std::string tenant;
  std::string owner;  // "" = any ingest principal of the tenant
};

// Decides one action. `session` is null when no session of that name exists (or for actions
// that name none). Order: scope first (PERMISSION_DENIED, whether or not the session exists),
// then tenant (another tenant's session gives NOT_FOUND with the very text a missing one gets:
// "no session named 'NAME'"), then ownership for ingest and close (PERMISSION_DENIED).
AuthStatus Authorize(const Principal& principal, Action action, const std::string& session_name,
                     const SessionOwnership* session);
// Shorthands for a session known to exist.
bool CanRead(const Principal& principal, const SessionOwnership& session);
bool CanIngest(const Principal& principal, const SessionOwnership& session);
// Whether /metrics shows this principal the server-wide series.
bool SeesServerWideMetrics(const Principal& principal);

// SHA-256 of `data` as 64 lowercase hex digits (OpenSSL libcrypto).
std::string Sha256Hex(std::string_view data);
// A new token secret: "slt_" and 64 hex digits from 256 random bits (RAND_bytes). "" when the
// random generator failed.
std::string NewTokenSecret();
// The token in an `authorization` value "Bearer SECRET" (scheme case-insensitive); "" when
// malformed.
std::string BearerToken(std::string_view authorization);

struct TokenRow {
  int64_t id = 0;
  std::string sha256;
  std::string tenant;
  uint32_t scopes = 0;
  std::string name;
  int64_t created_unix_ns = 0;
  int64_t expires_unix_ns = 0;  // 0 = never
  int64_t revoked_unix_ns = 0;  // 0 = not revoked
};

// The tokens table, on an open, migrated database. "" on success.
std::string InsertToken(Db& db, TokenRow* row);  // sets row->id
std::string ListTokens(Db& db, std::vector<TokenRow>* out);
std::string RevokeToken(Db& db, int64_t id, int64_t now_unix_ns);  // error when no such id

// Tenant and robot names: 1..64 of [A-Za-z0-9._-], not starting with '.' or '-'. "" when fine.
std::string ValidateTenantName(std::string_view tenant);

struct AuthenticatorConfig {
  std::string db_path;                      // the server's database (its tokens table)
  bool no_auth = false;                     // development: every call is admin of tenant "default"
  std::chrono::milliseconds refresh{1000};  // the token table is re-read this often
  bool allow_untenanted_client_certs = false;  // mTLS: accept certificates without a
                                               // spiffe://TENANT/ SAN (token tenant unchecked)
};

// The server's view of the tokens table: a copy in memory (reactions never touch SQLite),
// re-read every `refresh` so that `tokens create` and `tokens revoke` take effect on a running
// server, plus the long streams to cancel when their token is revoked or expires.
class Authenticator {
 public:
  static std::unique_ptr<Authenticator> Open(const AuthenticatorConfig& config, std::string* error);
  ~Authenticator();
  Authenticator(const Authenticator&) = delete;
  Authenticator& operator=(const Authenticator&) = delete;

  // The principal of one call from its `authorization` value ("" when absent). UNAUTHENTICATED
  // for a missing, malformed, unknown, revoked or expired token.
  AuthResult Authenticate(std::string_view authorization, int64_t now_unix_ns) const;
  // False once the principal's token is revoked, expired or gone.
  bool StillValid(const Principal& principal, int64_t now_unix_ns) const;
  // Runs `on_invalid` once, on the refresh thread, when the principal's token stops being
  // valid; a stream cancels itself from it. Returns a handle for Unwatch (call it in OnDone).
  uint64_t Watch(const Principal& principal, std::function<void()> on_invalid);
  void Unwatch(uint64_t handle);

  bool no_auth() const { return config_.no_auth; }
  bool allow_untenanted_client_certs() const { return config_.allow_untenanted_client_certs; }
  // Re-reads the tokens table now and fires the watches it invalidates. "" on success.
  std::string Refresh();

 private:
  explicit Authenticator(AuthenticatorConfig config) : config_(std::move(config)) {}
  void RefreshLoop();
  void CheckWatches(int64_t now_unix_ns);

  const AuthenticatorConfig config_;
  mutable std::mutex tokens_mutex_;          // guards by_hash_, by_id_
  std::map<std::string, TokenRow> by_hash_;  // sha256 hex -> row
  std::map<int64_t, TokenRow> by_id_;

  struct WatchEntry {
    Principal principal;
    std::function<void()> on_invalid;
  };
  std::mutex watch_mutex_;  // guards watches_, next_watch_; held while a watch fires
  std::map<uint64_t, WatchEntry> watches_;
  uint64_t next_watch_ = 1;

  std::mutex stop_mutex_;  // guards stopping_
  std::condition_variable stop_wake_;
  bool stopping_ = false;
  std::thread refresher_;
};

// The wall clock, ns since the Unix epoch (token expiry is wall-clock time).
int64_t UnixNowNs();

}  // namespace sightline::server
