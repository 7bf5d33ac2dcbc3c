#include "measure.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

#include "pathkd/stats.hpp"

namespace pathkd::bench {
namespace {

constexpr size_t kProbeRays = 128;
/// A subsampled batch still traces at least this many rays.
constexpr size_t kMinTraced = 64;

template <class Fn>
double time_ms(Fn&& fn) {
  auto start = std::chrono::steady_clock::now();
  fn();
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

std::string format(const char* fmt, double a, double b = 0, double c = 0) {
  char buf[160];
  std::snprintf(buf, sizeof buf, fmt, a, b, c);
  return buf;
}

/// At most about `target` ray indices of [0, count), ascending: the `keep`
/// rays and every stride-th ray while the keep rays fit, else every few keep rays.
std::vector<uint32_t> choose_subset(size_t count, size_t target, std::span<const uint32_t> keep) {
  std::vector<uint32_t> out;
  if (keep.size() + kMinTraced <= target) {
    size_t stride = 1;
    while (count / stride > target - keep.size()) stride *= 2;
    for (size_t k = 0; k < count; k += stride) out.push_back(static_cast<uint32_t>(k));
    out.insert(out.end(), keep.begin(), keep.end());
  } else if (!keep.empty()) {
    size_t step = (keep.size() + target - 1) / target;
    for (size_t j = 0; j < keep.size(); j += step) out.push_back(keep[j]);
  } else {
    for (size_t k = 0; k < count; k += (count + target - 1) / target) out.push_back(uint32_t(k));
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

TraceTiming time_trace(Runner& runner, std::span<const Ray> rays, TraceMode mode,
                       std::span<const uint32_t> keep, const Protocol& protocol,
                       std::vector<Hit>& hits) {
  TraceTiming timing;
  timing.rays = rays.size();
  uint32_t reps = protocol.trace_reps;
  std::vector<uint32_t> subset;  // empty: all rays
  double budget_s = protocol.batch_budget_s ? protocol.batch_budget_s() : 0.0;
  if (budget_s > 0 && rays.size() > 2 * kProbeRays) {
    size_t stride = rays.size() / kProbeRays;
    std::vector<Ray> probe;
    for (size_t k = 0; k < rays.size(); k += stride) probe.push_back(rays[k]);
    std::vector<Hit> probe_hits(probe.size());
    timing.probe_ms = time_ms([&] { runner.trace(probe, mode, probe_hits); });
    double ms_per_ray = timing.probe_ms / double(probe.size());
    double fits = budget_s * 1e3 / (ms_per_ray * (1 + protocol.trace_reps));
    if (fits < double(rays.size()))
      subset = choose_subset(rays.size(), std::max<size_t>(size_t(fits), kMinTraced), keep);
    // Even the smallest subsample is too slow: one timed trace after the warm-up.
    if (fits < double(kMinTraced)) reps = 1;
  }
  std::vector<Ray> gathered;
  std::span<const Ray> traced = rays;
  if (!subset.empty()) {
    for (uint32_t k : subset) gathered.push_back(rays[k]);
    traced = gathered;
  }
  timing.traced = traced.size();
  std::vector<Hit> out(traced.size());
  timing.warmup_ms = time_ms([&] { runner.trace(traced, mode, out); });
  for (uint32_t r = 0; r < reps; ++r)
    timing.ms.push_back(time_ms([&] { runner.trace(traced, mode, out); }));
  if (subset.empty()) {
    hits = std::move(out);
  } else {
    hits.assign(rays.size(),
                Hit{std::numeric_limits<float>::infinity(), kInvalidId, 0, 0, kNotTraced});
    for (size_t i = 0; i < subset.size(); ++i) hits[subset[i]] = out[i];
  }
  return timing;
}

}  // namespace

double TraceTiming::median_ms() const { return median(ms); }

double TraceTiming::batch_ms() const {
  return traced ? median_ms() * double(rays) / double(traced) : 0.0;
}

double TraceTiming::mrays() const {
  double m = median_ms();
  return m > 0 ? double(traced) / (m * 1e3) : 0.0;
}

Measurement measure(Runner& runner, const TriangleMesh& mesh, std::span<const Ray> primary,
                    std::span<const Ray> incoherent, std::span<const uint32_t> keep_primary,
                    std::span<const uint32_t> keep_incoherent, const Protocol& protocol,
                    const std::function<void(const std::string&)>& progress) {
  Measurement m;
  m.build_cold_ms = time_ms([&] { runner.build_cold(); });
  progress(format("cold build %.1f ms", m.build_cold_ms));
  uint32_t rebuilds = protocol.rebuilds_for
                          ? protocol.rebuilds_for(protocol.rebuilds, m.build_cold_ms)
                          : protocol.rebuilds;
  for (uint32_t r = 0; r < rebuilds; ++r)
    m.rebuild_ms.push_back(time_ms([&] { runner.rebuild(mesh.positions); }));
  m.rebuilds_cut = rebuilds < protocol.rebuilds;
  if (rebuilds > 0)
    progress(format("%g rebuilds, median %.2f ms, p90 %.2f ms", double(rebuilds),
                    median(m.rebuild_ms), percentile(m.rebuild_ms, 90)) +
             (m.rebuilds_cut ? " (fewer: time limit)" : ""));
  m.tree = runner.tree_stats();
  struct Batch {
    const char* name;
    std::span<const Ray> rays;
    TraceMode mode;
    std::span<const uint32_t> keep;
    TraceTiming* timing;
    std::vector<Hit>* hits;
  };
  Batch batches[] = {
      {"primary closest", primary, TraceMode::kClosest, keep_primary, &m.primary_closest,
       &m.hits.primary_closest},
      {"primary any", primary, TraceMode::kAny, keep_primary, &m.primary_any, &m.hits.primary_any},
      {"incoherent closest", incoherent, TraceMode::kClosest, keep_incoherent,
       &m.incoherent_closest, &m.hits.incoherent_closest},
      {"incoherent any", incoherent, TraceMode::kAny, keep_incoherent, &m.incoherent_any,
       &m.hits.incoherent_any},
  };
  for (const Batch& b : batches) {
    *b.timing = time_trace(runner, b.rays, b.mode, b.keep, protocol, *b.hits);
    if (protocol.batch_done) protocol.batch_done();
    std::string line = std::string(b.name) + format(": median %.1f ms, %.2f Mrays/s",
                                                    b.timing->median_ms(), b.timing->mrays());
    if (b.timing->subsampled())
      line += format(" (over budget: %g of %g rays traced)", double(b.timing->traced),
                     double(b.timing->rays));
    progress(line);
  }
  return m;
}

}  // namespace pathkd::bench
