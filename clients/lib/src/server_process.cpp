#include "pathkd/client/server_process.hpp"

#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <stdexcept>

extern char** environ;

namespace pathkd::client {

std::pair<std::string, uint16_t> split_endpoint(const std::string& endpoint) {
  const auto colon = endpoint.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == endpoint.size()) {
    throw std::invalid_argument("expected HOST:PORT, got '" + endpoint + "'");
  }
  size_t used = 0;
  unsigned long port = 0;
  try {
    port = std::stoul(endpoint.substr(colon + 1), &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != endpoint.size() - colon - 1 || port == 0 || port > 65535) {
    throw std::invalid_argument("bad port in '" + endpoint + "'");
  }
  std::string host = endpoint.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  return {host, static_cast<uint16_t>(port)};
}

ServerProcess::ServerProcess(const std::string& executable, const std::vector<std::string>& args,
                             double start_timeout_s) {
  int out[2];
  if (pipe(out) != 0) throw std::runtime_error("pipe() failed");
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, out[1], STDOUT_FILENO);
  posix_spawn_file_actions_addclose(&actions, out[0]);
  std::vector<std::string> argv_s = {executable, "--listen", "127.0.0.1:0"};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  const int rc = posix_spawn(&pid_, executable.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  close(out[1]);
  if (rc != 0) {
    close(out[0]);
    throw std::runtime_error("cannot start " + executable + ": " + std::string(strerror(rc)));
  }
  stdout_fd_ = out[0];
  // Read until the "listening on" line, or the child exits, or time runs out.
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<int64_t>(start_timeout_s * 1000));
  std::string text;
  const std::string marker = "listening on ";
  const std::string metrics_marker = "metrics on ";
  bool want_metrics = false;
  for (const std::string& a : args) want_metrics |= a == "--metrics-listen";
  while (endpoint_.empty() || (want_metrics && metrics_endpoint_.empty())) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                          deadline - std::chrono::steady_clock::now())
                          .count();
    if (left <= 0) {
      stop();
      throw std::runtime_error(executable + " printed no 'listening on' line within " +
                               std::to_string(start_timeout_s) + " s");
    }
    pollfd p{stdout_fd_, POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(left)) <= 0) continue;
    char buf[1024];
    const ssize_t n = read(stdout_fd_, buf, sizeof buf);
    if (n <= 0) {
      stop();
      throw std::runtime_error(executable + " exited before listening (status " +
                               std::to_string(status_) + ")");
    }
    text.append(buf, static_cast<size_t>(n));
    // "listening on HOST:PORT" (the server's spdlog line adds " (device: ...)"), then
    // "metrics on HOST:PORT" with --metrics-listen.
    auto read_line = [&](const std::string& prefix, std::string& found) {
      const auto at = text.find("\n" + prefix) != std::string::npos
                          ? text.find("\n" + prefix) + 1
                          : (text.rfind(prefix, 0) == 0 ? 0 : std::string::npos);
      const auto eol = at == std::string::npos ? at : text.find('\n', at);
      if (eol == std::string::npos) return;
      const std::string rest = text.substr(at + prefix.size(), eol - at - prefix.size());
      found = rest.substr(0, rest.find_first_of(" \r\t"));
    };
    if (endpoint_.empty()) read_line(marker, endpoint_);
    if (want_metrics && metrics_endpoint_.empty()) read_line(metrics_marker, metrics_endpoint_);
  }
  // Keep reading its stdout so that it never blocks on a full pipe.
  drain_ = std::thread([fd = stdout_fd_] {
    char buf[4096];
    while (read(fd, buf, sizeof buf) > 0) {
    }
  });
}

int ServerProcess::stop() {
  if (stopped_ || pid_ <= 0) return status_;
  stopped_ = true;
  kill(pid_, SIGTERM);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  for (;;) {
    const pid_t r = waitpid(pid_, &status_, WNOHANG);
    if (r == pid_ || r < 0) break;
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid_, SIGKILL);
      waitpid(pid_, &status_, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (drain_.joinable()) drain_.join();
  if (stdout_fd_ >= 0) close(stdout_fd_);
  stdout_fd_ = -1;
  return status_;
}

int ServerProcess::wait_exit(double timeout_s) {
  if (stopped_ || pid_ <= 0) return status_;
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1000));
  for (;;) {
    const pid_t r = waitpid(pid_, &status_, WNOHANG);
    if (r == pid_ || r < 0) break;
    if (std::chrono::steady_clock::now() > deadline) return -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  stopped_ = true;
  if (drain_.joinable()) drain_.join();
  if (stdout_fd_ >= 0) close(stdout_fd_);
  stdout_fd_ = -1;
  return status_;
}

ServerProcess::~ServerProcess() { stop(); }

}  // namespace pathkd::client
