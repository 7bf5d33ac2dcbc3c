// pathkd-server as a library: the listener, the I/O threads, the engine
// workers and every session. No Asio in this header, so tests and main()
// include it cheaply.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "pathkd/engine.hpp"
#include "server_config.hpp"
#include "service_stats.hpp"

namespace pathkd::server {

/// A running pathkd server: listener, sessions, engine workers.
class Server {
 public:
  /// `engine` must outlive the server.
  Server(Engine& engine, ServerConfig config);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  /// Binds, listens and starts the threads. Returns the bound port (the
  /// chosen one when config.port is 0). Throws std::system_error on bind failure.
  uint16_t start();
  /// The bound "host:port".
  std::string endpoint() const;
  /// Blocks until request_stop() or, with config.handle_signals, SIGINT/SIGTERM.
  void wait();
  /// Makes wait() return; safe from any thread, signal handlers included.
  void request_stop();
  /// Closes the listener and every connection, drops queued engine work,
  /// waits for running work and joins the threads. Idempotent; never call
  /// it from a server thread.
  void stop();
  /// The counters a Stats request returns.
  StatsSnapshot stats() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace pathkd::server
