#include "latency_stats.hpp"

#include <algorithm>
#include <cmath>

namespace pathkd::replay {

double percentile(std::vector<double> samples, double q) {
  if (samples.empty()) return 0;
  // Nearest rank: the smallest value with at least q of the samples at or below it.
  const size_t rank = static_cast<size_t>(std::ceil(std::clamp(q, 0.0, 1.0) * samples.size()));
  const size_t index = rank == 0 ? 0 : rank - 1;
  std::nth_element(samples.begin(), samples.begin() + index, samples.end());
  return samples[index];
}

}  // namespace pathkd::replay
