// What every connection of one server shares: the engine, the configuration,
// the counters and the worker threads.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>

#include "memory_budget.hpp"
#include "pathkd/engine.hpp"
#include "pathkd/wire/buffer_pool.hpp"
#include "server_config.hpp"
#include "service_stats.hpp"
#include "worker_pool.hpp"

namespace pathkd::server {

/// Shared by every connection of one server.
struct ServiceContext {
  ServiceContext(Engine& engine_in, const ServerConfig& config_in)
      : engine(engine_in),
        config(resolve(config_in, engine_in)),
        budget(config.limits.max_memory_bytes),
        stats(&budget),
        builds("build", config_in.build_threads),
        traces("trace", config_in.trace_threads),
        device(engine_in.device().platform + " / " + engine_in.device().name) {
    // Idle message buffers kept for reuse are not charged to the budget: keep them to
    // an eighth of it (the process holds at most the budget plus that).
    wire::BufferPool::shared().set_max_idle_bytes(
        size_t(std::min<uint64_t>(wire::BufferPool::kMaxIdleBytes, budget.limit() / 8)));
  }

  /// `config` with its defaults that depend on the machine filled in (the memory budget).
  static ServerConfig resolve(ServerConfig config, const Engine& engine) {
    if (config.limits.max_memory_bytes == 0) {
      config.limits.max_memory_bytes = default_memory_budget(engine.device().global_mem_bytes);
    }
    return config;
  }

  Engine& engine;
  const ServerConfig config;
  /// Every scene, queued request and queued reply is charged here.
  MemoryBudget budget;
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
