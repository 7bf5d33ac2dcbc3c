#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "synthetic.hpp"

namespace pathkd::bench {
namespace {

void expect_valid(const TriangleMesh& m) {
  for (uint32_t i : m.indices) ASSERT_LT(i, m.vertex_count());
  for (float x : m.positions) ASSERT_TRUE(std::isfinite(x));
}

TEST(Synthetic, TriangleCounts) {
  EXPECT_EQ(make_bumpy_torus(2048, 1024).triangle_count(), 4194304u);
  EXPECT_EQ(make_box_grid(44, 44, 44).triangle_count(), 1022208u);
  EXPECT_EQ(make_crossing_slivers(1000, 1e-3f, 1).triangle_count(), 1000u);
  EXPECT_EQ(make_teapot_in_stadium(1 << 20, 1000).triangle_count(), (1u << 20) + 1);
}

TEST(Synthetic, MeshesAreValid) {
  expect_valid(make_bumpy_torus(64, 32));
  expect_valid(make_box_grid(3, 4, 5));
  expect_valid(make_crossing_slivers(3000, 1e-3f, 2));
  expect_valid(make_teapot_in_stadium(5000, 1000));
}

TEST(Synthetic, StadiumGroundDwarfsTheObject) {
  TriangleMesh m = make_teapot_in_stadium(5000, 1000);
  Bounds b = bounds_of(m);
  EXPECT_GT(b.hi[0] - b.lo[0], 1000.0);
  EXPECT_LT(b.hi[1] - b.lo[1], 1.0);
}

TEST(Synthetic, FarCornersSurroundTheObject) {
  TriangleMesh m = make_bumpy_torus(64, 32);
  const Bounds object = bounds_of(m);
  const uint32_t triangles = m.triangle_count();
  add_far_corners(m, 1000.0);
  expect_valid(m);
  EXPECT_EQ(m.triangle_count(), triangles + 8);
  // The scene is 1000 times the object's largest extent across, centred on it.
  double extent = 0.0;
  for (int a = 0; a < 3; ++a) extent = std::max(extent, object.hi[a] - object.lo[a]);
  const Bounds scene = bounds_of(m);
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(scene.lo[a], object.center(a) - 500.0 * extent, 1e-3 * extent) << a;
    EXPECT_NEAR(scene.hi[a], object.center(a) + 500.0 * extent + (a < 2 ? 0.05 * extent : 0.0),
                1e-3 * extent)
        << a;
  }
}

}  // namespace
}  // namespace pathkd::bench
