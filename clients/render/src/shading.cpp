#include "shading.hpp"

#include <algorithm>
#include <cmath>

namespace pathkd::render {
namespace {

constexpr uint8_t kBackground = 40;

}  // namespace

std::vector<uint8_t> shade(const ShadingScene& scene, std::span<const Ray> rays,
                           std::span<const Hit> hits, Shade mode) {
  std::vector<uint8_t> rgb(3 * rays.size(), kBackground);
  float t_lo = INFINITY, t_hi = 0;
  for (const Hit& h : hits) {
    if (h.prim == kInvalidId) continue;
    t_lo = std::min(t_lo, h.t);
    t_hi = std::max(t_hi, h.t);
  }
  for (size_t i = 0; i < rays.size() && i < hits.size(); ++i) {
    const Hit& h = hits[i];
    if (h.prim == kInvalidId || h.mesh >= scene.positions.size()) continue;
    uint8_t* px = &rgb[3 * i];
    if (mode == Shade::kDepth) {
      const float f = t_hi > t_lo ? (h.t - t_lo) / (t_hi - t_lo) : 0.0f;
      const uint8_t g = static_cast<uint8_t>(std::lround(255 - 200 * f));
      px[0] = px[1] = px[2] = g;
      continue;
    }
    const auto& idx = scene.indices[h.mesh];
    const auto& p = scene.positions[h.mesh];
    if (3 * size_t{h.prim} + 2 >= idx.size()) continue;
    const float* a = &p[3 * size_t{idx[3 * h.prim]}];
    const float* b = &p[3 * size_t{idx[3 * h.prim + 1]}];
    const float* c = &p[3 * size_t{idx[3 * h.prim + 2]}];
    const float e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    const float e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    float n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                  e1[0] * e2[1] - e1[1] * e2[0]};
    const float len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (len == 0) continue;
    const float* d = rays[i].dir;
    const float dlen = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    float cosine = (n[0] * d[0] + n[1] * d[1] + n[2] * d[2]) / (len * dlen);
    const float flip = cosine > 0 ? -1.0f : 1.0f;  // face the viewer
    cosine = std::abs(cosine);
    const float light = 0.35f + 0.65f * cosine;
    for (int k = 0; k < 3; ++k) {
      const float v = (0.5f + 0.5f * flip * n[k] / len) * light;
      px[k] = static_cast<uint8_t>(std::lround(255 * std::clamp(v, 0.0f, 1.0f)));
    }
  }
  return rgb;
}

}  // namespace pathkd::render
