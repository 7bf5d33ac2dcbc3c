// The benchmark's scene: one triangle mesh, positions already in world space,
// handed unchanged to every system measured.
#pragma once

#include <cstdint>
#include <vector>

namespace pathkd::bench {

/// Float xyz positions and uint32 triangle indices (3 per triangle).
struct TriangleMesh {
  std::vector<float> positions;
  std::vector<uint32_t> indices;
  uint32_t vertex_count() const { return static_cast<uint32_t>(positions.size() / 3); }
  uint32_t triangle_count() const { return static_cast<uint32_t>(indices.size() / 3); }
};

/// Axis-aligned bounds in double.
struct Bounds {
  double lo[3] = {0, 0, 0};
  double hi[3] = {0, 0, 0};
  /// Length of the box diagonal; the unit of every scene-relative tolerance.
  double diagonal() const;
  double center(int axis) const { return 0.5 * (lo[axis] + hi[axis]); }
};

/// Bounds of the vertices that triangles use.
Bounds bounds_of(const TriangleMesh& mesh);

/// Appends `other` to `mesh`, offsetting its indices.
void append(TriangleMesh& mesh, const TriangleMesh& other);

}  // namespace pathkd::bench
