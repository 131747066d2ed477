#include "server/http_connection_gate.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <httplib.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cstring>
#include <utility>

namespace sightline::server {

struct HttpConnectionGate::Connection {
  int fd = -1;
  SSL* ssl = nullptr;
  std::string address;      // the peer's, for the per-address bound
  bool handshaken = false;  // TLS negotiated (always true without TLS)
  bool want_write = false;  // TLS needs the socket writable to go on
  bool fresh = true;        // not advanced since it was (re)parked
  std::string buffer;       // received and not yet read by httplib
  size_t consumed = 0;
  bool head_started = false;  // a byte of the next request has arrived
  Clock::time_point deadline;
  int requests = 0;
};

namespace {

std::string AddressText(const sockaddr_storage& addr, int* port) {
  char text[INET6_ADDRSTRLEN] = "";
  *port = 0;
  if (addr.ss_family == AF_INET) {
    const auto* a = reinterpret_cast<const sockaddr_in*>(&addr);
    inet_ntop(AF_INET, &a->sin_addr, text, sizeof text);
    *port = ntohs(a->sin_port);
  } else if (addr.ss_family == AF_INET6) {
    const auto* a = reinterpret_cast<const sockaddr_in6*>(&addr);
    inet_ntop(AF_INET6, &a->sin6_addr, text, sizeof text);
    *port = ntohs(a->sin6_port);
  }
  return text;
}

std::string Endpoint(int fd, bool peer, int* port) {
  sockaddr_storage addr{};
  socklen_t length = sizeof addr;
  const int rc = peer ? getpeername(fd, reinterpret_cast<sockaddr*>(&addr), &length)
                      : getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &length);
  if (rc != 0) {
    *port = 0;
    return "";
  }
  return AddressText(addr, port);
}

// Whether `buffer` from `from` on holds a whole request head (its empty line).
bool HeadComplete(const std::string& buffer, size_t from) {
  return buffer.find("\r\n\r\n", from) != std::string::npos ||
         buffer.find("\n\n", from) != std::string::npos;
}

// One request's reads and writes on a connection for httplib: the bytes the poll thread
// received first, then the socket (non-blocking, each wait bounded).
class ConnectionStream final : public httplib::Stream {
 public:
  ConnectionStream(int fd, SSL* ssl, std::string& buffer, size_t& consumed, int io_timeout_ms,
                   std::chrono::steady_clock::time_point read_deadline)
      : fd_(fd),
        ssl_(ssl),
        buffer_(buffer),
        consumed_(consumed),
        io_timeout_ms_(io_timeout_ms),
        read_deadline_(read_deadline) {}

  bool is_readable() const override {
    return consumed_ < buffer_.size() || (ssl_ && SSL_pending(ssl_) > 0) ||
           Wait(POLLIN, std::chrono::steady_clock::time_point::max());
  }
  bool is_writable() const override {
    return Wait(POLLOUT, std::chrono::steady_clock::time_point::max());
  }

  ssize_t read(char* ptr, size_t size) override {
    if (consumed_ < buffer_.size()) {
      const size_t n = std::min(size, buffer_.size() - consumed_);
      std::memcpy(ptr, buffer_.data() + consumed_, n);
      consumed_ += n;
      return static_cast<ssize_t>(n);
    }
    for (;;) {
      short want = POLLIN;
      if (ssl_) {
        const int r = SSL_read(ssl_, ptr, static_cast<int>(std::min<size_t>(size, INT_MAX)));
        if (r > 0) return r;
        const int e = SSL_get_error(ssl_, r);
        if (e == SSL_ERROR_ZERO_RETURN) return 0;
        if (e == SSL_ERROR_WANT_WRITE)
          want = POLLOUT;
        else if (e != SSL_ERROR_WANT_READ)
          return -1;
      } else {
        const ssize_t n = recv(fd_, ptr, size, MSG_DONTWAIT);
        if (n >= 0) return n;
        if (errno == EINTR) continue;
        if (errno != EAGAIN && errno != EWOULDBLOCK) return -1;
      }
      // The request's body (or what httplib reads beyond the head) within the head's deadline.
      if (!Wait(want, read_deadline_)) return -1;
    }
  }

  ssize_t write(const char* ptr, size_t size) override {
    size_t done = 0;
    while (done < size) {
      short want = POLLOUT;
      if (ssl_) {
        const int r =
            SSL_write(ssl_, ptr + done, static_cast<int>(std::min<size_t>(size - done, INT_MAX)));
        if (r > 0) {
          done += static_cast<size_t>(r);
          continue;
        }
        const int e = SSL_get_error(ssl_, r);
        if (e == SSL_ERROR_WANT_READ)
          want = POLLIN;
        else if (e != SSL_ERROR_WANT_WRITE)
          return -1;
      } else {
        // MSG_NOSIGNAL: a peer gone is an error here, not SIGPIPE (TLS writes rely on httplib
        // ignoring SIGPIPE process-wide, as its Server does).
        const ssize_t n = send(fd_, ptr + done, size - done, MSG_DONTWAIT | MSG_NOSIGNAL);
        if (n > 0) {
          done += static_cast<size_t>(n);
          continue;
        }
        if (n < 0 && errno == EINTR) continue;
        if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) return -1;
      }
      if (!Wait(want, std::chrono::steady_clock::time_point::max())) return -1;
    }
    return static_cast<ssize_t>(done);
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    ip = Endpoint(fd_, true, &port);
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    ip = Endpoint(fd_, false, &port);
  }
  socket_t socket() const override { return fd_; }

 private:
  // Until the socket is ready for `events`, io_timeout_ms at most and not past `deadline`.
  bool Wait(short events, std::chrono::steady_clock::time_point deadline) const {
    const auto now = std::chrono::steady_clock::now();
    auto wait_ms = std::chrono::milliseconds(io_timeout_ms_);
    if (deadline != std::chrono::steady_clock::time_point::max())
      wait_ms = std::min(wait_ms, std::chrono::duration_cast<std::chrono::milliseconds>(
                                      deadline - now + std::chrono::milliseconds(1)));
    if (wait_ms.count() <= 0) return false;
    pollfd p{fd_, events, 0};
    int rc;
    do {
      rc = poll(&p, 1, static_cast<int>(wait_ms.count()));
    } while (rc < 0 && errno == EINTR);
    return rc > 0 && !(p.revents & (POLLERR | POLLNVAL)) &&
           !((p.revents & POLLHUP) && events == POLLOUT);
  }

  int fd_;
  SSL* ssl_;
  std::string& buffer_;
  size_t& consumed_;
  int io_timeout_ms_;
  std::chrono::steady_clock::time_point read_deadline_;
};

}  // namespace

HttpConnectionGate::HttpConnectionGate(const HttpConnectionLimits& limits, SSL_CTX* tls,
                                       ServeRequest serve)
    : limits_(limits),
      tls_(tls),
      serve_(std::move(serve)),
      wake_fd_(eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC)),
      workers_(
          std::make_unique<httplib::ThreadPool>(static_cast<size_t>(std::max(1, limits.workers)))) {
  poller_ = std::thread([this] { PollLoop(); });
}

HttpConnectionGate::~HttpConnectionGate() {
  Stop();
  if (wake_fd_ >= 0) ::close(wake_fd_);
}

void HttpConnectionGate::Wake() {
  const uint64_t one = 1;
  if (wake_fd_ >= 0) (void)!::write(wake_fd_, &one, sizeof one);
}

void HttpConnectionGate::Admit(int fd) {
  int port = 0;
  std::string address = Endpoint(fd, true, &port);
  const int flags = fcntl(fd, F_GETFL, 0);
  fcntl(fd, F_SETFL, flags | O_NONBLOCK);
  {
    std::lock_guard lock(mutex_);
    int& from_address = per_address_[address];
    if (!stopping_ && total_ < limits_.max_connections && from_address < limits_.max_per_address) {
      ++total_;
      ++from_address;
      auto c = std::make_shared<Connection>();
      c->fd = fd;
      c->address = std::move(address);
      c->handshaken = tls_ == nullptr;
      c->deadline = Clock::now() + std::chrono::milliseconds(limits_.idle_timeout_ms);
      incoming_.push_back(std::move(c));
      fd = -1;
    } else if (from_address == 0) {
      per_address_.erase(address);
    }
  }
  if (fd >= 0) {
    ++refused_;
    ::shutdown(fd, SHUT_RDWR);
    ::close(fd);
    return;
  }
  Wake();
}

void HttpConnectionGate::Park(std::shared_ptr<Connection> c) {
  {
    std::lock_guard lock(mutex_);
    if (!stopping_) {
      c->fresh = true;
      incoming_.push_back(std::move(c));
    }
  }
  if (c) return Close(*c);  // stopping: not moved
  Wake();
}

void HttpConnectionGate::Close(Connection& c) {
  if (c.ssl) {
    SSL_shutdown(c.ssl);  // non-blocking: a close_notify if the socket takes it
    SSL_free(c.ssl);
    c.ssl = nullptr;
  }
  if (c.fd >= 0) {
    ::shutdown(c.fd, SHUT_RDWR);
    ::close(c.fd);
    c.fd = -1;
  }
  std::lock_guard lock(mutex_);
  --total_;
  const auto it = per_address_.find(c.address);
  if (it != per_address_.end() && --it->second <= 0) per_address_.erase(it);
}

HttpConnectionGate::Progress HttpConnectionGate::Advance(Connection& c) {
  if (!c.handshaken) {
    if (!c.ssl) {
      c.ssl = SSL_new(tls_);
      if (!c.ssl || SSL_set_fd(c.ssl, c.fd) != 1) return Progress::kClose;
    }
    const int r = SSL_accept(c.ssl);
    if (r != 1) {
      const int e = SSL_get_error(c.ssl, r);
      if (e != SSL_ERROR_WANT_READ && e != SSL_ERROR_WANT_WRITE) return Progress::kClose;
      c.want_write = e == SSL_ERROR_WANT_WRITE;
      return Progress::kWait;
    }
    c.handshaken = true;
    c.want_write = false;
  }
  for (;;) {
    if (HeadComplete(c.buffer, c.consumed)) return Progress::kReady;
    if (c.buffer.size() - c.consumed >= limits_.max_head_bytes) return Progress::kReady;
    char chunk[4096];
    size_t n = 0;
    if (c.ssl) {
      const int r = SSL_read(c.ssl, chunk, sizeof chunk);
      if (r <= 0) {
        const int e = SSL_get_error(c.ssl, r);
        if (e != SSL_ERROR_WANT_READ && e != SSL_ERROR_WANT_WRITE) return Progress::kClose;
        c.want_write = e == SSL_ERROR_WANT_WRITE;
        return Progress::kWait;
      }
      n = static_cast<size_t>(r);
    } else {
      const ssize_t r = recv(c.fd, chunk, sizeof chunk, MSG_DONTWAIT);
      if (r == 0) return Progress::kClose;  // the client went away
      if (r < 0) {
        if (errno == EINTR) continue;
        return errno == EAGAIN || errno == EWOULDBLOCK ? Progress::kWait : Progress::kClose;
      }
      n = static_cast<size_t>(r);
    }
    if (!c.head_started) {
      c.head_started = true;
      c.deadline = Clock::now() + std::chrono::milliseconds(limits_.head_timeout_ms);
    }
    c.buffer.append(chunk, n);
  }
}

void HttpConnectionGate::PollLoop() {
  std::vector<std::shared_ptr<Connection>> waiting, still;
  std::vector<pollfd> fds;
  while (!stopping_) {
    {
      std::lock_guard lock(mutex_);
      for (auto& c : incoming_) waiting.push_back(std::move(c));
      incoming_.clear();
    }
    // New and re-parked connections first: a pipelined request or TLS data already decrypted
    // gives the socket nothing more to poll for.
    auto now = Clock::now();
    still.clear();
    for (auto& c : waiting) {
      Progress p = Progress::kWait;
      if (c->fresh) {
        c->fresh = false;
        p = Advance(*c);
      }
      if (p == Progress::kReady) {
        workers_->enqueue([this, c] { Serve(c); });
      } else if (p == Progress::kClose) {
        Close(*c);
      } else {
        still.push_back(std::move(c));
      }
    }
    waiting.swap(still);

    fds.assign(1, pollfd{wake_fd_, POLLIN, 0});
    auto next = now + std::chrono::seconds(1);
    for (const auto& c : waiting) {
      fds.push_back(pollfd{c->fd, static_cast<short>(c->want_write ? POLLOUT : POLLIN), 0});
      next = std::min(next, c->deadline);
    }
    const auto wait_ms = std::chrono::duration_cast<std::chrono::milliseconds>(next - now);
    const int rc =
        poll(fds.data(), fds.size(), static_cast<int>(std::max<int64_t>(0, wait_ms.count() + 1)));
    // Out of memory for the poll set, say: try again shortly rather than stop serving.
    if (rc < 0 && errno != EINTR) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (fds[0].revents) {
      uint64_t count;
      (void)!::read(wake_fd_, &count, sizeof count);
    }
    now = Clock::now();
    still.clear();
    for (size_t i = 0; i < waiting.size(); ++i) {
      std::shared_ptr<Connection>& c = waiting[i];
      Progress p = fds[i + 1].revents ? Advance(*c) : Progress::kWait;
      if (p == Progress::kWait && now >= c->deadline) {
        ++timed_out_;
        p = Progress::kClose;
      }
      if (p == Progress::kReady)
        workers_->enqueue([this, c] { Serve(c); });
      else if (p == Progress::kClose)
        Close(*c);
      else
        still.push_back(std::move(c));
    }
    waiting.swap(still);
  }
  std::vector<std::shared_ptr<Connection>> left;
  {
    std::lock_guard lock(mutex_);
    left.swap(incoming_);
  }
  for (auto& c : waiting) Close(*c);
  for (auto& c : left) Close(*c);
}

void HttpConnectionGate::Serve(const std::shared_ptr<Connection>& c) {
  ++c->requests;
  const bool last = c->requests >= limits_.max_requests_per_connection || stopping_;
  bool closed = false;
  bool ok = false;
  {
    ConnectionStream stream(c->fd, c->ssl, c->buffer, c->consumed, limits_.io_timeout_ms,
                            Clock::now() + std::chrono::milliseconds(limits_.head_timeout_ms));
    ok = serve_(stream, last, closed);
  }
  if (!ok || closed || last || stopping_) return Close(*c);
  c->buffer.erase(0, c->consumed);
  c->consumed = 0;
  c->head_started = !c->buffer.empty();
  c->want_write = false;
  c->deadline = Clock::now() + std::chrono::milliseconds(c->head_started ? limits_.head_timeout_ms
                                                                         : limits_.idle_timeout_ms);
  Park(c);
}

void HttpConnectionGate::Stop() {
  if (stopping_.exchange(true)) return;
  Wake();
  if (poller_.joinable()) poller_.join();
  workers_->shutdown();  // runs what is queued (each closes its connection), then joins
}

}  // namespace sightline::server
