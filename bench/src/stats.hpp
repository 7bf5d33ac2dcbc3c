// Summaries of repeated timings: medians and percentiles, never best runs.
#pragma once

#include <span>

namespace pathkd::bench {

/// Median of `values` (mean of the two middle values for an even count); 0 if empty.
double median(std::span<const double> values);

/// Nearest-rank percentile, p in [0, 100]: the smallest value with at least p% of
/// the values at or below it; 0 if empty.
double percentile(std::span<const double> values, double p);

}  // namespace pathkd::bench
