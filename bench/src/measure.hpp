// The benchmark protocol, one function applied unchanged to every Runner:
// cold build, timed rebuilds after a vertex update, then per ray batch one
// warm-up trace and timed traces. Medians are reported, never best runs.
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "compare.hpp"
#include "mesh.hpp"
#include "runner.hpp"

namespace pathkd::bench {

/// How many times each step runs.
struct Protocol {
  /// Timed rebuilds after the cold build (the protocol asks for at least 10).
  uint32_t rebuilds = 10;
  /// Given `rebuilds` and the cold build's ms, how many to run (schedule.hpp);
  /// empty: `rebuilds`.
  std::function<uint32_t(uint32_t, double)> rebuilds_for;
  /// Timed traces per ray batch, after one warm-up trace.
  uint32_t trace_reps = 3;
  /// Seconds that a batch's warm-up and timed traces may take together, asked
  /// before each batch (schedule.hpp); empty or 0: no limit. A batch projected
  /// (from a probe of 128 rays) to take longer is traced on an evenly strided
  /// subsample that keeps the oracle's rays while they fit.
  std::function<double()> batch_budget_s;
  /// Called after each batch.
  std::function<void()> batch_done;
};

/// Timings of one ray batch.
struct TraceTiming {
  uint64_t rays = 0;    ///< rays in the batch
  uint64_t traced = 0;  ///< rays traced (fewer than `rays` when subsampled)
  /// The oracle's rays left out of too small a subsample, traced untimed for the judging.
  uint64_t judged_untimed = 0;
  double probe_ms = 0;     ///< the budget probe, when one ran
  double warmup_ms = 0;    ///< the first trace, kept out of the median
  std::vector<double> ms;  ///< the timed traces
  bool subsampled() const { return traced < rays; }
  /// Median of the timed traces, of the traced rays.
  double median_ms() const;
  /// Median scaled to the whole batch (equal to median_ms() unless subsampled).
  double batch_ms() const;
  /// Million rays per second at the median.
  double mrays() const;
};

/// Everything measured for one Runner.
struct Measurement {
  double build_cold_ms = 0;
  std::vector<double> rebuild_ms;
  bool rebuilds_cut = false;  ///< fewer rebuilds than asked, for the time limit
  TraceTiming primary_closest, primary_any, incoherent_closest, incoherent_any;
  nlohmann::json tree;
  RayHits hits;  ///< from the last timed trace of each batch; kNotTraced marks skipped rays
};

/// Runs the protocol. Rays listed in `keep_primary` / `keep_incoherent` (the
/// oracle's subsample) are traced even when a batch is subsampled: in the timed
/// subsample while they fit, else the rest of them once more, untimed, so their
/// hits are always there to judge. `progress` receives a line per step.
Measurement measure(Runner& runner, const TriangleMesh& mesh, std::span<const Ray> primary,
                    std::span<const Ray> incoherent, std::span<const uint32_t> keep_primary,
                    std::span<const uint32_t> keep_incoherent, const Protocol& protocol,
                    const std::function<void(const std::string&)>& progress);

}  // namespace pathkd::bench
