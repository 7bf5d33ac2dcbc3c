// The oracle's exact brute force as the benchmark uses it (test::closest_hits,
// tests/oracle), on hand-made cases and the benchmark's generated scenes: known
// hits, edges, vertices, planes, tmin/tmax, thread counts.
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "oracle.hpp"
#include "rays.hpp"
#include "synthetic.hpp"

namespace pathkd::bench {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

Ray ray(float ox, float oy, float oz, float dx, float dy, float dz, float tmin = 0,
        float tmax = kInf) {
  return Ray{{ox, oy, oz}, tmin, {dx, dy, dz}, tmax};
}

using test::OracleHit;

std::vector<OracleHit> closest_hits(const TriangleMesh& mesh, const std::vector<Ray>& rays,
                                    unsigned threads) {
  return test::closest_hits(mesh.positions, mesh.indices, rays, threads);
}

/// Two triangles forming the unit square in z = 0, sharing the diagonal.
TriangleMesh unit_square() {
  TriangleMesh m;
  m.positions = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
  m.indices = {0, 1, 2, 0, 2, 3};
  return m;
}

TEST(Oracle, HitsTheTriangleInFront) {
  auto hits = closest_hits(unit_square(), std::vector{ray(0.75f, 0.25f, 2, 0, 0, -1)}, 1);
  ASSERT_TRUE(hits[0].hit());
  EXPECT_EQ(hits[0].tri, 0u);
  EXPECT_DOUBLE_EQ(hits[0].t, 2.0);
}

TEST(Oracle, BothWindingsHit) {
  auto hits = closest_hits(unit_square(), std::vector{ray(0.25f, 0.75f, -3, 0, 0, 1)}, 1);
  ASSERT_TRUE(hits[0].hit());
  EXPECT_EQ(hits[0].tri, 1u);
  EXPECT_DOUBLE_EQ(hits[0].t, 3.0);
}

TEST(Oracle, SharedEdgeAndVertexAreWatertight) {
  // Through the shared diagonal, and through the shared corner (0, 0).
  std::vector<Ray> rays = {ray(0.5f, 0.5f, 1, 0, 0, -1), ray(0, 0, 1, 0, 0, -1),
                           ray(0.3f, 0.3f, 1, 0, 0, -1)};
  for (const OracleHit& h : closest_hits(unit_square(), rays, 1)) {
    ASSERT_TRUE(h.hit());
    EXPECT_EQ(h.tri, 0u);  // ties go to the lowest index
    EXPECT_DOUBLE_EQ(h.t, 1.0);
  }
}

TEST(Oracle, SeededRaysThroughEdgesOfAClosedMeshNeverEscape) {
  // Rays from the center of a closed torus cross-section aimed at vertices and
  // edge midpoints must hit.
  TriangleMesh torus = make_bumpy_torus(32, 16);
  std::vector<Ray> rays;
  for (uint32_t k = 0; k < torus.indices.size(); k += 7) {
    const float* v = &torus.positions[3 * size_t(torus.indices[k])];
    const float* w = &torus.positions[3 * size_t(torus.indices[k % 3 == 2 ? k - 2 : k + 1])];
    // Ring center of the vertex's ring (major radius 1 in xz).
    double len = std::sqrt(double(v[0]) * v[0] + double(v[2]) * v[2]);
    float c[3] = {float(v[0] / len), 0.0f, float(v[2] / len)};
    for (float s : {0.0f, 0.5f}) {
      float target[3] = {v[0] + s * (w[0] - v[0]), v[1] + s * (w[1] - v[1]),
                         v[2] + s * (w[2] - v[2])};
      rays.push_back(ray(c[0], c[1], c[2], target[0] - c[0], target[1] - c[1], target[2] - c[2]));
    }
  }
  auto hits = closest_hits(torus, rays, 2);
  for (size_t k = 0; k < hits.size(); ++k) EXPECT_TRUE(hits[k].hit()) << "ray " << k;
}

TEST(Oracle, RayInThePlaneMisses) {
  auto hits = closest_hits(unit_square(), std::vector{ray(-1, 0.5f, 0, 1, 0, 0)}, 1);
  EXPECT_FALSE(hits[0].hit());
}

TEST(Oracle, IntervalIsInclusive) {
  TriangleMesh m = unit_square();
  std::vector<Ray> rays = {ray(0.6f, 0.2f, 2, 0, 0, -1, 2.0f, 2.0f),   // t == tmin == tmax
                           ray(0.6f, 0.2f, 2, 0, 0, -1, 2.5f, kInf),   // behind tmin
                           ray(0.6f, 0.2f, 2, 0, 0, -1, 0.0f, 1.5f)};  // beyond tmax
  auto hits = closest_hits(m, rays, 1);
  EXPECT_TRUE(hits[0].hit());
  EXPECT_FALSE(hits[1].hit());
  EXPECT_FALSE(hits[2].hit());
}

TEST(Oracle, ClosestOfStackedTrianglesAndThreadsAgree) {
  // The box grid: many rays, one and two threads give the same answers, and a
  // ray along +z from below the first box hits its z = 0 face at t = 1.
  TriangleMesh boxes = make_box_grid(3, 3, 3);
  Bounds b = bounds_of(boxes);
  auto rays = incoherent_rays(boxes, b, 500, 99);
  rays.push_back(ray(0.5f, 0.25f, -1, 0, 0, 1));
  auto one = closest_hits(boxes, rays, 1);
  auto two = closest_hits(boxes, rays, 2);
  for (size_t k = 0; k < rays.size(); ++k) {
    EXPECT_EQ(one[k].tri, two[k].tri);
    EXPECT_EQ(one[k].t, two[k].t);
  }
  ASSERT_TRUE(one.back().hit());
  EXPECT_DOUBLE_EQ(one.back().t, 1.0);
}

}  // namespace
}  // namespace pathkd::bench
