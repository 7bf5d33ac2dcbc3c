// Summaries of repeated measurements, the one implementation the server's
// Stats reply, the replay and render tools, pathkd-trace and the benchmarks
// share: medians and nearest-rank percentiles, never best runs.
#pragma once

#include <span>

namespace pathkd {

/// Median of `values` (mean of the two middle values for an even count); 0 if empty.
double median(std::span<const double> values);

/// Nearest-rank percentile, p in [0, 100] (clamped): the smallest value with at
/// least p% of the values at or below it; 0 if empty. percentile(v, 99) is p99.
double percentile(std::span<const double> values, double p);

}  // namespace pathkd
