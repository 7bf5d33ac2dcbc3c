// Server-wide counters behind the Stats reply. Updated from every thread.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <vector>

#include "pathkd/wire/values.hpp"

namespace pathkd::server {

class MemoryBudget;

/// A copy of the counters at one moment (the wire's struct, shared with the client library).
using wire::StatsSnapshot;

/// Cumulative histograms of build and trace durations (Prometheus buckets, seconds).
struct Histograms {
  /// Upper bounds of the buckets in seconds; a last +Inf bucket is implied.
  std::vector<double> bounds_s;
  /// Per bucket (bounds_s.size() + 1 of them, the last for +Inf), not cumulative.
  std::vector<uint64_t> build_counts, trace_counts;
  double build_sum_s = 0, trace_sum_s = 0;
};

/// The live counters; every method is thread-safe.
class ServiceStats {
 public:
  /// Builds kept for the percentiles.
  static constexpr size_t kBuildWindow = 4096;

  /// `budget` (may be null) fills the snapshot's memory figures; it must outlive this.
  explicit ServiceStats(const MemoryBudget* budget = nullptr);
  void connection_opened();
  void connection_closed();
  void scene_opened();
  void scene_closed();
  void frame_built(double build_ms, bool over_budget);
  void rays_traced(uint64_t rays, double trace_ms);
  void error_sent(uint32_t code);
  StatsSnapshot snapshot() const;
  /// Builds (engine build time) and trace batches (engine trace time) by duration.
  Histograms histograms() const;

 private:
  const MemoryBudget* budget_;
  std::chrono::steady_clock::time_point start_;
  std::atomic<uint64_t> connections_accepted_{0};
  std::atomic<int64_t> connections_open_{0};
  std::atomic<int64_t> scenes_open_{0};
  mutable std::mutex mutex_;  // the fields below
  uint64_t frames_built_ = 0;
  uint64_t frames_over_budget_ = 0;
  std::vector<double> build_ms_;  // ring of the last kBuildWindow builds
  size_t build_next_ = 0;
  uint64_t rays_traced_ = 0;
  double trace_ms_total_ = 0;
  std::map<uint32_t, uint64_t> errors_;
  Histograms histograms_;
};

}  // namespace pathkd::server
