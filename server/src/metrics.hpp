// Prometheus metrics (--metrics-listen): the figures of StatsReply, read from the
// same ServiceStats at every scrape, in Prometheus' text format over HTTP
// (prometheus-cpp's pull exposer, Debian's prometheus-cpp-dev).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "service_stats.hpp"

namespace pathkd::server {

/// Serves /metrics on an address until destroyed. The metric names and their meanings
/// are listed in server/README.md ("Metrics").
class MetricsServer {
 public:
  /// Binds "host:port" (port 0 picks one); throws std::runtime_error when it cannot.
  /// `stats` must outlive this; `draining` is read at every scrape.
  MetricsServer(const std::string& host, uint16_t port, const ServiceStats& stats,
                std::function<bool()> draining);
  ~MetricsServer();
  MetricsServer(const MetricsServer&) = delete;
  MetricsServer& operator=(const MetricsServer&) = delete;
  /// The bound port.
  uint16_t port() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace pathkd::server
