#include "pathkd/stats.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace pathkd {

double median(std::span<const double> values) {
  if (values.empty()) return 0.0;
  std::vector<double> v(values.begin(), values.end());
  const size_t n = v.size();
  const auto mid = v.begin() + ptrdiff_t(n / 2);
  std::nth_element(v.begin(), mid, v.end());
  if (n % 2) return *mid;
  // The lower middle is the largest value before mid.
  return 0.5 * (*std::max_element(v.begin(), mid) + *mid);
}

double percentile(std::span<const double> values, double p) {
  if (values.empty()) return 0.0;
  std::vector<double> v(values.begin(), values.end());
  p = std::clamp(p, 0.0, 100.0);
  const auto rank = static_cast<size_t>(std::ceil(p / 100.0 * double(v.size())));
  const auto at = v.begin() + ptrdiff_t(rank == 0 ? 0 : rank - 1);
  std::nth_element(v.begin(), at, v.end());
  return *at;
}

}  // namespace pathkd
