#include "synthetic.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "random.hpp"

namespace pathkd::bench {
namespace {

void push_vertex(TriangleMesh& mesh, double x, double y, double z) {
  mesh.positions.push_back(static_cast<float>(x));
  mesh.positions.push_back(static_cast<float>(y));
  mesh.positions.push_back(static_cast<float>(z));
}

void push_triangle(TriangleMesh& mesh, uint32_t a, uint32_t b, uint32_t c) {
  mesh.indices.push_back(a);
  mesh.indices.push_back(b);
  mesh.indices.push_back(c);
}

}  // namespace

TriangleMesh make_bumpy_torus(uint32_t rings, uint32_t sides) {
  constexpr double kMajor = 1.0, kMinor = 0.35, kBump = 0.04;
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  TriangleMesh mesh;
  mesh.positions.reserve(size_t(rings) * sides * 3);
  mesh.indices.reserve(size_t(rings) * sides * 6);
  for (uint32_t i = 0; i < rings; ++i) {
    double u = kTwoPi * i / rings;
    for (uint32_t j = 0; j < sides; ++j) {
      double v = kTwoPi * j / sides;
      double r = kMinor + kBump * std::sin(7 * u) * std::sin(5 * v) +
                 0.5 * kBump * std::sin(23 * u + 11 * v);
      double ring = kMajor + r * std::cos(v);
      push_vertex(mesh, ring * std::cos(u), r * std::sin(v), ring * std::sin(u));
    }
  }
  for (uint32_t i = 0; i < rings; ++i) {
    uint32_t i1 = (i + 1) % rings;
    for (uint32_t j = 0; j < sides; ++j) {
      uint32_t j1 = (j + 1) % sides;
      uint32_t a = i * sides + j, b = i1 * sides + j, c = i1 * sides + j1, d = i * sides + j1;
      push_triangle(mesh, a, b, c);
      push_triangle(mesh, a, c, d);
    }
  }
  return mesh;
}

TriangleMesh make_teapot_in_stadium(uint32_t object_triangles, float stadium_scale) {
  // rings = 2 sides keeps the torus quads near square.
  auto sides = static_cast<uint32_t>(std::sqrt(object_triangles / 4.0));
  if (sides < 3) sides = 3;
  TriangleMesh mesh = make_bumpy_torus(2 * sides, sides);
  // Unit size (the torus spans 2.7 units), resting 0.1 above the ground.
  constexpr double kScale = 1.0 / 2.7;
  for (size_t k = 0; k < mesh.positions.size(); k += 3) {
    mesh.positions[k + 0] = static_cast<float>(mesh.positions[k + 0] * kScale);
    mesh.positions[k + 1] = static_cast<float>(mesh.positions[k + 1] * kScale + 0.25);
    mesh.positions[k + 2] = static_cast<float>(mesh.positions[k + 2] * kScale);
  }
  // One ground triangle whose inscribed square is [-s, s]^2.
  double s = stadium_scale;
  uint32_t base = mesh.vertex_count();
  push_vertex(mesh, -s, 0.0, -s);
  push_vertex(mesh, -s, 0.0, 3 * s);
  push_vertex(mesh, 3 * s, 0.0, -s);
  push_triangle(mesh, base, base + 1, base + 2);
  return mesh;
}

void add_far_corners(TriangleMesh& mesh, double scale) {
  const Bounds b = bounds_of(mesh);
  double extent = 0.0;
  for (int a = 0; a < 3; ++a) extent = std::max(extent, b.hi[a] - b.lo[a]);
  const double half = 0.5 * scale * extent, size = 0.05 * extent;
  for (int corner = 0; corner < 8; ++corner) {
    double p[3];
    for (int a = 0; a < 3; ++a) p[a] = b.center(a) + ((corner >> a) & 1 ? half : -half);
    const uint32_t base = mesh.vertex_count();
    push_vertex(mesh, p[0], p[1], p[2]);
    push_vertex(mesh, p[0] + size, p[1], p[2]);
    push_vertex(mesh, p[0], p[1] + size, p[2]);
    push_triangle(mesh, base, base + 1, base + 2);
  }
}

TriangleMesh make_box_grid(uint32_t nx, uint32_t ny, uint32_t nz) {
  // Corners numbered by bits: x = c & 1, y = (c >> 1) & 1, z = (c >> 2) & 1;
  // two triangles per face, wound outward.
  static constexpr uint32_t kFaces[12][3] = {
      {0, 4, 6}, {0, 6, 2},  // x = 0
      {1, 3, 7}, {1, 7, 5},  // x = 1
      {0, 1, 5}, {0, 5, 4},  // y = 0
      {2, 6, 7}, {2, 7, 3},  // y = 1
      {0, 2, 3}, {0, 3, 1},  // z = 0
      {4, 5, 7}, {4, 7, 6},  // z = 1
  };
  TriangleMesh mesh;
  size_t boxes = size_t(nx) * ny * nz;
  mesh.positions.reserve(boxes * 24);
  mesh.indices.reserve(boxes * 36);
  for (uint32_t i = 0; i < nx; ++i)
    for (uint32_t j = 0; j < ny; ++j)
      for (uint32_t k = 0; k < nz; ++k) {
        uint32_t base = mesh.vertex_count();
        for (uint32_t c = 0; c < 8; ++c)
          push_vertex(mesh, 2.0 * i + (c & 1), 2.0 * j + ((c >> 1) & 1), 2.0 * k + ((c >> 2) & 1));
        for (const auto& f : kFaces) push_triangle(mesh, base + f[0], base + f[1], base + f[2]);
      }
  return mesh;
}

TriangleMesh make_crossing_slivers(uint32_t count, float width, uint64_t seed) {
  Rng rng(seed);
  TriangleMesh mesh;
  mesh.positions.reserve(size_t(count) * 9);
  mesh.indices.reserve(size_t(count) * 3);
  for (uint32_t n = 0; n < count; ++n) {
    int axis = static_cast<int>(n % 3), a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
    double p[3], q[3];
    p[a1] = q[a1] = rng.uniform();
    p[a2] = q[a2] = rng.uniform();
    p[axis] = rng.uniform(0.0, 0.05);
    q[axis] = rng.uniform(0.95, 1.0);
    // The third corner is `width` away from p, across the sliver's axis.
    double psi = rng.uniform(0.0, 2.0 * std::numbers::pi);
    double r[3] = {p[0], p[1], p[2]};
    r[a1] += width * std::cos(psi);
    r[a2] += width * std::sin(psi);
    uint32_t base = mesh.vertex_count();
    push_vertex(mesh, p[0], p[1], p[2]);
    push_vertex(mesh, q[0], q[1], q[2]);
    push_vertex(mesh, r[0], r[1], r[2]);
    push_triangle(mesh, base, base + 1, base + 2);
  }
  return mesh;
}

}  // namespace pathkd::bench
