#include <arpa/inet.h>
#include <grpcpp/security/server_credentials.h>
#include <grpcpp/server.h>
#include <grpcpp/server_builder.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include "clients/client/call.hpp"
#include "clients/client/channel.hpp"
#include "sightline/v1/sessions.grpc.pb.h"

namespace sightline::client {
namespace {

// The test servers here listen in plaintext on loopback.
wire::ChannelSecurity Plaintext() {
  wire::ChannelSecurity security;
  security.plaintext = true;
  return security;
}

CallOptions Options(int port, int deadline_ms) {
  return {ServerAddress{"127.0.0.1", port}, deadline_ms, Plaintext()};
}

TEST(ParseServerAddress, ReadsHostAndPort) {
  const ServerAddressParse a = ParseServerAddress("127.0.0.1:50051");
  ASSERT_TRUE(a.ok()) << a.error;
  EXPECT_EQ(a.address.host, "127.0.0.1");
  EXPECT_EQ(a.address.port, 50051);
  EXPECT_EQ(a.address.Target(), "127.0.0.1:50051");
  const ServerAddressParse b = ParseServerAddress("map-server.local:1");
  ASSERT_TRUE(b.ok()) << b.error;
  EXPECT_EQ(b.address.Target(), "map-server.local:1");
  const ServerAddressParse c = ParseServerAddress("[::1]:65535");
  ASSERT_TRUE(c.ok()) << c.error;
  EXPECT_EQ(c.address.host, "::1");
  EXPECT_EQ(c.address.Target(), "[::1]:65535");
}

TEST(ParseServerAddress, RefusesWhatIsNotHostColonPort) {
  for (const char* text :
       {"", "localhost", ":50051", "localhost:", "localhost:0", "localhost:65536",
        "localhost:50051x", "localhost:-1", "::1:50051", "a b:1", "[]:1", "http://host:1"})
    EXPECT_FALSE(ParseServerAddress(text).ok()) << "'" << text << "' parsed";
  EXPECT_NE(ParseServerAddress("::1:50051").error.find("brackets"), std::string::npos);
}

TEST(DescribeError, OneLinePerCode) {
  const CallOptions options = Options(50051, 5000);
  EXPECT_EQ(
      DescribeError(grpc::Status(grpc::StatusCode::UNAVAILABLE, "failed to connect"), options),
      "cannot reach the server at 127.0.0.1:50051 (is sightline-server running?)");
  EXPECT_EQ(
      DescribeError(grpc::Status(grpc::StatusCode::NOT_FOUND, "no session named 'x'"), options),
      "no session named 'x'");
  EXPECT_EQ(DescribeError(grpc::Status(grpc::StatusCode::NOT_FOUND, ""), options), "NOT_FOUND");
  EXPECT_EQ(DescribeError(grpc::Status(grpc::StatusCode::DEADLINE_EXCEEDED, "Deadline Exceeded"),
                          Options(50051, 250)),
            "the server did not answer within 250 ms");
  EXPECT_EQ(DescribeError(grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "bad box"), options),
            "INVALID_ARGUMENT: bad box");
  EXPECT_EQ(DescribeError(grpc::Status(grpc::StatusCode::FAILED_PRECONDITION,
                                       "session 's1' is closed\nsince 12:00"),
                          options),
            "FAILED_PRECONDITION: session 's1' is closed since 12:00");
  EXPECT_EQ(DescribeError(grpc::Status(grpc::StatusCode::INTERNAL, ""), options), "INTERNAL");
  // An unnamed code (within the enum's range: 42 would be undefined behaviour, UBSan says).
  EXPECT_EQ(DescribeError(grpc::Status(static_cast<grpc::StatusCode>(20), "odd"), options),
            "CODE_20: odd");
}

// A Sessions service that knows no session, and answers "slow" only after 2 s.
class FakeSessions final : public v1::Sessions::Service {
  grpc::Status Get(grpc::ServerContext* context, const v1::GetSessionRequest* request,
                   v1::Session* response) override {
    if (request->name() == "slow") {
      const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(2);
      while (std::chrono::steady_clock::now() < until && !context->IsCancelled())
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      response->set_name("slow");
      return grpc::Status::OK;
    }
    return grpc::Status(grpc::StatusCode::NOT_FOUND, "no session named '" + request->name() + "'");
  }
};

class LiveServer : public ::testing::Test {
 protected:
  void SetUp() override {
    grpc::ServerBuilder builder;
    builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port_);
    builder.RegisterService(&service_);
    server_ = builder.BuildAndStart();
    ASSERT_TRUE(server_);
    ASSERT_GT(port_, 0);
  }
  void TearDown() override {
    if (server_) server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(1));
  }
  grpc::Status Get(const CallOptions& options, const std::string& name) {
    const auto stub = v1::Sessions::NewStub(MakeChannel(options.server, options.security));
    const auto context = MakeCallContext(options.deadline_ms);
    v1::GetSessionRequest request;
    request.set_name(name);
    v1::Session session;
    return stub->Get(context.get(), request, &session);
  }

  FakeSessions service_;
  std::unique_ptr<grpc::Server> server_;
  int port_ = 0;
};

TEST_F(LiveServer, PassesTheServersNotFoundMessage) {
  const CallOptions options = Options(port_, 5000);
  const grpc::Status status = Get(options, "nope");
  EXPECT_EQ(status.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(DescribeError(status, options), "no session named 'nope'");
}

TEST_F(LiveServer, TheDeadlineEndsASlowCall) {
  const CallOptions options = Options(port_, 300);
  const auto start = std::chrono::steady_clock::now();
  const grpc::Status status = Get(options, "slow");
  const double waited_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
  EXPECT_EQ(DescribeError(status, options), "the server did not answer within 300 ms");
  EXPECT_LT(waited_s, 1.5);  // the server would answer after 2 s; 0.3 s plus a loaded machine
}

TEST_F(LiveServer, WaitForConnectionSucceeds) {
  EXPECT_TRUE(WaitForConnection(*MakeChannel({"127.0.0.1", port_}, Plaintext()), 2000).ok());
}

// A port nothing listens on: bound, never listened, then closed (another process could take it
// in between; on a test machine that is rare enough).
int UnusedPort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t length = sizeof address;
  if (bind(fd, reinterpret_cast<sockaddr*>(&address), length) != 0 ||
      getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length) != 0) {
    close(fd);
    return 0;
  }
  close(fd);
  return ntohs(address.sin_port);
}

TEST(NoServer, CallsFailFastAsUnavailable) {
  const int port = UnusedPort();
  ASSERT_GT(port, 0);
  const CallOptions options = Options(port, 5000);
  const auto stub = v1::Sessions::NewStub(MakeChannel(options.server, options.security));
  const auto context = MakeCallContext(options.deadline_ms);
  v1::ListSessionsResponse response;
  const auto start = std::chrono::steady_clock::now();
  const grpc::Status status = stub->List(context.get(), v1::ListSessionsRequest(), &response);
  const double waited_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_EQ(DescribeError(status, options),
            "cannot reach the server at 127.0.0.1:" + std::to_string(port) +
                " (is sightline-server running?)");
  EXPECT_LT(waited_s, 2.0);  // refused on loopback: immediate, well inside the 5 s deadline
  EXPECT_EQ(WaitForConnection(*MakeChannel(options.server, options.security), 5000).error_code(),
            grpc::StatusCode::UNAVAILABLE);
}

TEST(SilentServer, WaitForConnectionTimesOut) {
  // Accepts TCP connections but never speaks HTTP/2: neither ready nor refused.
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t length = sizeof address;
  ASSERT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&address), length), 0);
  ASSERT_EQ(listen(fd, 8), 0);
  ASSERT_EQ(getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length), 0);
  const int port = ntohs(address.sin_port);
  const auto start = std::chrono::steady_clock::now();
  const grpc::Status status =
      WaitForConnection(*MakeChannel({"127.0.0.1", port}, Plaintext()), 300);
  const double waited_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  close(fd);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
  EXPECT_GT(waited_s, 0.25);
  EXPECT_LT(waited_s, 1.5);
}

}  // namespace
}  // namespace sightline::client
