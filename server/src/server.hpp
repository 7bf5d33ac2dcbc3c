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
  /// Makes wait() return, and gives the stop() that follows `drain_grace_s` seconds of
  /// draining (SIGTERM: config.drain_grace_s; SIGINT: 0). A later call with a shorter
  /// grace cuts a drain in progress short. Safe from any thread.
  void request_stop(double drain_grace_s = 0);
  /// Stops, in this order: (1) closes the listener (a balancer's health check then
  /// fails); (2) drains: open connections are served as usual until they close or
  /// the grace given to request_stop() ends; (3) stops the engine workers: running
  /// builds and traces finish and answer, queued ones are dropped; (4) answers every
  /// request read and not yet answered with Error (ShuttingDown), reads nothing more,
  /// and closes each connection once its replies are written (at most
  /// config.stop_flush_s later); (5) joins the threads. Idempotent; never call it
  /// from a server thread.
  void stop();
  /// Whether the listener accepts connections (false from step 1 of stop() on).
  bool accepting() const;
  /// The counters a Stats request returns.
  StatsSnapshot stats() const;
  /// With config.metrics: the bound "host:port" of /metrics (else "").
  std::string metrics_endpoint() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace pathkd::server
