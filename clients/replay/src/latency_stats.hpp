// Percentiles of a set of samples.
#pragma once

#include <vector>

namespace pathkd::replay {

/// The q-quantile (0..1) of `samples` by the nearest-rank method; 0 when empty.
double percentile(std::vector<double> samples, double q);

}  // namespace pathkd::replay
