// server/auth: the authorisation rules, token hashing and the in-memory token table, on a real
// SQLite file. The integration test (tests/integration/test_security.cpp) runs the same rules
// through the gRPC handlers.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <thread>

#include "server/auth.hpp"
#include "server/rate_limiter.hpp"
#include "server/schema.hpp"

namespace sightline::server {
namespace {

constexpr int kOk = 0, kNotFound = 5, kDenied = 7, kUnauthenticated = 16;

Principal P(const std::string& tenant, uint32_t scopes, const std::string& subject = "robot-1") {
  return {tenant, scopes, 1, subject};
}

TEST(Authorize, ScopeFirstThenTenantThenOwner) {
  const SessionOwnership mine{"a", "robot-1"}, sibling{"a", "robot-2"}, other{"b", "robot-1"},
      unowned{"a", ""};
  const Principal ingest = P("a", kScopeIngest), read = P("a", kScopeRead),
                  admin = P("a", kScopeAdmin);
  EXPECT_EQ(Authorize(ingest, Action::kIngest, "s", &mine).code, kOk);
  EXPECT_EQ(Authorize(ingest, Action::kIngest, "s", &unowned).code, kOk);
  EXPECT_EQ(Authorize(ingest, Action::kIngest, "s", &sibling).code, kDenied);
  EXPECT_EQ(Authorize(admin, Action::kIngest, "s", &sibling).code, kOk);
  EXPECT_EQ(Authorize(read, Action::kIngest, "s", &mine).code, kDenied);
  EXPECT_EQ(Authorize(read, Action::kReadMap, "s", &sibling).code, kOk);
  EXPECT_EQ(Authorize(ingest, Action::kReadMap, "s", &mine).code, kDenied);
  // Another tenant's session is NOT_FOUND, with the text of a missing one, for every scope.
  for (const Principal& p : {ingest, read, admin}) {
    const AuthStatus cross = Authorize(p, Action::kGetSession, "s", &other);
    const AuthStatus missing = Authorize(p, Action::kGetSession, "s", nullptr);
    EXPECT_EQ(cross.code, kNotFound);
    EXPECT_EQ(cross.message, missing.message);
    EXPECT_EQ(cross.message, "no session named 's'");
  }
  // Without the scope, the answer does not depend on whether the session exists.
  EXPECT_EQ(Authorize(read, Action::kIngest, "s", &other).code, kDenied);
  EXPECT_EQ(Authorize(read, Action::kIngest, "s", nullptr).code, kDenied);
  EXPECT_EQ(Authorize(ingest, Action::kListSessions, "", nullptr).code, kDenied);
  EXPECT_EQ(Authorize(read, Action::kCreateSession, "", nullptr).code, kDenied);
  EXPECT_TRUE(CanRead(read, sibling));
  EXPECT_FALSE(CanRead(read, other));
  EXPECT_TRUE(CanIngest(ingest, mine));
  EXPECT_FALSE(CanIngest(ingest, other));
  EXPECT_FALSE(CanIngest(P("a", 0), mine));
}

TEST(Scopes, ParseAndPrint) {
  std::string error;
  EXPECT_EQ(ParseScopes("ingest,read", &error), kScopeIngest | kScopeRead);
  EXPECT_EQ(error, "");
  EXPECT_EQ(ScopesText(kScopeAdmin | kScopeIngest), "ingest,admin");
  EXPECT_EQ(ParseScopes("ingest,write", &error), 0u);
  EXPECT_EQ(error, "unknown scope 'write' (expected ingest, read, admin or metrics)");
  EXPECT_EQ(ParseScopes("", &error), 0u);
  error.clear();
  EXPECT_EQ(ParseScopes("metrics", &error), kScopeMetrics);
  EXPECT_EQ(ScopesText(kScopeRead | kScopeMetrics), "read,metrics");
}

TEST(Scopes, OnlyAnAdminOfTheTenantDeletesSessions) {
  const SessionOwnership mine{"a", "robot-1"};
  EXPECT_TRUE(Authorize(P("a", kScopeAdmin), Action::kDeleteSession, "s", &mine).ok());
  EXPECT_EQ(Authorize(P("a", kScopeIngest), Action::kDeleteSession, "s", &mine).code, 7);
  EXPECT_EQ(Authorize(P("a", kScopeRead), Action::kDeleteSession, "s", &mine).code, 7);
  EXPECT_EQ(Authorize(P("b", kScopeAdmin), Action::kDeleteSession, "s", &mine).code, 5);
}

TEST(Scopes, ServerWideMetricsOnlyForTheMetricsScopeOrAnAdminOfDefault) {
  EXPECT_TRUE(SeesServerWideMetrics(P("a", kScopeMetrics)));
  EXPECT_TRUE(SeesServerWideMetrics(P("default", kScopeAdmin)));
  EXPECT_FALSE(SeesServerWideMetrics(P("a", kScopeAdmin)));
  EXPECT_FALSE(SeesServerWideMetrics(P("default", kScopeRead | kScopeIngest)));
  // The metrics scope scrapes, and reaches no session.
  EXPECT_TRUE(Authorize(P("a", kScopeMetrics), Action::kScrapeMetrics, "", nullptr).ok());
  EXPECT_FALSE(Authorize(P("a", kScopeIngest), Action::kScrapeMetrics, "", nullptr).ok());
  EXPECT_FALSE(Authorize(P("a", kScopeMetrics), Action::kListSessions, "", nullptr).ok());
  const SessionOwnership mine{"a", ""};
  EXPECT_FALSE(CanRead(P("a", kScopeMetrics), mine));
}

TEST(Tokens, SecretsAreRandomAndHashed) {
  const std::string a = NewTokenSecret(), b = NewTokenSecret();
  EXPECT_EQ(a.size(), 68u);
  EXPECT_NE(a, b);
  // SHA-256 of "abc" (FIPS 180-2 test vector).
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(BearerToken("Bearer slt_x"), "slt_x");
  EXPECT_EQ(BearerToken("bearer  slt_x "), "slt_x");
  EXPECT_EQ(BearerToken("Basic slt_x"), "");
  EXPECT_EQ(BearerToken("Bearer"), "");
}

class AuthenticatorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char folder[] = "/tmp/sightline-auth-XXXXXX";
    dir_ = mkdtemp(folder);
    std::string error;
    db_ = Db::Open(dir_ + "/t.db", /*create=*/true, /*read_only=*/false, &error);
    ASSERT_TRUE(db_) << error;
    ASSERT_EQ(MigrateSchema(*db_), "");
  }
  void TearDown() override {
    db_.reset();
    std::filesystem::remove_all(dir_);
  }
  // Inserts a token and returns its secret.
  std::string Add(const std::string& tenant, uint32_t scopes, int64_t expires_unix_ns = 0,
                  int64_t* id = nullptr) {
    const std::string secret = NewTokenSecret();
    TokenRow row;
    row.sha256 = Sha256Hex(secret);
    row.tenant = tenant;
    row.scopes = scopes;
    row.created_unix_ns = UnixNowNs();
    row.expires_unix_ns = expires_unix_ns;
    EXPECT_EQ(InsertToken(*db_, &row), "");
    if (id) *id = row.id;
    return secret;
  }
  std::string dir_;
  std::unique_ptr<Db> db_;
};

TEST_F(AuthenticatorTest, EachCallIsDecidedFromItsOwnToken) {
  const std::string a = Add("tenant-a", kScopeRead), b = Add("tenant-b", kScopeRead);
  int64_t revoked_id = 0;
  const std::string revoked = Add("tenant-a", kScopeRead, 0, &revoked_id);
  const std::string expired = Add("tenant-a", kScopeRead, UnixNowNs() - 1);
  ASSERT_EQ(RevokeToken(*db_, revoked_id, UnixNowNs()), "");
  EXPECT_EQ(RevokeToken(*db_, revoked_id, UnixNowNs()),
            "token " + std::to_string(revoked_id) + " is already revoked");
  EXPECT_EQ(RevokeToken(*db_, 999, UnixNowNs()), "no token with id 999");
  std::string error;
  auto auth = Authenticator::Open({dir_ + "/t.db", false, std::chrono::milliseconds(100)}, &error);
  ASSERT_TRUE(auth) << error;
  const int64_t now = UnixNowNs();
  // Alternating tokens: nothing of one call carries over to the next (the grpc#28809 rule).
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(auth->Authenticate("Bearer " + a, now).principal.tenant, "tenant-a");
    EXPECT_EQ(auth->Authenticate("Bearer " + b, now).principal.tenant, "tenant-b");
  }
  for (const std::string& bad : {std::string(), std::string("Bearer nope"), "Bearer " + revoked,
                                 "Bearer " + expired, std::string("Bearer ") + a + "x", a}) {
    const AuthResult r = auth->Authenticate(bad, now);
    EXPECT_EQ(r.status.code, kUnauthenticated) << bad;
    if (!bad.empty()) {
      EXPECT_EQ(r.status.message.find(a), std::string::npos);
    }
  }
  // A revocation reaches the running authenticator and fires the stream's watch.
  int64_t id = 0;
  const std::string live = Add("tenant-a", kScopeRead, 0, &id);
  ASSERT_EQ(auth->Refresh(), "");
  const AuthResult ok = auth->Authenticate("Bearer " + live, UnixNowNs());
  ASSERT_TRUE(ok.status.ok());
  std::atomic<int> fired{0};
  const uint64_t watch = auth->Watch(ok.principal, [&] { ++fired; });
  ASSERT_EQ(auth->Refresh(), "");
  EXPECT_EQ(fired.load(), 0);
  ASSERT_EQ(RevokeToken(*db_, id, UnixNowNs()), "");
  const auto start = std::chrono::steady_clock::now();
  while (fired.load() == 0 && std::chrono::steady_clock::now() - start < std::chrono::seconds(3))
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(fired.load(), 1);  // by the refresh thread, within ~100 ms
  EXPECT_FALSE(auth->StillValid(ok.principal, UnixNowNs()));
  EXPECT_EQ(auth->Authenticate("Bearer " + live, UnixNowNs()).status.code, kUnauthenticated);
  auth->Unwatch(watch);
}

TEST_F(AuthenticatorTest, NoAuthIsAdminOfDefault) {
  std::string error;
  auto auth = Authenticator::Open({dir_ + "/t.db", true, std::chrono::milliseconds(100)}, &error);
  ASSERT_TRUE(auth);
  const AuthResult r = auth->Authenticate("", UnixNowNs());
  EXPECT_TRUE(r.status.ok());
  EXPECT_EQ(r.principal.tenant, "default");
  EXPECT_EQ(r.principal.scopes, kScopeIngest | kScopeRead | kScopeAdmin);
}

TEST(RateLimiter, BucketRefillsAtTheRate) {
  RateLimiter limiter(/*rate_per_s=*/10, /*burst=*/2);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(limiter.Take(1, false, t0).count(), 0);
  EXPECT_EQ(limiter.Take(1, false, t0).count(), 0);
  EXPECT_GT(limiter.Take(1, false, t0).count(), 0);  // burst used up
  EXPECT_EQ(limiter.Take(2, false, t0).count(), 0);  // another token has its own bucket
  EXPECT_EQ(limiter.Take(1, false, t0 + std::chrono::milliseconds(100)).count(), 0);
  // Reservations queue: each next one waits 100 ms more.
  const auto t1 = t0 + std::chrono::milliseconds(100);
  const auto w1 = limiter.Take(1, true, t1), w2 = limiter.Take(1, true, t1);
  EXPECT_NEAR(std::chrono::duration<double>(w1).count(), 0.1, 1e-6);
  EXPECT_NEAR(std::chrono::duration<double>(w2).count(), 0.2, 1e-6);
  EXPECT_EQ(RateLimiter(0, 0).Take(1, false, t0).count(), 0);  // 0 = off
}

}  // namespace
}  // namespace sightline::server
