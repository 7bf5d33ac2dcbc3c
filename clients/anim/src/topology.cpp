#include "topology.hpp"

namespace pathkd::anim {

bool append_triangles(int mode, std::span<const uint32_t> v, uint32_t base,
                      std::vector<uint32_t>& out) {
  const size_t n = v.size();
  if (mode == kModeTriangles) {
    if (n % 3 != 0) return false;
    out.reserve(out.size() + n);
    for (uint32_t i : v) out.push_back(i + base);
    return true;
  }
  if (n < 3) return true;
  out.reserve(out.size() + 3 * (n - 2));
  for (size_t i = 0; i + 2 < n; ++i) {
    if (mode == kModeTriangleStrip) {
      out.push_back(v[i] + base);
      out.push_back(v[i + 1 + i % 2] + base);
      out.push_back(v[i + 2 - i % 2] + base);
    } else {  // fan
      out.push_back(v[i + 1] + base);
      out.push_back(v[i + 2] + base);
      out.push_back(v[0] + base);
    }
  }
  return true;
}

}  // namespace pathkd::anim
