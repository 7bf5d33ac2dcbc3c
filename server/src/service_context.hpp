// What every connection of one server shares: the engine, the configuration,
// the counters and the worker threads.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>

#include "pathkd/engine.hpp"
#include "server_config.hpp"
#include "service_stats.hpp"
#include "worker_pool.hpp"

namespace pathkd::server {

/// Shared by every connection of one server.
struct ServiceContext {
  ServiceContext(Engine& engine_in, const ServerConfig& config_in)
      : engine(engine_in),
        config(config_in),
        builds("build", config_in.build_threads),
        traces("trace", config_in.trace_threads),
        device(engine_in.device().platform + " / " + engine_in.device().name) {}

  Engine& engine;
  const ServerConfig config;
  ServiceStats stats;
  WorkerPool builds;
  WorkerPool traces;
  /// Scene ids are unique across connections, so one connection naming
  /// another's scene gets NotFound rather than its own scene of that number.
  std::atomic<uint64_t> next_scene_id{1};
  /// Welcome.device.
  const std::string device;
};

}  // namespace pathkd::server
