#include "server/auth.hpp"

#include <openssl/evp.h>
#include <openssl/rand.h>

#include <algorithm>
#include <cctype>
#include <cstdio>

namespace sightline::server {
namespace {

constexpr int kUnauthenticated = 16;
constexpr int kPermissionDenied = 7;
constexpr int kNotFound = 5;

const char* ActionName(Action action) {
  switch (action) {
    case Action::kListSessions:
      return "listing sessions";
    case Action::kGetSession:
      return "reading a session";
    case Action::kCreateSession:
      return "creating sessions";
    case Action::kCloseSession:
      return "closing sessions";
    case Action::kDeleteSession:
      return "deleting sessions";
    case Action::kIngest:
      return "ingesting frames";
    case Action::kReadMap:
      return "reading maps";
    case Action::kSubscribe:
      return "subscribing to poses";
    case Action::kScrapeMetrics:
      return "reading metrics";
  }
  return "this call";
}

uint32_t ScopesFor(Action action) {
  switch (action) {
    case Action::kListSessions:
    case Action::kReadMap:
    case Action::kSubscribe:
      return kScopeRead | kScopeAdmin;
    case Action::kGetSession:
      return kScopeRead | kScopeAdmin | kScopeIngest;
    case Action::kCreateSession:
    case Action::kCloseSession:
    case Action::kIngest:
      return kScopeIngest | kScopeAdmin;
    case Action::kScrapeMetrics:
      return kScopeRead | kScopeAdmin | kScopeMetrics;
    case Action::kDeleteSession:
      return kScopeAdmin;
  }
  return 0;
}

bool Valid(const TokenRow& row, int64_t now_unix_ns) {
  return row.revoked_unix_ns == 0 &&
         (row.expires_unix_ns == 0 || now_unix_ns < row.expires_unix_ns);
}

std::string Hex(const unsigned char* data, size_t size) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string out;
  out.reserve(2 * size);
  for (size_t i = 0; i < size; ++i) {
    out.push_back(kDigits[data[i] >> 4]);
    out.push_back(kDigits[data[i] & 15]);
  }
  return out;
}

std::string SubjectOf(const TokenRow& row) {
  return row.name.empty() ? "token-" + std::to_string(row.id) : row.name;
}

}  // namespace

int64_t UnixNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

uint32_t ParseScopes(std::string_view text, std::string* error) {
  uint32_t scopes = 0;
  size_t start = 0;
  while (start <= text.size()) {
    const size_t comma = std::min(text.find(',', start), text.size());
    const std::string_view name = text.substr(start, comma - start);
    if (name == "ingest")
      scopes |= kScopeIngest;
    else if (name == "read")
      scopes |= kScopeRead;
    else if (name == "admin")
      scopes |= kScopeAdmin;
    else if (name == "metrics")
      scopes |= kScopeMetrics;
    else {
      *error =
          "unknown scope '" + std::string(name) + "' (expected ingest, read, admin or metrics)";
      return 0;
    }
    start = comma + 1;
  }
  if (scopes == 0) *error = "no scope given (expected ingest, read, admin or metrics)";
  return scopes;
}

std::string ScopesText(uint32_t scopes) {
  std::string out;
  for (const auto& [bit, name] :
       {std::pair{kScopeIngest, "ingest"}, std::pair{kScopeRead, "read"},
        std::pair{kScopeAdmin, "admin"}, std::pair{kScopeMetrics, "metrics"}})
    if (scopes & bit) {
      if (!out.empty()) out += ',';  // (not "," + name: GCC 12 -O3 warns wrongly, -Wrestrict)
      out += name;
    }
  return out;
}

AuthStatus Authorize(const Principal& principal, Action action, const std::string& session_name,
                     const SessionOwnership* session) {
  if ((principal.scopes & ScopesFor(action)) == 0)
    return {kPermissionDenied, "a token with scopes '" + ScopesText(principal.scopes) +
                                   "' does not allow " + ActionName(action)};
  const bool names_session = action != Action::kListSessions && action != Action::kCreateSession &&
                             action != Action::kScrapeMetrics;
  if (!names_session) return {};
  if (!session || session->tenant != principal.tenant)
    return {kNotFound, "no session named '" + session_name + "'"};
  const bool owned_only = action == Action::kIngest || action == Action::kCloseSession;
  if (owned_only && !(principal.scopes & kScopeAdmin) && !session->owner.empty() &&
      session->owner != principal.subject)
    return {kPermissionDenied, "session '" + session_name + "' belongs to another " +
                                   "principal of this tenant: only its owner or an admin may " +
                                   ActionName(action)};
  return {};
}

bool SeesServerWideMetrics(const Principal& principal) {
  return (principal.scopes & kScopeMetrics) ||
         ((principal.scopes & kScopeAdmin) && principal.tenant == "default");
}

bool CanRead(const Principal& principal, const SessionOwnership& session) {
  return Authorize(principal, Action::kReadMap, "", &session).ok();
}

bool CanIngest(const Principal& principal, const SessionOwnership& session) {
  return Authorize(principal, Action::kIngest, "", &session).ok();
}

std::string Sha256Hex(std::string_view data) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int size = 0;
  if (EVP_Digest(data.data(), data.size(), digest, &size, EVP_sha256(), nullptr) != 1) return "";
  return Hex(digest, size);
}

std::string NewTokenSecret() {
  unsigned char bytes[32];
  if (RAND_bytes(bytes, sizeof bytes) != 1) return "";
  return "slt_" + Hex(bytes, sizeof bytes);
}

std::string BearerToken(std::string_view authorization) {
  constexpr std::string_view kScheme = "bearer ";
  if (authorization.size() <= kScheme.size()) return "";
  for (size_t i = 0; i < kScheme.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(authorization[i])) != kScheme[i]) return "";
  std::string_view token = authorization.substr(kScheme.size());
  while (!token.empty() && token.front() == ' ') token.remove_prefix(1);
  while (!token.empty() && token.back() == ' ') token.remove_suffix(1);
  return std::string(token);
}

std::string ValidateTenantName(std::string_view tenant) {
  if (tenant.empty() || tenant.size() > 64) return "a tenant name has 1..64 characters";
  if (tenant.front() == '.' || tenant.front() == '-')
    return "a tenant name must not start with '.' or '-'";
  for (const char c : tenant)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '_' && c != '-')
      return "a tenant name may contain only letters, digits, '.', '_' and '-'";
  return "";
}

std::string InsertToken(Db& db, TokenRow* row) {
  Statement s = db.Prepare(
      "INSERT INTO tokens (sha256, tenant, scopes, name, created_unix_ns, expires_unix_ns) "
      "VALUES (?,?,?,?,?,?)");
  s.Bind(1, std::string_view(row->sha256)).Bind(2, std::string_view(row->tenant));
  const std::string scopes = ScopesText(row->scopes);
  s.Bind(3, std::string_view(scopes)).Bind(4, std::string_view(row->name));
  s.Bind(5, row->created_unix_ns).Bind(6, row->expires_unix_ns);
  const std::string error = s.Run();
  if (error.empty()) row->id = db.LastInsertRowId();
  return error;
}

std::string ListTokens(Db& db, std::vector<TokenRow>* out) {
  Statement q = db.Prepare(
      "SELECT id, sha256, tenant, scopes, name, created_unix_ns, expires_unix_ns, "
      "revoked_unix_ns FROM tokens ORDER BY id");
  if (!q.ok()) return db.LastError();
  out->clear();
  int rc;
  while ((rc = q.Step()) == SQLITE_ROW) {
    TokenRow row;
    row.id = q.Int(0);
    row.sha256 = q.Text(1);
    row.tenant = q.Text(2);
    std::string ignored;
    row.scopes = ParseScopes(q.Text(3), &ignored);
    row.name = q.Text(4);
    row.created_unix_ns = q.Int(5);
    row.expires_unix_ns = q.Int(6);
    row.revoked_unix_ns = q.IsNull(7) ? 0 : q.Int(7);
    out->push_back(std::move(row));
  }
  return rc == SQLITE_DONE ? "" : db.LastError();
}

std::string RevokeToken(Db& db, int64_t id, int64_t now_unix_ns) {
  const std::string error =
      db.Prepare("UPDATE tokens SET revoked_unix_ns = ? WHERE id = ? AND revoked_unix_ns IS NULL")
          .Bind(1, now_unix_ns)
          .Bind(2, id)
          .Run();
  if (!error.empty()) return error;
  if (db.Changes() == 1) return "";
  Statement q = db.Prepare("SELECT 1 FROM tokens WHERE id = ?");
  q.Bind(1, id);
  return q.Step() == SQLITE_ROW ? "token " + std::to_string(id) + " is already revoked"
                                : "no token with id " + std::to_string(id);
}

std::unique_ptr<Authenticator> Authenticator::Open(const AuthenticatorConfig& config,
                                                   std::string* error) {
  std::unique_ptr<Authenticator> auth(new Authenticator(config));
  if (config.no_auth) return auth;
  if (*error = auth->Refresh(); !error->empty()) return nullptr;
  auth->refresher_ = std::thread([a = auth.get()] { a->RefreshLoop(); });
  return auth;
}

Authenticator::~Authenticator() {
  {
    std::lock_guard lock(stop_mutex_);
    stopping_ = true;
  }
  stop_wake_.notify_all();
  if (refresher_.joinable()) refresher_.join();
}

std::string Authenticator::Refresh() {
  std::string error;
  std::unique_ptr<Db> db = Db::Open(config_.db_path, /*create=*/false, /*read_only=*/true, &error);
  if (!db) return error;
  std::vector<TokenRow> rows;
  if (error = ListTokens(*db, &rows); !error.empty()) return "reading tokens: " + error;
  std::map<std::string, TokenRow> by_hash;
  std::map<int64_t, TokenRow> by_id;
  for (const TokenRow& row : rows) {
    by_hash[row.sha256] = row;
    by_id[row.id] = row;
  }
  {
    std::lock_guard lock(tokens_mutex_);
    by_hash_ = std::move(by_hash);
    by_id_ = std::move(by_id);
  }
  CheckWatches(UnixNowNs());
  return "";
}

void Authenticator::RefreshLoop() {
  std::unique_lock lock(stop_mutex_);
  while (!stop_wake_.wait_for(lock, config_.refresh, [this] { return stopping_; })) {
    lock.unlock();
    const std::string error = Refresh();
    if (!error.empty()) {
      // Keep the last good copy, but still expire what has expired by the clock.
      std::fprintf(stderr, "sightline-server: tokens not refreshed: %s\n", error.c_str());
      CheckWatches(UnixNowNs());
    }
    lock.lock();
  }
}

AuthResult Authenticator::Authenticate(std::string_view authorization, int64_t now_unix_ns) const {
  AuthResult result;
  if (config_.no_auth) {
    result.principal = {"default", kScopeIngest | kScopeRead | kScopeAdmin, 0, "dev"};
    return result;
  }
  if (authorization.empty()) {
    result.status = {kUnauthenticated,
                     "this server requires a token: send 'authorization: Bearer TOKEN'"};
    return result;
  }
  const std::string token = BearerToken(authorization);
  const std::string hash = token.empty() ? "" : Sha256Hex(token);
  std::lock_guard lock(tokens_mutex_);
  auto it = by_hash_.find(hash);
  if (token.empty() || it == by_hash_.end()) {
    result.status = {kUnauthenticated, "the token is not valid"};
    return result;
  }
  const TokenRow& row = it->second;
  if (row.revoked_unix_ns != 0) {
    result.status = {kUnauthenticated, "token " + std::to_string(row.id) + " was revoked"};
    return result;
  }
  if (!Valid(row, now_unix_ns)) {
    result.status = {kUnauthenticated, "token " + std::to_string(row.id) + " has expired"};
    return result;
  }
  result.principal = {row.tenant, row.scopes, row.id, SubjectOf(row)};
  return result;
}

bool Authenticator::StillValid(const Principal& principal, int64_t now_unix_ns) const {
  if (config_.no_auth) return true;
  std::lock_guard lock(tokens_mutex_);
  auto it = by_id_.find(principal.token_id);
  return it != by_id_.end() && Valid(it->second, now_unix_ns);
}

uint64_t Authenticator::Watch(const Principal& principal, std::function<void()> on_invalid) {
  std::lock_guard lock(watch_mutex_);
  const uint64_t handle = next_watch_++;
  watches_[handle] = {principal, std::move(on_invalid)};
  return handle;
}

void Authenticator::Unwatch(uint64_t handle) {
  std::lock_guard lock(watch_mutex_);
  watches_.erase(handle);
}

void Authenticator::CheckWatches(int64_t now_unix_ns) {
  if (config_.no_auth) return;
  // Fired under the lock, so a stream's OnDone (which unwatches) cannot free it meanwhile.
  std::lock_guard lock(watch_mutex_);
  for (auto it = watches_.begin(); it != watches_.end();) {
    if (StillValid(it->second.principal, now_unix_ns)) {
      ++it;
      continue;
    }
    it->second.on_invalid();
    it = watches_.erase(it);
  }
}

}  // namespace sightline::server
