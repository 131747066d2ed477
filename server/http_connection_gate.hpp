#pragma once
// The HTTP gateway's connections (docs/security.md, "Slow clients"). Until a request's head has
// arrived, a connection waits in one poll thread, so a slow or idle client costs a file
// descriptor and a few KiB, not a thread. Then a bounded pool of workers serves the request
// through httplib's parser and routes. Between requests a keep-alive connection waits in the poll
// thread again. Each wait has a deadline and each client address a bound on its connections.
// TLS, when configured, is negotiated in the poll thread as well (non-blocking).
#include <openssl/ssl.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace httplib {
class Stream;
class ThreadPool;
}  // namespace httplib

namespace sightline::server {

struct HttpConnectionLimits {
  int head_timeout_ms = 10000;  // from a request's first byte to the end of its head
  int idle_timeout_ms = 5000;   // a new or keep-alive connection that sends nothing is closed
  int io_timeout_ms = 5000;     // a worker's read or write that makes no progress
  int max_per_address = 256;    // connections one client address may hold
  int max_connections = 4096;   // in all, waiting and served
  int workers = 8;              // requests served at once (event streams hold one each)
  int max_requests_per_connection = 100;
  size_t max_head_bytes = 16384;  // a longer head is handed on, for httplib to refuse
};

class HttpConnectionGate {
 public:
  // Serves one request from `stream` (httplib's Server::process_request): false when the
  // connection cannot go on. `last`: the connection closes after it; `closed` (out): the request
  // asked to close it.
  using ServeRequest = std::function<bool(httplib::Stream& stream, bool last, bool& closed)>;

  // `tls`: the context connections negotiate with (owned by the caller, outliving the gate), or
  // null for plain HTTP.
  HttpConnectionGate(const HttpConnectionLimits& limits, SSL_CTX* tls, ServeRequest serve);
  ~HttpConnectionGate();
  HttpConnectionGate(const HttpConnectionGate&) = delete;
  HttpConnectionGate& operator=(const HttpConnectionGate&) = delete;

  // An accepted socket, owned from here on: refused (closed at once) when its address holds
  // max_per_address connections already, or the gate max_connections.
  void Admit(int fd);
  // Closes every waiting connection and waits for the requests in progress.
  void Stop();

  uint64_t refused() const { return refused_.load(); }      // at Admit, over a bound
  uint64_t timed_out() const { return timed_out_.load(); }  // a wait past its deadline

 private:
  struct Connection;
  enum class Progress { kWait, kReady, kClose };
  using Clock = std::chrono::steady_clock;

  void PollLoop();
  Progress Advance(Connection& c);  // non-blocking: handshake, then the head's bytes
  void Serve(const std::shared_ptr<Connection>& c);
  void Park(std::shared_ptr<Connection> c);  // (back) to the poll thread
  void Close(Connection& c);
  void Wake();

  const HttpConnectionLimits limits_;
  SSL_CTX* const tls_;
  const ServeRequest serve_;
  std::atomic<bool> stopping_{false};
  std::atomic<uint64_t> refused_{0};
  std::atomic<uint64_t> timed_out_{0};
  int wake_fd_ = -1;  // an eventfd: Park and Stop wake the poll thread

  std::mutex mutex_;  // guards incoming_, per_address_, total_
  std::vector<std::shared_ptr<Connection>> incoming_;
  std::map<std::string, int> per_address_;
  int total_ = 0;

  std::unique_ptr<httplib::ThreadPool> workers_;
  std::thread poller_;  // owns the waiting connections
};

}  // namespace sightline::server
