#include "mesh.hpp"

#include <cmath>
#include <limits>

namespace pathkd::bench {

double Bounds::diagonal() const {
  double dx = hi[0] - lo[0], dy = hi[1] - lo[1], dz = hi[2] - lo[2];
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

Bounds bounds_of(const TriangleMesh& mesh) {
  Bounds b;
  for (int a = 0; a < 3; ++a) {
    b.lo[a] = std::numeric_limits<double>::infinity();
    b.hi[a] = -std::numeric_limits<double>::infinity();
  }
  for (uint32_t index : mesh.indices) {
    for (int a = 0; a < 3; ++a) {
      double x = mesh.positions[3 * size_t(index) + a];
      b.lo[a] = std::min(b.lo[a], x);
      b.hi[a] = std::max(b.hi[a], x);
    }
  }
  if (mesh.indices.empty()) b = Bounds{};
  return b;
}

void append(TriangleMesh& mesh, const TriangleMesh& other) {
  uint32_t base = mesh.vertex_count();
  mesh.positions.insert(mesh.positions.end(), other.positions.begin(), other.positions.end());
  mesh.indices.reserve(mesh.indices.size() + other.indices.size());
  for (uint32_t index : other.indices) mesh.indices.push_back(base + index);
}

}  // namespace pathkd::bench
