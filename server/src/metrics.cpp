#include "metrics.hpp"

#include <stdexcept>

#include <fmt/format.h>
#include <prometheus/collectable.h>
#include <prometheus/exposer.h>
#include <prometheus/metric_family.h>

#include "pathkd/wire/envelope.hpp"

namespace pathkd::server {

namespace {

using prometheus::ClientMetric;
using prometheus::MetricFamily;
using prometheus::MetricType;

MetricFamily one(const std::string& name, const std::string& help, MetricType type, double value) {
  ClientMetric m;
  if (type == MetricType::Counter) {
    m.counter.value = value;
  } else {
    m.gauge.value = value;
  }
  return {name, help, type, {m}};
}

MetricFamily histogram(const std::string& name, const std::string& help,
                       const std::vector<double>& bounds, const std::vector<uint64_t>& counts,
                       double sum) {
  ClientMetric m;
  uint64_t cumulative = 0;
  for (size_t i = 0; i < counts.size(); ++i) {
    cumulative += counts[i];
    m.histogram.bucket.push_back(
        {cumulative, i < bounds.size() ? bounds[i] : std::numeric_limits<double>::infinity()});
  }
  m.histogram.sample_count = cumulative;
  m.histogram.sample_sum = sum;
  return {name, help, MetricType::Histogram, {m}};
}

// Reads the server's one set of counters (ServiceStats, which StatsReply reports too)
// at every scrape.
class StatsCollectable : public prometheus::Collectable {
 public:
  StatsCollectable(const ServiceStats& stats, std::function<bool()> draining)
      : stats_(stats), draining_(std::move(draining)) {}

  std::vector<MetricFamily> Collect() const override {
    const StatsSnapshot s = stats_.snapshot();
    const Histograms h = stats_.histograms();
    std::vector<MetricFamily> out;
    const auto C = MetricType::Counter;
    const auto G = MetricType::Gauge;
    out.push_back(one("pathkd_uptime_seconds", "Seconds since the server started", G, s.uptime_s));
    out.push_back(one("pathkd_connections_accepted_total", "Connections accepted", C,
                      double(s.connections_accepted)));
    out.push_back(
        one("pathkd_connections_open", "Connections open now", G, double(s.connections_open)));
    out.push_back(one("pathkd_scenes_open", "Scenes held now", G, double(s.scenes_open)));
    out.push_back(one("pathkd_frames_built_total", "Frames built (scene creations included)", C,
                      double(s.frames_built)));
    out.push_back(one("pathkd_frames_over_budget_total", "Builds slower than --frame-budget-ms", C,
                      double(s.frames_over_budget)));
    out.push_back(one("pathkd_build_p50_milliseconds",
                      "Median engine build time over the last 4096 builds", G, s.build_ms_p50));
    out.push_back(one("pathkd_build_p99_milliseconds",
                      "99th percentile engine build time over the last 4096 builds", G,
                      s.build_ms_p99));
    out.push_back(one("pathkd_rays_traced_total", "Rays traced", C, double(s.rays_traced)));
    out.push_back(one("pathkd_trace_seconds_total", "Engine trace time, all batches", C,
                      s.trace_ms_total / 1000));
    out.push_back(one("pathkd_rays_per_second", "Rays traced per second of engine trace time", G,
                      s.rays_per_second));
    out.push_back(one("pathkd_memory_bytes_in_use", "Bytes charged against the memory budget", G,
                      double(s.memory_bytes_in_use)));
    out.push_back(one("pathkd_memory_budget_bytes", "The memory budget (--max-memory-bytes)", G,
                      double(s.memory_budget_bytes)));
    out.push_back(one("pathkd_draining", "1 while the server drains after SIGTERM", G,
                      draining_ && draining_() ? 1 : 0));
    MetricFamily errors{"pathkd_errors_total", "Error replies sent, by code", C, {}};
    for (const auto& [code, count] : s.errors) {
      ClientMetric m;
      const char* name = wire::EnumNameErrorCode(wire::ErrorCode(code));
      m.label.push_back({"code", *name ? name : fmt::format("{}", code)});
      m.counter.value = double(count);
      errors.metric.push_back(std::move(m));
    }
    out.push_back(std::move(errors));
    out.push_back(histogram("pathkd_build_duration_seconds", "Engine build time per frame",
                            h.bounds_s, h.build_counts, h.build_sum_s));
    out.push_back(histogram("pathkd_trace_duration_seconds", "Engine trace time per batch",
                            h.bounds_s, h.trace_counts, h.trace_sum_s));
    return out;
  }

 private:
  const ServiceStats& stats_;
  std::function<bool()> draining_;
};

}  // namespace

struct MetricsServer::Impl {
  std::shared_ptr<StatsCollectable> collectable;
  std::unique_ptr<prometheus::Exposer> exposer;
};

MetricsServer::MetricsServer(const std::string& host, uint16_t port, const ServiceStats& stats,
                             std::function<bool()> draining)
    : impl_(std::make_unique<Impl>()) {
  impl_->collectable = std::make_shared<StatsCollectable>(stats, std::move(draining));
  const std::string address = host.find(':') != std::string::npos
                                  ? fmt::format("[{}]:{}", host, port)
                                  : fmt::format("{}:{}", host, port);
  try {
    impl_->exposer = std::make_unique<prometheus::Exposer>(address, 1);
  } catch (const std::exception& e) {
    throw std::runtime_error(fmt::format("--metrics-listen {}: {}", address, e.what()));
  }
  impl_->exposer->RegisterCollectable(impl_->collectable);
}

MetricsServer::~MetricsServer() = default;

uint16_t MetricsServer::port() const {
  const auto ports = impl_->exposer->GetListeningPorts();
  return ports.empty() ? 0 : uint16_t(ports.front());
}

}  // namespace pathkd::server
