#include <cmath>

#include <gtest/gtest.h>

#include "rays.hpp"
#include "synthetic.hpp"

namespace pathkd::bench {
namespace {

TEST(Rays, PrimaryRaysAreUnitAndCenterLooksAtTheScene) {
  TriangleMesh torus = make_bumpy_torus(16, 8);
  Bounds b = bounds_of(torus);
  Camera cam = frame_scene(b);
  auto rays = primary_rays(cam, 64, 64);
  ASSERT_EQ(rays.size(), 64u * 64u);
  for (const Ray& r : rays) {
    double len = std::sqrt(r.dir[0] * r.dir[0] + r.dir[1] * r.dir[1] + r.dir[2] * r.dir[2]);
    EXPECT_NEAR(len, 1.0, 1e-6);
  }
  // The eye lies outside the bounds, so the bounding sphere is fully in view.
  double d2 = 0;
  for (int a = 0; a < 3; ++a) d2 += std::pow(cam.eye[a] - b.center(a), 2);
  EXPECT_GT(std::sqrt(d2), b.diagonal());
}

TEST(Rays, IncoherentRaysAreSeededAndStartOnTheSurface) {
  TriangleMesh boxes = make_box_grid(2, 2, 2);
  Bounds b = bounds_of(boxes);
  auto a = incoherent_rays(boxes, b, 1000, 5);
  auto c = incoherent_rays(boxes, b, 1000, 5);
  ASSERT_EQ(a.size(), 1000u);
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].org[0], c[k].org[0]);
    EXPECT_EQ(a[k].dir[2], c[k].dir[2]);
    EXPECT_FLOAT_EQ(a[k].tmin, float(kIncoherentTminScale * b.diagonal()));
    // Box faces lie on integer planes: some coordinate of the origin is integral.
    bool on_face = false;
    for (float x : a[k].org) on_face |= std::abs(x - std::round(x)) < 1e-6f;
    EXPECT_TRUE(on_face) << k;
  }
}

TEST(Rays, EvenSubsample) {
  auto s = even_subsample(10, 4);
  EXPECT_EQ(s, (std::vector<uint32_t>{0, 2, 5, 7}));
  EXPECT_EQ(even_subsample(3, 10).size(), 3u);
}

}  // namespace
}  // namespace pathkd::bench
