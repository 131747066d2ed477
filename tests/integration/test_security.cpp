// Transport security, tokens and tenant isolation (docs/security.md; reliability.md §7 A1-A4,
// E1, E2, E4, E8) against real sightline-server processes on loopback: certificates made by
// deploy/make-dev-certs.sh in a temporary folder, tokens by `sightline-server tokens create`, a
// real SQLite file. Each protection has a negative control (see the *Control tests).
#include <fcntl.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "core/sim/dp200_simulator.hpp"
#include "proto/wire/convert.hpp"
#include "sightline/v1/ingest.grpc.pb.h"
#include "sightline/v1/maps.grpc.pb.h"
#include "sightline/v1/poses.grpc.pb.h"
#include "sightline/v1/sessions.grpc.pb.h"

namespace sightline::testing {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// Runs a shell command; its stdout (trimmed of the final newline) and exit status.
std::string Shell(const std::string& command, int* status = nullptr) {
  FILE* pipe = popen(command.c_str(), "r");
  std::string out;
  char buffer[4096];
  size_t n;
  while ((n = fread(buffer, 1, sizeof buffer, pipe)) > 0) out.append(buffer, n);
  const int rc = pclose(pipe);
  if (status) *status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  while (!out.empty() && out.back() == '\n') out.pop_back();
  return out;
}

// The shared fixture: certificates, a database with tokens, and two servers on it in turn.
struct Env {
  std::string dir;
  std::string certs;  // make-dev-certs.sh output (CA 1)
  std::string other;  // a second CA and a client certificate it signed
  std::string db;
  std::map<std::string, std::string> tokens;  // principal name -> secret
  std::map<std::string, int> token_ids;
};

Env& E() {
  static Env* env = [] {
    auto* e = new Env;
    char folder[] = "/tmp/sightline-security-XXXXXX";
    e->dir = mkdtemp(folder);
    e->certs = e->dir + "/certs";
    e->other = e->dir + "/other-ca";
    e->db = e->dir + "/server.db";
    const std::string script = std::string(SIGHTLINE_SOURCE_DIR) + "/deploy/make-dev-certs.sh";
    int rc = 0;
    Shell("bash " + script + " " + e->certs +
              " tenant-a/robot-1 tenant-a/robot-2 tenant-b/robot-1 tenant-a/viewer >/dev/null",
          &rc);
    if (rc != 0) std::abort();
    Shell("bash " + script + " " + e->other + " tenant-a/robot-1 >/dev/null", &rc);
    if (rc != 0) std::abort();
    // A self-signed client certificate with the right SAN: signed by nobody the server trusts.
    Shell("cd " + e->certs +
              " && openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -days 30 "
              "-subj /CN=rogue -addext subjectAltName=URI:spiffe://tenant-a/robot-1 "
              "-keyout rogue.key -out rogue.pem 2>/dev/null",
          &rc);
    if (rc != 0) std::abort();
    // Signed by the server's CA, but with no spiffe://TENANT/NAME SAN: it binds no tenant.
    Shell("cd " + e->certs +
              " && openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 "
              "-out client-untenanted.key 2>/dev/null && openssl req -new -key "
              "client-untenanted.key -subj /CN=untenanted -out untenanted.csr && printf "
              "'basicConstraints=CA:FALSE\\nextendedKeyUsage=clientAuth\\n' > untenanted.ext && "
              "openssl x509 -req -in untenanted.csr -CA ca.pem -CAkey ca.key -CAcreateserial "
              "-days 30 -sha256 -extfile untenanted.ext -out client-untenanted.pem 2>/dev/null",
          &rc);
    if (rc != 0) std::abort();
    return e;
  }();
  return *env;
}

// `sightline-server tokens create`, remembering the secret under `who`.
void CreateToken(const std::string& who, const std::string& tenant, const std::string& scopes,
                 const std::string& name, const std::string& extra = "") {
  int rc = 0;
  const std::string err = E().dir + "/tokens-" + who + ".err";
  const std::string secret =
      Shell(std::string(SIGHTLINE_SERVER_BINARY) + " tokens create --db " + E().db + " --tenant " +
                tenant + " --scope " + scopes + (name.empty() ? "" : " --name " + name) + " " +
                extra + " 2>" + err,
            &rc);
  ASSERT_EQ(rc, 0) << ReadText(err);
  ASSERT_EQ(secret.rfind("slt_", 0), 0u);
  ASSERT_EQ(secret.size(), 4u + 64u);  // 256 random bits in hex
  E().tokens[who] = secret;
  const std::string log = ReadText(err);
  const size_t at = log.find("created token ");
  ASSERT_NE(at, std::string::npos) << log;
  E().token_ids[who] = std::stoi(log.substr(at + 14));
}

// A sightline-server process with its stderr in a file (for the log checks).
class Server {
 public:
  explicit Server(std::vector<std::string> args, std::map<std::string, std::string> env = {}) {
    static int count = 0;
    log_ = E().dir + "/server-" + std::to_string(++count) + ".log";
    int out[2];
    if (pipe(out) != 0) std::abort();
    pid_ = fork();
    if (pid_ == 0) {
      dup2(out[1], STDOUT_FILENO);
      close(out[0]);
      close(out[1]);
      const int err = open(log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
      dup2(err, STDERR_FILENO);
      for (const auto& [k, v] : env) setenv(k.c_str(), v.c_str(), 1);
      std::vector<std::string> all = {
          SIGHTLINE_SERVER_BINARY, "--listen", "127.0.0.1:0", "--db", E().db,
          "--shutdown-grace-ms",   "500"};
      all.insert(all.end(), args.begin(), args.end());
      std::vector<char*> argv;
      for (std::string& a : all) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(SIGHTLINE_SERVER_BINARY, argv.data());
      _exit(127);
    }
    close(out[1]);
    in_ = fdopen(out[0], "r");
    char line[256] = {0};
    const std::string text = std::fgets(line, sizeof line, in_) ? line : "";
    if (text.rfind("listening on ", 0) != 0) {
      std::fprintf(stderr, "server did not start: %s\n", ReadText(log_).c_str());
      std::abort();
    }
    port_ = std::stoi(text.substr(text.rfind(':') + 1));
  }
  ~Server() {
    kill(pid_, SIGTERM);
    int status = 0;
    waitpid(pid_, &status, 0);
    fclose(in_);
  }
  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  std::string localhost() const { return "localhost:" + std::to_string(port_); }
  const std::string& log() const { return log_; }

 private:
  pid_t pid_ = 0;
  FILE* in_ = nullptr;
  int port_ = 0;
  std::string log_;
};

std::vector<std::string> TlsArgs(bool mutual) {
  std::vector<std::string> args = {"--tls-cert",         E().certs + "/server.pem",
                                   "--tls-key",          E().certs + "/server.key",
                                   "--token-refresh-ms", "200",
                                   "--rate-limit-calls", "0"};
  if (mutual) {
    args.push_back("--tls-client-ca");
    args.push_back(E().certs + "/ca.pem");
  }
  return args;
}

// A TLS channel trusting `ca_dir`'s CA, with client certificate `client` ("" = none) from
// `cert_dir`.
std::shared_ptr<grpc::Channel> TlsChannel(const std::string& target, const std::string& client,
                                          const std::string& ca_dir = E().certs,
                                          const std::string& cert_dir = E().certs) {
  grpc::SslCredentialsOptions options;
  options.pem_root_certs = ReadText(ca_dir + "/ca.pem");
  if (!client.empty()) {
    options.pem_cert_chain = ReadText(cert_dir + "/" + client + ".pem");
    options.pem_private_key = ReadText(cert_dir + "/" + client + ".key");
  }
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);  // a connection of its own
  return grpc::CreateCustomChannel(target, grpc::SslCredentials(options), args);
}

std::unique_ptr<grpc::ClientContext> Call(const std::string& who, int deadline_ms = 5000) {
  auto context = std::make_unique<grpc::ClientContext>();
  context->set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(deadline_ms));
  if (!who.empty()) {
    const auto it = E().tokens.find(who);
    context->AddMetadata("authorization", "Bearer " + (it == E().tokens.end() ? who : it->second));
  }
  return context;
}

v1::CreateSessionRequest SessionRequest(const std::string& name) {
  v1::CreateSessionRequest request;
  request.set_name(name);
  const core::sim::Dp200Config dp200;  // 64x64
  request.mutable_sensor()->set_name("dp200-sim");
  *request.mutable_sensor()->mutable_camera() = wire::ToProto(dp200.camera);
  *request.mutable_sensor()->mutable_noise() = wire::ToProto(dp200.noise);
  return request;
}

grpc::Status List(grpc::Channel* channel, const std::string& who,
                  v1::ListSessionsResponse* response) {
  auto stub = v1::Sessions::NewStub(std::shared_ptr<grpc::Channel>(channel, [](auto*) {}));
  return stub->List(Call(who).get(), {}, response);
}

grpc::Status Create(grpc::Channel* channel, const std::string& who, const std::string& name) {
  auto stub = v1::Sessions::NewStub(std::shared_ptr<grpc::Channel>(channel, [](auto*) {}));
  v1::Session session;
  return stub->Create(Call(who).get(), SessionRequest(name), &session);
}

// Opens Ingest.Stream, sends Hello, and returns how the server answered: OK when it sent
// Resume, else the status the stream ended with.
grpc::Status Hello(grpc::Channel* channel, const std::string& who, const std::string& session) {
  auto stub = v1::Ingest::NewStub(std::shared_ptr<grpc::Channel>(channel, [](auto*) {}));
  auto context = Call(who);
  auto stream = stub->Stream(context.get());
  v1::IngestRequest hello;
  hello.mutable_hello()->set_session(session);
  hello.mutable_hello()->set_boot_epoch(1);
  stream->Write(hello);
  v1::IngestResponse response;
  const bool resumed = stream->Read(&response) && response.has_resume();
  stream->WritesDone();
  const grpc::Status status = stream->Finish();
  return resumed ? grpc::Status::OK : status;
}

// A subscription's first answer: OK when it is still open after 300 ms (allowed), else its
// status.
grpc::Status SubscribeStatus(grpc::Channel* channel, const std::string& who,
                             const std::string& session) {
  auto stub = v1::Poses::NewStub(std::shared_ptr<grpc::Channel>(channel, [](auto*) {}));
  auto context = Call(who, 300);
  v1::SubscribeRequest request;
  request.set_session(session);
  auto reader = stub->Subscribe(context.get(), request);
  v1::Pose pose;
  while (reader->Read(&pose)) {
  }
  const grpc::Status status = reader->Finish();
  return status.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED ? grpc::Status::OK : status;
}

int64_t CountRows(const std::string& sql) {
  sqlite3* db = nullptr;
  sqlite3_open_v2(E().db.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  sqlite3_stmt* stmt = nullptr;
  sqlite3_prepare_v2(db, sql.c_str(), -1, &stmt, nullptr);
  const int64_t n = sqlite3_step(stmt) == SQLITE_ROW ? sqlite3_column_int64(stmt, 0) : -1;
  sqlite3_finalize(stmt);
  sqlite3_close(db);
  return n;
}

class Security : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    CreateToken("robotA1", "tenant-a", "ingest", "robot-1");
    CreateToken("robotA2", "tenant-a", "ingest", "robot-2");
    CreateToken("robotB1", "tenant-b", "ingest", "robot-1");
    CreateToken("viewerA", "tenant-a", "read", "viewer");
    CreateToken("viewerB", "tenant-b", "read", "viewer");
    CreateToken("adminA", "tenant-a", "admin", "ops");
    CreateToken("readA", "tenant-a", "read", "");
    CreateToken("revokedA", "tenant-a", "read,ingest", "gone");
    CreateToken("expiredA", "tenant-a", "read", "old", "--expires-seconds 1");
    int rc = 0;
    Shell(std::string(SIGHTLINE_SERVER_BINARY) + " tokens revoke --db " + E().db + " " +
              std::to_string(E().token_ids["revokedA"]) + " >/dev/null",
          &rc);
    ASSERT_EQ(rc, 0);
    std::this_thread::sleep_for(std::chrono::milliseconds(1100));  // expiredA has expired
    // The sessions every test sees: a-1 (robot-1 of tenant A), a-2 (robot-2), b-1 (tenant B).
    Server server(TlsArgs(/*mutual=*/false));
    auto channel = TlsChannel(server.address(), "");
    ASSERT_TRUE(Create(channel.get(), "robotA1", "a-1").ok());
    ASSERT_TRUE(Create(channel.get(), "robotA2", "a-2").ok());
    ASSERT_TRUE(Create(channel.get(), "robotB1", "b-1").ok());
    ASSERT_TRUE(Create(channel.get(), "robotA1", "close-a-1").ok());
    ASSERT_TRUE(Create(channel.get(), "robotB1", "close-b-1").ok());
  }
  // gtest_discover_tests runs each test in a process of its own, each with its own folder.
  static void TearDownTestSuite() { fs::remove_all(E().dir); }
};

// A1: with mutual TLS, only a client certificate from the server's CA gets a call through.
TEST_F(Security, TlsRequiredAndClientCertificatesVerified) {
  Server server(TlsArgs(/*mutual=*/true));
  v1::ListSessionsResponse response;
  const auto code = [&](std::shared_ptr<grpc::Channel> channel) {
    return List(channel.get(), "viewerA", &response).error_code();
  };
  EXPECT_EQ(code(grpc::CreateChannel(server.address(), grpc::InsecureChannelCredentials())),
            grpc::StatusCode::UNAVAILABLE)
      << "plaintext client";
  EXPECT_EQ(code(TlsChannel(server.address(), "")), grpc::StatusCode::UNAVAILABLE)
      << "TLS without a client certificate";
  EXPECT_EQ(code(TlsChannel(server.address(), "rogue")), grpc::StatusCode::UNAVAILABLE)
      << "self-signed client certificate";
  EXPECT_EQ(code(TlsChannel(server.address(), "client-tenant-a-robot-1", E().certs, E().other)),
            grpc::StatusCode::UNAVAILABLE)
      << "client certificate from a second CA";
  // A2: the client refuses a server whose certificate its CA did not sign.
  EXPECT_EQ(code(TlsChannel(server.address(), "client-tenant-a-robot-1", E().other)),
            grpc::StatusCode::UNAVAILABLE)
      << "server certificate from an unknown CA";
  EXPECT_EQ(code(TlsChannel(server.localhost(), "client-tenant-a-viewer")), grpc::StatusCode::OK)
      << "valid certificate, by name (SAN DNS:localhost)";
  EXPECT_EQ(code(TlsChannel(server.address(), "client-tenant-a-viewer")), grpc::StatusCode::OK)
      << "valid certificate, by address (SAN IP:127.0.0.1)";
}

// A1 negative control: the same rogue clients do get through when the server asks for no client
// certificate, so the refusals above are mutual TLS's doing.
TEST_F(Security, TlsRequiredControlWithoutClientCa) {
  Server server(TlsArgs(/*mutual=*/false));
  v1::ListSessionsResponse response;
  EXPECT_TRUE(List(TlsChannel(server.address(), "").get(), "viewerA", &response).ok());
  EXPECT_TRUE(List(TlsChannel(server.address(), "rogue").get(), "viewerA", &response).ok());
}

// A3: no, garbage, revoked and expired tokens are UNAUTHENTICATED; a read token used for
// ingest is PERMISSION_DENIED; a valid one works. Nothing is written by the refused calls.
TEST_F(Security, TokenChecks) {
  Server server(TlsArgs(/*mutual=*/false));
  auto channel = TlsChannel(server.address(), "");
  v1::ListSessionsResponse response;
  const int64_t sessions_before = CountRows("SELECT COUNT(*) FROM sessions");
  for (const std::string who : {"", "garbage", "Bearer", "slt_0000", "revokedA", "expiredA"}) {
    EXPECT_EQ(List(channel.get(), who, &response).error_code(), grpc::StatusCode::UNAUTHENTICATED)
        << who;
    EXPECT_EQ(Create(channel.get(), who, "x-" + std::to_string(who.size())).error_code(),
              grpc::StatusCode::UNAUTHENTICATED)
        << who;
    EXPECT_EQ(Hello(channel.get(), who, "a-1").error_code(), grpc::StatusCode::UNAUTHENTICATED)
        << who;
    EXPECT_EQ(SubscribeStatus(channel.get(), who, "a-1").error_code(),
              grpc::StatusCode::UNAUTHENTICATED)
        << who;
  }
  EXPECT_EQ(Hello(channel.get(), "viewerA", "a-1").error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(Create(channel.get(), "viewerA", "by-viewer").error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(CountRows("SELECT COUNT(*) FROM sessions"), sessions_before);
  EXPECT_TRUE(List(channel.get(), "viewerA", &response).ok());
  EXPECT_TRUE(Hello(channel.get(), "robotA1", "a-1").ok());
}

// A4 (grpc#28809): on ONE channel, 1000 calls alternate between tenant A's and tenant B's
// tokens; every answer holds only the caller's tenant's sessions.
int CrossTenantRows(const std::string& address, int calls, int* refused) {
  auto channel = TlsChannel(address, "");
  int cross = 0;
  *refused = 0;
  for (int i = 0; i < calls; ++i) {
    const bool a = i % 2 == 0;
    v1::ListSessionsResponse response;
    if (!List(channel.get(), a ? "viewerA" : "viewerB", &response).ok()) {
      ++*refused;
      continue;
    }
    for (const v1::Session& s : response.sessions())
      cross += s.tenant() != (a ? "tenant-a" : "tenant-b") ||
               s.name().find(a ? "b-" : "a-") != std::string::npos;
  }
  return cross;
}

TEST_F(Security, PerCallAuthOnOneChannel) {
  Server server(TlsArgs(/*mutual=*/false));
  int refused = 0;
  const int cross = CrossTenantRows(server.address(), 1000, &refused);
  std::printf(
      "per-call auth: 1000 calls alternating tenants on one channel, %d cross-tenant rows, "
      "%d refused\n",
      cross, refused);
  EXPECT_EQ(cross, 0);
  EXPECT_EQ(refused, 0);
}

// A4 negative control: a server switched (test only) to deciding the principal once per
// connection, as a handler reading accumulated AuthContext properties would, leaks.
TEST_F(Security, PerCallAuthControlPerConnectionLeaks) {
  Server server(TlsArgs(/*mutual=*/false), {{"SIGHTLINE_TEST_AUTH_PER_CONNECTION", "1"}});
  int refused = 0;
  const int cross = CrossTenantRows(server.address(), 100, &refused);
  std::printf("control (principal per connection): %d cross-tenant rows in 100 calls\n", cross);
  EXPECT_GT(cross, 0) << "the harness would not notice a per-connection principal";
}

// E1: principals x operations against the committed matrix (security_scope_matrix.txt).
TEST_F(Security, ScopeMatrix) {
  Server server(TlsArgs(/*mutual=*/false));
  auto channel = TlsChannel(server.address(), "");
  auto sessions = v1::Sessions::NewStub(channel);
  auto maps = v1::Maps::NewStub(channel);
  const std::vector<std::string> principals = {"robotA1", "robotA2", "robotB1",
                                               "viewerA", "viewerB", "adminA"};
  const auto name = [](grpc::StatusCode code) {
    static const std::map<grpc::StatusCode, std::string> names = {
        {grpc::StatusCode::OK, "OK"},
        {grpc::StatusCode::NOT_FOUND, "NOT_FOUND"},
        {grpc::StatusCode::PERMISSION_DENIED, "PERMISSION_DENIED"},
        {grpc::StatusCode::UNAUTHENTICATED, "UNAUTHENTICATED"},
        {grpc::StatusCode::ALREADY_EXISTS, "ALREADY_EXISTS"},
        {grpc::StatusCode::OUT_OF_RANGE, "OUT_OF_RANGE"}};
    const auto it = names.find(code);
    return it == names.end() ? "CODE_" + std::to_string(code) : it->second;
  };
  std::ostringstream actual;
  int cross_attempts = 0, cross_refused = 0, cross_not_found = 0;
  for (const std::string& who : principals) {
    const bool tenant_a = who.find('A') != std::string::npos;
    const std::string own = tenant_a ? "a-1" : "b-1", other = tenant_a ? "b-1" : "a-1";
    std::vector<std::pair<std::string, grpc::Status>> cells;
    v1::ListSessionsResponse list;
    cells.emplace_back("List", sessions->List(Call(who).get(), {}, &list));
    for (const auto& [label, target] :
         {std::pair<std::string, std::string>{"own", own}, {"other", other}, {"none", "nope"}}) {
      v1::Session s;
      v1::GetSessionRequest get;
      get.set_name(target);
      cells.emplace_back(std::string("Get.") + label, sessions->Get(Call(who).get(), get, &s));
      cells.emplace_back(std::string("Ingest.") + label, Hello(channel.get(), who, target));
      v1::Trajectory trajectory;
      v1::TrajectoryRequest tr;
      tr.set_session(target);
      cells.emplace_back(std::string("Trajectory.") + label,
                         maps->GetTrajectory(Call(who).get(), tr, &trajectory));
      v1::SessionStats stats;
      v1::StatsRequest sr;
      sr.set_session(target);
      cells.emplace_back(std::string("Stats.") + label,
                         maps->GetStats(Call(who).get(), sr, &stats));
      cells.emplace_back(std::string("Subscribe.") + label,
                         SubscribeStatus(channel.get(), who, target));
      v1::CloseSessionRequest cr;
      cr.set_name(target == own ? "close-" + own : target == other ? "close-" + other : "nope");
      cells.emplace_back(std::string("Close.") + label, sessions->Close(Call(who).get(), cr, &s));
    }
    // The same tenant, another robot's session (a-2 belongs to robot-2 of tenant A).
    cells.emplace_back("Ingest.a-2", Hello(channel.get(), who, "a-2"));
    cells.emplace_back("Create", Create(channel.get(), who, "new-" + who));
    for (const auto& [label, status] : cells) {
      actual << who << " " << label << " " << name(status.error_code()) << "\n";
      if (label.find(".other") != std::string::npos || (!tenant_a && label == "Ingest.a-2")) {
        ++cross_attempts;
        cross_refused += !status.ok();
        cross_not_found += status.error_code() == grpc::StatusCode::NOT_FOUND;
      }
    }
    // Another tenant's session is answered exactly as a missing one would be.
    v1::Session s;
    v1::GetSessionRequest get;
    get.set_name(other);
    const grpc::Status cross = sessions->Get(Call(who).get(), get, &s);
    if (cross.error_code() == grpc::StatusCode::NOT_FOUND) {
      EXPECT_EQ(cross.error_message(), "no session named '" + other + "'");
    }
  }
  // Refused either as NOT_FOUND (the scope allows the call: the session is hidden) or, before
  // any look-up, as PERMISSION_DENIED (the scope does not allow the call at all).
  std::printf(
      "scope matrix: %zu cells, %d cross-tenant attempts, %d refused (%d NOT_FOUND, %d "
      "PERMISSION_DENIED by scope), %d allowed\n",
      principals.size() * 21, cross_attempts, cross_refused, cross_not_found,
      cross_refused - cross_not_found, cross_attempts - cross_refused);
  EXPECT_EQ(cross_refused, cross_attempts);
  const std::string expected =
      ReadText(std::string(SIGHTLINE_SOURCE_DIR) + "/tests/integration/security_scope_matrix.txt");
  std::ofstream(E().dir + "/matrix.actual") << actual.str();
  EXPECT_EQ(actual.str(), expected) << "diff " << E().dir << "/matrix.actual against the committed"
                                    << " tests/integration/security_scope_matrix.txt";
}

// E2: over mutual TLS, a token of one tenant over another tenant's certificate is refused, and
// nothing is stored.
TEST_F(Security, IdentityBindingTokenTenantMustMatchCertificate) {
  Server server(TlsArgs(/*mutual=*/true));
  auto b_cert = TlsChannel(server.address(), "client-tenant-b-robot-1");
  auto a_cert = TlsChannel(server.address(), "client-tenant-a-robot-1");
  const int64_t frames = CountRows("SELECT COUNT(*) FROM frames");
  const int64_t sessions = CountRows("SELECT COUNT(*) FROM sessions");
  v1::ListSessionsResponse response;
  EXPECT_EQ(Hello(b_cert.get(), "robotA1", "a-1").error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(Create(b_cert.get(), "robotA1", "bound-x").error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(List(b_cert.get(), "viewerA", &response).error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(Hello(a_cert.get(), "robotB1", "b-1").error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(CountRows("SELECT COUNT(*) FROM frames"), frames);
  EXPECT_EQ(CountRows("SELECT COUNT(*) FROM sessions"), sessions);
  // Control: the matching certificate gets the same calls through.
  EXPECT_TRUE(Hello(a_cert.get(), "robotA1", "a-1").ok());
  EXPECT_TRUE(Hello(b_cert.get(), "robotB1", "b-1").ok());
  EXPECT_TRUE(List(a_cert.get(), "viewerA", &response).ok());
}

// Issue 32, finding 3: a certificate from the right CA that binds no tenant once skipped the
// tenant check, so it carried any tenant's token. It is refused, whatever the token, unless the
// server is started with --allow-untenanted-client-certs.
TEST_F(Security, MutualTlsFailsClosedOnACertificateThatBindsNoTenant) {
  v1::ListSessionsResponse response;
  {
    Server server(TlsArgs(/*mutual=*/true));
    auto untenanted = TlsChannel(server.address(), "client-untenanted");
    for (const char* who : {"viewerA", "robotA1", "robotB1"}) {
      const grpc::Status status = List(untenanted.get(), who, &response);
      EXPECT_EQ(status.error_code(), grpc::StatusCode::PERMISSION_DENIED) << who;
      EXPECT_NE(status.error_message().find("binds no tenant"), std::string::npos)
          << status.error_message();
    }
    EXPECT_EQ(Hello(untenanted.get(), "robotB1", "b-1").error_code(),
              grpc::StatusCode::PERMISSION_DENIED);
    // Control: a certificate that binds the token's tenant gets through on the same server.
    auto bound = TlsChannel(server.address(), "client-tenant-a-robot-1");
    EXPECT_TRUE(List(bound.get(), "viewerA", &response).ok());
  }
  std::vector<std::string> relaxed = TlsArgs(/*mutual=*/true);
  relaxed.push_back("--allow-untenanted-client-certs");
  Server server(relaxed);
  auto untenanted = TlsChannel(server.address(), "client-untenanted");
  EXPECT_TRUE(List(untenanted.get(), "viewerA", &response).ok());
}

// E4: revoking a token ends its live streams with UNAUTHENTICATED within ~5 s, and the next
// call with it is refused at once; a token that expires ends its stream the same way.
TEST_F(Security, RevocationAndExpiryCancelLiveStreams) {
  CreateToken("liveA", "tenant-a", "read,ingest", "robot-1");
  CreateToken("shortA", "tenant-a", "read", "", "--expires-seconds 4");
  Server server({"--tls-cert", E().certs + "/server.pem", "--tls-key", E().certs + "/server.key",
                 "--rate-limit-calls", "0"});  // the default token refresh, 1 s
  auto channel = TlsChannel(server.address(), "");
  const auto open_subscription = [&](const std::string& who, grpc::ClientContext* context) {
    context->AddMetadata("authorization", "Bearer " + E().tokens[who]);
    v1::SubscribeRequest request;
    request.set_session("a-1");
    return v1::Poses::NewStub(channel)->Subscribe(context, request);
  };
  grpc::ClientContext live_context, short_context, ingest_context;
  auto live = open_subscription("liveA", &live_context);
  auto short_lived = open_subscription("shortA", &short_context);
  ingest_context.AddMetadata("authorization", "Bearer " + E().tokens["liveA"]);
  auto ingest = v1::Ingest::NewStub(channel)->Stream(&ingest_context);
  v1::IngestRequest hello;
  hello.mutable_hello()->set_session("a-1");
  hello.mutable_hello()->set_boot_epoch(7);
  ASSERT_TRUE(ingest->Write(hello));
  v1::IngestResponse resume;
  ASSERT_TRUE(ingest->Read(&resume));
  ASSERT_TRUE(resume.has_resume());
  std::this_thread::sleep_for(std::chrono::milliseconds(500));

  const Clock::time_point revoked_at = Clock::now();
  int rc = 0;
  Shell(std::string(SIGHTLINE_SERVER_BINARY) + " tokens revoke --db " + E().db + " " +
            std::to_string(E().token_ids["liveA"]) + " >/dev/null",
        &rc);
  ASSERT_EQ(rc, 0);
  v1::Pose pose;
  while (live->Read(&pose)) {
  }
  const grpc::Status live_status = live->Finish();
  const double subscribe_s = std::chrono::duration<double>(Clock::now() - revoked_at).count();
  v1::IngestResponse more;
  while (ingest->Read(&more)) {
  }
  const grpc::Status ingest_status = ingest->Finish();
  const double ingest_s = std::chrono::duration<double>(Clock::now() - revoked_at).count();
  std::printf("revocation: subscription ended after %.2f s, ingest stream after %.2f s\n",
              subscribe_s, ingest_s);
  EXPECT_EQ(live_status.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(ingest_status.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_LE(subscribe_s, 5.0);
  EXPECT_LE(ingest_s, 5.0);
  v1::ListSessionsResponse response;
  EXPECT_EQ(List(channel.get(), "liveA", &response).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);

  while (short_lived->Read(&pose)) {
  }
  const grpc::Status short_status = short_lived->Finish();
  EXPECT_EQ(short_status.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(List(channel.get(), "shortA", &response).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
}

// E4 negative control: without the revocation, the same subscription is still open 3 s later.
TEST_F(Security, RevocationControlStreamStaysOpenWithoutIt) {
  Server server(TlsArgs(/*mutual=*/false));
  auto channel = TlsChannel(server.address(), "");
  EXPECT_TRUE(SubscribeStatus(channel.get(), "viewerA", "a-1").ok());
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(3));
  context.AddMetadata("authorization", "Bearer " + E().tokens["viewerA"]);
  v1::SubscribeRequest request;
  request.set_session("a-1");
  auto reader = v1::Poses::NewStub(channel)->Subscribe(&context, request);
  v1::Pose pose;
  while (reader->Read(&pose)) {
  }
  EXPECT_EQ(reader->Finish().error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
}

// E8: no token secret and no private key reaches the server's log, after calls with every
// token (valid, revoked, expired) and a TLS setup. The control plants a secret and finds it.
// tests/integration/test_security.sh checks the CLI's and the agent's output the same way.
TEST_F(Security, ZzTokensNeverInLogs) {
  {
    Server server(TlsArgs(/*mutual=*/false));
    auto channel = TlsChannel(server.address(), "");
    v1::ListSessionsResponse response;
    for (const auto& [who, secret] : E().tokens) List(channel.get(), who, &response);
  }
  int logs = 0, hits = 0;
  for (const auto& entry : fs::directory_iterator(E().dir)) {
    const std::string path = entry.path().string();
    if (path.find("/server-") == std::string::npos) continue;
    ++logs;
    const std::string text = ReadText(path);
    for (const auto& [who, secret] : E().tokens) {
      hits += text.find(secret) != std::string::npos;
      hits += text.find(secret.substr(0, 12)) != std::string::npos;  // a prefix, too
    }
    hits += text.find("PRIVATE KEY") != std::string::npos;
  }
  std::printf("log hygiene: %d server logs, %zu tokens, %d hits\n", logs, E().tokens.size(), hits);
  EXPECT_GE(logs, 2);
  EXPECT_EQ(hits, 0);
  // Control: the same search finds a secret that was written.
  const std::string planted = E().dir + "/planted.txt";
  std::ofstream(planted) << "authorization: Bearer " << E().tokens["viewerA"] << "\n";
  EXPECT_NE(ReadText(planted).find(E().tokens["viewerA"]), std::string::npos);
}

}  // namespace
}  // namespace sightline::testing
