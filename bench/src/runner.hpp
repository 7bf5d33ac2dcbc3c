// One system under test at one configuration, behind the calls the benchmark
// protocol (measure.hpp) times identically for every system.
#pragma once

#include <span>
#include <string>

#include <nlohmann/json.hpp>

#include "pathkd/types.hpp"

namespace pathkd::bench {

/// A ray-tracing system configured one way, over one scene.
class Runner {
 public:
  virtual ~Runner() = default;
  /// "pathkd" or "embree".
  virtual std::string system() const = 0;
  /// Short configuration name, unique per system.
  virtual std::string config() const = 0;
  /// The configuration's knobs, for results.json.
  virtual nlohmann::json params() const = 0;
  /// Creates the scene on the system and builds it the first time.
  virtual void build_cold() = 0;
  /// Replaces the vertex positions (same count) and rebuilds: the per-frame path.
  virtual void rebuild(std::span<const float> positions) = 0;
  /// Traces rays against the latest build; hits.size() == rays.size().
  virtual void trace(std::span<const Ray> rays, TraceMode mode, std::span<Hit> hits) = 0;
  /// Figures of the latest build (memory, nodes, references ...).
  virtual nlohmann::json tree_stats() const = 0;
};

}  // namespace pathkd::bench
