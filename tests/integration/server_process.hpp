#pragma once
// A real sightline-server process for integration tests: started on 127.0.0.1 port 0 with a
// database in a temporary folder, its address read from its "listening on" line; killed
// (SIGKILL) or stopped (SIGTERM) on request, and always reaped. By default it runs in the
// development mode (--insecure-plaintext --no-auth); extra arguments with --tls-cert, or the
// pseudo-flag --auth (plaintext with tokens), turn that off.
#include <grpcpp/grpcpp.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

namespace sightline::testing {

class ServerProcess {
 public:
  // Starts the server on `db` (a fresh temporary one when empty) and port `port` (0 = any).
  explicit ServerProcess(std::string db = "", int port = 0,
                         std::vector<std::string> extra_args = {})
      : db_(std::move(db)), extra_args_(std::move(extra_args)) {
    if (db_.empty()) {
      char folder[] = "/tmp/sightline-test-XXXXXX";
      dir_ = mkdtemp(folder);
      db_ = dir_ + "/server.db";
    }
    Start(port);
  }
  ~ServerProcess() {
    Stop(SIGKILL);
    if (!dir_.empty()) std::filesystem::remove_all(dir_);
  }
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  const std::string& address() const { return address_; }
  const std::string& db() const { return db_; }
  int port() const { return port_; }
  bool running() const { return pid_ > 0; }
  pid_t pid() const { return pid_; }

  // Sends `signal` and waits; returns the exit status (128 + signal when killed).
  int Stop(int signal = SIGTERM) {
    if (pid_ <= 0) return -1;
    kill(pid_, signal);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = 0;
    if (stdout_) fclose(stdout_);
    stdout_ = nullptr;
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  // Starts again on the same database and port (after Stop).
  void Restart() { Start(port_); }
  // From the next start on, the server's stderr goes to (the end of) this file.
  void set_stderr_file(std::string path) { stderr_file_ = std::move(path); }

  // The next line the server prints after "listening on ..." (e.g. "http on HOST:PORT" when
  // started with --http), without its newline; empty at end of output.
  std::string NextStdoutLine() {
    char line[256] = {0};
    if (!stdout_ || !std::fgets(line, sizeof line, stdout_)) return "";
    std::string text = line;
    while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
    return text;
  }

  std::shared_ptr<grpc::Channel> Channel() const {
    return grpc::CreateChannel(address_, grpc::InsecureChannelCredentials());
  }

 private:
  void Start(int port) {
    int out[2];
    if (pipe(out) != 0) std::abort();
    pid_ = fork();
    if (pid_ == 0) {
      dup2(out[1], STDOUT_FILENO);
      close(out[0]);
      close(out[1]);
      if (!stderr_file_.empty() && !std::freopen(stderr_file_.c_str(), "a", stderr)) _exit(126);
      const std::string listen = "127.0.0.1:" + std::to_string(port);
      // A short shutdown grace: gRPC 1.51 waits the whole grace while a client connection is
      // open, even an idle one, and the tests keep theirs open across a SIGTERM.
      std::vector<std::string> args = {SIGHTLINE_SERVER_BINARY, "--listen", listen, "--db", db_,
                                       "--shutdown-grace-ms",   "1000"};
      // Development mode (loopback plaintext, no tokens) unless the test asks for TLS or
      // tokens itself (test_security.cpp does; docs/security.md).
      bool secured = false;
      for (const std::string& a : extra_args_) secured |= a == "--tls-cert" || a == "--auth";
      if (!secured) {
        args.push_back("--insecure-plaintext");
        args.push_back("--no-auth");
      }
      for (const std::string& a : extra_args_)
        if (a != "--auth") args.push_back(a);
      std::vector<char*> argv;
      for (std::string& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(SIGHTLINE_SERVER_BINARY, argv.data());
      _exit(127);
    }
    close(out[1]);
    FILE* in = fdopen(out[0], "r");
    char line[256] = {0};
    const bool got = std::fgets(line, sizeof line, in) != nullptr;
    stdout_ = in;  // kept open: a closed pipe would turn a later write into SIGPIPE
    const std::string text = got ? line : "";
    const std::string prefix = "listening on ";
    if (text.rfind(prefix, 0) != 0) {
      std::fprintf(stderr, "server did not start: '%s'\n", text.c_str());
      std::abort();
    }
    address_ = text.substr(prefix.size());
    while (!address_.empty() && (address_.back() == '\n' || address_.back() == '\r'))
      address_.pop_back();
    port_ = std::stoi(address_.substr(address_.rfind(':') + 1));
  }

  std::string dir_;
  std::string db_;
  std::vector<std::string> extra_args_;
  std::string stderr_file_;
  std::string address_;
  int port_ = 0;
  pid_t pid_ = 0;
  FILE* stdout_ = nullptr;
};

}  // namespace sightline::testing
