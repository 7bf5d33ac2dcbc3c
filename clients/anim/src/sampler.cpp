#include "pathkd/anim/sampler.hpp"

#include <algorithm>
#include <cmath>

namespace pathkd::anim {
namespace {

// Start of value `key` in output (the value itself, not a tangent, for CUBICSPLINE).
size_t value_offset(const Sampler& s, size_t key) {
  const size_t c = s.components;
  return s.interpolation == Interpolation::kCubicSpline ? (3 * key + 1) * c : key * c;
}

void copy_value(const Sampler& s, size_t key, std::span<double> out) {
  const size_t base = value_offset(s, key);
  for (size_t i = 0; i < s.components; ++i) out[i] = s.output[base + i];
}

void normalize_rotation(std::span<double> q) {
  const Quat n = normalize({q[0], q[1], q[2], q[3]});
  q[0] = n.x;
  q[1] = n.y;
  q[2] = n.z;
  q[3] = n.w;
}

}  // namespace

void sample(const Sampler& s, ChannelPath path, double t, std::span<double> out) {
  const size_t keys = s.input.size();
  const size_t c = s.components;
  const bool rotation = path == ChannelPath::kRotation;
  if (keys == 0) return;
  if (keys == 1 || t <= s.input.front()) {
    copy_value(s, 0, out);
    if (rotation) normalize_rotation(out);
    return;
  }
  if (t >= s.input.back()) {
    copy_value(s, keys - 1, out);
    if (rotation) normalize_rotation(out);
    return;
  }
  // Keyframe k with input[k] <= t < input[k + 1].
  const auto it = std::upper_bound(s.input.begin(), s.input.end(), t,
                                   [](double value, float key) { return value < key; });
  const size_t k = static_cast<size_t>(it - s.input.begin()) - 1;
  const double t0 = s.input[k];
  const double t1 = s.input[k + 1];
  const double td = t1 - t0;
  if (s.interpolation == Interpolation::kStep || td <= 0) {
    copy_value(s, td <= 0 ? k + 1 : k, out);
    if (rotation) normalize_rotation(out);
    return;
  }
  const double u = std::clamp((t - t0) / td, 0.0, 1.0);
  if (s.interpolation == Interpolation::kLinear) {
    const size_t a = value_offset(s, k);
    const size_t b = value_offset(s, k + 1);
    if (rotation) {
      const Quat q = slerp({s.output[a], s.output[a + 1], s.output[a + 2], s.output[a + 3]},
                           {s.output[b], s.output[b + 1], s.output[b + 2], s.output[b + 3]}, u);
      out[0] = q.x;
      out[1] = q.y;
      out[2] = q.z;
      out[3] = q.w;
      normalize_rotation(out);
      return;
    }
    for (size_t i = 0; i < c; ++i)
      out[i] = s.output[a + i] + u * (s.output[b + i] - s.output[a + i]);
    return;
  }
  // CUBICSPLINE: p(u) = (2u^3 - 3u^2 + 1) v_k + td (u^3 - 2u^2 + u) b_k
  //                   + (-2u^3 + 3u^2) v_k+1 + td (u^3 - u^2) a_k+1,
  // with b_k the out-tangent of key k and a_k+1 the in-tangent of key k+1.
  const double u2 = u * u, u3 = u2 * u;
  const double h00 = 2 * u3 - 3 * u2 + 1;
  const double h10 = (u3 - 2 * u2 + u) * td;
  const double h01 = -2 * u3 + 3 * u2;
  const double h11 = (u3 - u2) * td;
  const size_t v0 = (3 * k + 1) * c;
  const size_t b0 = (3 * k + 2) * c;
  const size_t a1 = (3 * (k + 1)) * c;
  const size_t v1 = (3 * (k + 1) + 1) * c;
  for (size_t i = 0; i < c; ++i) {
    out[i] = h00 * s.output[v0 + i] + h10 * s.output[b0 + i] + h01 * s.output[v1 + i] +
             h11 * s.output[a1 + i];
  }
  if (rotation) normalize_rotation(out);
}

}  // namespace pathkd::anim
