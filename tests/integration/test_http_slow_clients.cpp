// The HTTP gateway against slow and idle clients (issue 32, finding 4): a real sightline-server
// with --http on loopback, raw TCP connections that send a request head one line at a time or
// nothing at all, and /healthz asked beside them. Before the gate, 24 such connections held every
// request thread and /healthz waited 18.6 s.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "tests/integration/server_process.hpp"

namespace sightline {
namespace {

using Clock = std::chrono::steady_clock;
using testing::ServerProcess;

int Connect(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    close(fd);
    return -1;
  }
  return fd;
}

// Whether the server closed `fd` within `timeout` (a read gives 0 or an error).
bool ClosedWithin(int fd, std::chrono::milliseconds timeout) {
  pollfd p{fd, POLLIN, 0};
  if (poll(&p, 1, static_cast<int>(timeout.count())) <= 0) return false;
  char byte;
  return recv(fd, &byte, 1, MSG_DONTWAIT) <= 0;
}

int HttpPort(ServerProcess& server) {
  const std::string line = server.NextStdoutLine();
  EXPECT_EQ(line.rfind("http on ", 0), 0u) << line;
  return std::stoi(line.substr(line.rfind(':') + 1));
}

// The time /healthz takes on a fresh connection, or a negative value when it fails.
double HealthzMs(int port) {
  httplib::Client client("127.0.0.1", port);
  client.set_connection_timeout(20);
  client.set_read_timeout(20);
  const auto start = Clock::now();
  const httplib::Result r = client.Get("/healthz");
  const double ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  return r && r->status == 200 && r->body == "ok\n" ? ms : -1;
}

TEST(HttpGateway, AHundredSlowAndAHundredIdleClientsDoNotStallHealthz) {
  ServerProcess server("", 0,
                       {"--http", "127.0.0.1:0", "--http-head-timeout-ms", "3000",
                        "--http-idle-timeout-ms", "60000"});
  const int port = HttpPort(server);
  ASSERT_GT(HealthzMs(port), 0);
  std::vector<int> slow, idle;
  for (int i = 0; i < 100; ++i) {
    slow.push_back(Connect(port));
    idle.push_back(Connect(port));
    ASSERT_GE(slow.back(), 0);
    ASSERT_GE(idle.back(), 0);
    ASSERT_GT(send(slow.back(), "GET /healthz HTTP/1.1\r\n", 23, MSG_NOSIGNAL), 0);
  }
  // The slow ones go on with one header line each 500 ms, never ending the head.
  std::atomic<bool> done{false};
  std::thread dribble([&] {
    for (int line = 0; !done; ++line) {
      for (const int fd : slow) {
        const std::string header = "X-Slow-" + std::to_string(line) + ": 1\r\n";
        (void)send(fd, header.data(), header.size(), MSG_NOSIGNAL);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));
  std::vector<double> ms;
  for (int i = 0; i < 5; ++i) ms.push_back(HealthzMs(port));
  for (const double m : ms) EXPECT_GT(m, 0) << "healthz failed beside the slow clients";
  std::sort(ms.begin(), ms.end());
  std::printf("healthz beside 100 slow and 100 idle connections: median %.1f ms, max %.1f ms\n",
              ms[2], ms[4]);
  // The target is 100 ms; the bound leaves room for a loaded CI machine (it was 18.6 s).
  EXPECT_LT(ms[2], 1000);
  // A head that does not end within --http-head-timeout-ms is cut off; the idle ones stay (their
  // idle timeout is a minute here).
  int slow_closed = 0;
  for (const int fd : slow) slow_closed += ClosedWithin(fd, std::chrono::milliseconds(4000));
  done = true;
  dribble.join();
  EXPECT_EQ(slow_closed, 100);
  int idle_closed = 0;
  for (const int fd : idle) idle_closed += ClosedWithin(fd, std::chrono::milliseconds(0));
  EXPECT_EQ(idle_closed, 0);
  for (const int fd : slow) close(fd);
  for (const int fd : idle) close(fd);
  EXPECT_GT(HealthzMs(port), 0);
}

TEST(HttpGateway, OneAddressHoldsNoMoreConnectionsThanItsBound) {
  ServerProcess server("", 0, {"--http", "127.0.0.1:0", "--http-max-per-address", "10"});
  const int port = HttpPort(server);
  std::vector<int> held;
  for (int i = 0; i < 10; ++i) held.push_back(Connect(port));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const int extra = Connect(port);
  ASSERT_GE(extra, 0);  // the kernel accepts it; the gate closes it at once
  EXPECT_TRUE(ClosedWithin(extra, std::chrono::milliseconds(3000)));
  close(extra);
  for (const int fd : held) EXPECT_FALSE(ClosedWithin(fd, std::chrono::milliseconds(0)));
  for (const int fd : held) close(fd);
  // Their places are free again.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_GT(HealthzMs(port), 0);
}

TEST(HttpGateway, KeepAliveAndPipelinedRequestsAreServedInOrder) {
  ServerProcess server("", 0, {"--http", "127.0.0.1:0"});
  const int port = HttpPort(server);
  httplib::Client client("127.0.0.1", port);
  client.set_keep_alive(true);
  for (int i = 0; i < 5; ++i) {
    const httplib::Result r = client.Get("/healthz");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->body, "ok\n");
  }
  // Two requests in one write: both answered, in order, on the one connection.
  const int fd = Connect(port);
  const std::string two =
      "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\nGET /nope HTTP/1.1\r\nHost: x\r\n"
      "Connection: close\r\n\r\n";
  ASSERT_EQ(send(fd, two.data(), two.size(), MSG_NOSIGNAL), static_cast<ssize_t>(two.size()));
  std::string answer;
  char chunk[4096];
  for (;;) {
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, 5000) <= 0) break;
    const ssize_t n = recv(fd, chunk, sizeof chunk, 0);
    if (n <= 0) break;
    answer.append(chunk, static_cast<size_t>(n));
  }
  close(fd);
  const size_t ok = answer.find("HTTP/1.1 200");
  const size_t missing = answer.find("HTTP/1.1 404");
  EXPECT_NE(ok, std::string::npos) << answer;
  EXPECT_NE(missing, std::string::npos) << answer;
  EXPECT_LT(ok, missing);
}

}  // namespace
}  // namespace sightline
