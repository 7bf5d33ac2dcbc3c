// Everything pathkd-server can be told, with the defaults server/README.md lists.
#pragma once

#include <cstdint>
#include <string>

#include "pathkd/engine.hpp"
#include "pathkd/wire/values.hpp"

namespace pathkd::server {

/// Limits a client sees in Welcome (the wire's struct, shared with the client library).
using wire::ServiceLimits;

/// The whole configuration of one server (the CLI fills it).
struct ServerConfig {
  /// Address to bind; loopback unless told otherwise.
  std::string host = "127.0.0.1";
  /// Port to bind; 0 picks a free one (Server::start returns it).
  uint16_t port = 7878;
  ServiceLimits limits;
  /// Connections open at once; one more is sent an Error and closed.
  uint32_t max_connections = 256;
  /// When non-empty, Hello must carry exactly this token.
  std::string auth_token;
  /// Threads running socket I/O and request parsing.
  uint32_t io_threads = 2;
  /// Threads running scene builds (one scene's builds always run in order).
  uint32_t build_threads = 1;
  /// Threads running traces on built frames.
  uint32_t trace_threads = 2;
  /// A connection with no request in flight and no input for this long is closed.
  double idle_timeout_s = 300;
  /// A reply write that takes longer than this (a client not reading) closes the connection.
  double write_timeout_s = 30;
  /// Builds slower than this are logged as over budget (60 fps by default).
  double frame_budget_ms = 1000.0 / 60.0;
  /// Queued reply bytes of one connection after which the server stops reading it.
  uint64_t max_queued_reply_bytes = 512ull << 20;
  /// After SIGTERM, how long open connections are served (the listener closed) before
  /// the server refuses what is left and exits; SIGINT, or a second signal, skips it.
  double drain_grace_s = 10;
  /// A stopping server's wait for its last replies to be written before it closes the
  /// connections that did not take them.
  double stop_flush_s = 5;
  /// Serve Prometheus metrics on metrics_host:metrics_port (port 0 picks one).
  bool metrics = false;
  std::string metrics_host = "127.0.0.1";
  uint16_t metrics_port = 0;
  /// Catch SIGINT and SIGTERM and stop (the executable; tests leave it off).
  bool handle_signals = false;
};

}  // namespace pathkd::server
