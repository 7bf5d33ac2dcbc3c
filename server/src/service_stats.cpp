#include "service_stats.hpp"

#include <algorithm>
#include <cmath>

#include "memory_budget.hpp"
#include "pathkd/stats.hpp"

namespace pathkd::server {

ServiceStats::ServiceStats(const MemoryBudget* budget)
    : budget_(budget), start_(std::chrono::steady_clock::now()) {
  build_ms_.reserve(kBuildWindow);
  // 1 ms to 10 s; 16.7 ms is the 60 fps frame budget.
  histograms_.bounds_s = {0.001, 0.0025, 0.005, 0.01, 0.01667, 0.025, 0.05,
                          0.1,   0.25,   0.5,   1,    2.5,     5,     10};
  histograms_.build_counts.assign(histograms_.bounds_s.size() + 1, 0);
  histograms_.trace_counts.assign(histograms_.bounds_s.size() + 1, 0);
}

namespace {
void observe(const std::vector<double>& bounds, std::vector<uint64_t>& counts, double& sum,
             double seconds) {
  const size_t bucket =
      size_t(std::lower_bound(bounds.begin(), bounds.end(), seconds) - bounds.begin());
  ++counts[bucket];
  sum += seconds;
}
}  // namespace

Histograms ServiceStats::histograms() const {
  std::lock_guard lock(mutex_);
  return histograms_;
}

void ServiceStats::connection_opened() {
  ++connections_accepted_;
  ++connections_open_;
}
void ServiceStats::connection_closed() { --connections_open_; }
void ServiceStats::scene_opened() { ++scenes_open_; }
void ServiceStats::scene_closed() { --scenes_open_; }

void ServiceStats::frame_built(double build_ms, bool over_budget) {
  std::lock_guard lock(mutex_);
  observe(histograms_.bounds_s, histograms_.build_counts, histograms_.build_sum_s, build_ms / 1000);
  ++frames_built_;
  if (over_budget) ++frames_over_budget_;
  if (build_ms_.size() < kBuildWindow) {
    build_ms_.push_back(build_ms);
  } else {
    build_ms_[build_next_] = build_ms;
    build_next_ = (build_next_ + 1) % kBuildWindow;
  }
}

void ServiceStats::rays_traced(uint64_t rays, double trace_ms) {
  std::lock_guard lock(mutex_);
  observe(histograms_.bounds_s, histograms_.trace_counts, histograms_.trace_sum_s, trace_ms / 1000);
  rays_traced_ += rays;
  trace_ms_total_ += trace_ms;
}

void ServiceStats::error_sent(uint32_t code) {
  std::lock_guard lock(mutex_);
  ++errors_[code];
}

StatsSnapshot ServiceStats::snapshot() const {
  StatsSnapshot s;
  s.uptime_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  s.connections_accepted = connections_accepted_.load();
  s.connections_open = uint64_t(std::max<int64_t>(0, connections_open_.load()));
  s.scenes_open = uint64_t(std::max<int64_t>(0, scenes_open_.load()));
  if (budget_) {
    s.memory_bytes_in_use = budget_->in_use();
    s.memory_budget_bytes = budget_->limit();
  }
  std::lock_guard lock(mutex_);
  s.frames_built = frames_built_;
  s.frames_over_budget = frames_over_budget_;
  s.build_ms_p50 = percentile(build_ms_, 50);
  s.build_ms_p99 = percentile(build_ms_, 99);
  s.rays_traced = rays_traced_;
  s.trace_ms_total = trace_ms_total_;
  s.rays_per_second = trace_ms_total_ > 0 ? double(rays_traced_) / (trace_ms_total_ / 1000.0) : 0;
  s.errors = errors_;
  return s;
}

}  // namespace pathkd::server
