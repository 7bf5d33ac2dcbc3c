// A pathkd-server child process on a port it picks itself, for the one-command
// main job and the end-to-end tests.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace pathkd::client {

/// Starts `executable --listen 127.0.0.1:0 <args>` and waits for its
/// "listening on HOST:PORT" line. The destructor stops it (SIGTERM, then
/// SIGKILL after 10 s). Throws std::runtime_error when it fails to start.
class ServerProcess {
 public:
  ServerProcess(const std::string& executable, const std::vector<std::string>& args,
                double start_timeout_s = 60);
  ~ServerProcess();
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  /// "127.0.0.1:PORT" as the server printed it.
  const std::string& endpoint() const { return endpoint_; }
  /// With --metrics-listen among the arguments: the metrics "HOST:PORT" it printed.
  const std::string& metrics_endpoint() const { return metrics_endpoint_; }
  pid_t pid() const { return pid_; }
  /// Sends SIGTERM and waits; returns the exit status (as waitpid's).
  int stop();
  /// Waits up to timeout_s for the child to exit by itself (after a signal the
  /// caller sent to pid()); its status, or -1 when it is still running.
  int wait_exit(double timeout_s);

 private:
  pid_t pid_ = -1;
  int stdout_fd_ = -1;
  std::string endpoint_;
  std::string metrics_endpoint_;
  std::thread drain_;
  bool stopped_ = false;
  int status_ = 0;
};

/// Splits "HOST:PORT"; throws std::invalid_argument naming the text.
std::pair<std::string, uint16_t> split_endpoint(const std::string& endpoint);

}  // namespace pathkd::client
