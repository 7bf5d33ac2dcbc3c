#include "measure.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

#include "pathkd/stats.hpp"

namespace pathkd::bench {
namespace {

/// Subsamples are made of runs of this many consecutive rays, so that a
/// subsample keeps the coherence of the batch (a primary batch's neighbouring
/// pixels: ray packets are formed from consecutive rays).
constexpr size_t kRun = 256;
/// The probe: this many runs, spread over the batch, against one run.
constexpr size_t kProbeRuns = 16;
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
/// rays and evenly spread runs of kRun consecutive rays while the keep rays
/// fit, else every few keep rays.
std::vector<uint32_t> choose_subset(size_t count, size_t target, std::span<const uint32_t> keep) {
  std::vector<uint32_t> out;
  if (keep.size() + kMinTraced <= target) {
    const size_t runs = std::max<size_t>(1, (target - keep.size()) / kRun);
    const size_t run = std::min(kRun, target - keep.size());
    for (size_t r = 0; r < runs; ++r) {
      const size_t start = r * (count / runs);
      for (size_t k = start; k < std::min(count, start + run); ++k) {
        out.push_back(static_cast<uint32_t>(k));
      }
    }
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

/// kProbeRuns runs of kRun consecutive rays spread over the batch (the first
/// `runs` of them).
std::vector<Ray> probe_rays(std::span<const Ray> rays, size_t runs) {
  std::vector<Ray> probe;
  const size_t stride = rays.size() / kProbeRuns;
  for (size_t r = 0; r < runs; ++r) {
    for (size_t k = r * stride; k < r * stride + kRun; ++k) probe.push_back(rays[k]);
  }
  return probe;
}

TraceTiming time_trace(Runner& runner, std::span<const Ray> rays, TraceMode mode,
                       std::span<const uint32_t> keep, const Protocol& protocol,
                       std::vector<Hit>& hits) {
  TraceTiming timing;
  timing.rays = rays.size();
  uint32_t reps = protocol.trace_reps;
  std::vector<uint32_t> subset;  // empty: all rays
  double budget_s = protocol.batch_budget_s ? protocol.batch_budget_s() : 0.0;
  if (budget_s > 0 && rays.size() > 2 * kProbeRuns * kRun) {
    // A cost per call and a cost per ray, from one run and kProbeRuns runs:
    // a per-call cost (an OpenCL launch) read as a cost per ray would shrink
    // the subsample of a system that has one.
    const std::vector<Ray> one = probe_rays(rays, 1), all = probe_rays(rays, kProbeRuns);
    std::vector<Hit> probe_hits(all.size());
    runner.trace(one, mode, std::span<Hit>(probe_hits.data(), one.size()));  // warm-up
    const double one_ms =
        time_ms([&] { runner.trace(one, mode, std::span<Hit>(probe_hits.data(), one.size())); });
    timing.probe_ms = time_ms([&] { runner.trace(all, mode, probe_hits); });
    double ms_per_ray = (timing.probe_ms - one_ms) / double(all.size() - one.size());
    if (!(ms_per_ray > 0)) ms_per_ray = timing.probe_ms / double(all.size());
    const double call_ms = std::max(0.0, one_ms - ms_per_ray * double(one.size()));
    const double runs = 1 + protocol.trace_reps;
    double fits = (budget_s * 1e3 - runs * call_ms) / (ms_per_ray * runs);
    if (fits < double(rays.size()))
      subset = choose_subset(rays.size(), std::max<size_t>(size_t(std::max(fits, 0.0)), kMinTraced),
                             keep);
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
    // The `keep` rays a subsample too small for them all left out are traced too, untimed:
    // every run then judges the same rays against the oracle, whatever the time limit cut.
    std::vector<Ray> left_out;
    std::vector<uint32_t> left_out_index;
    for (uint32_t k : keep) {
      if (k < rays.size() && !std::binary_search(subset.begin(), subset.end(), k)) {
        left_out.push_back(rays[k]);
        left_out_index.push_back(k);
      }
    }
    if (!left_out.empty()) {
      std::vector<Hit> extra(left_out.size());
      runner.trace(left_out, mode, extra);
      for (size_t i = 0; i < extra.size(); ++i) hits[left_out_index[i]] = extra[i];
      timing.judged_untimed = left_out.size();
    }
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
    if (b.timing->judged_untimed > 0)
      line += format(" (%g of the oracle's rays traced again untimed)",
                     double(b.timing->judged_untimed));
    progress(line);
  }
  return m;
}

}  // namespace pathkd::bench
