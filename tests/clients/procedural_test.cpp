// The embedded procedural scene against its closed-form motion.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "pathkd/anim/animator.hpp"
#include "pathkd/anim/camera.hpp"
#include "pathkd/anim/procedural.hpp"

using namespace pathkd::anim;

TEST(Procedural, SizesAndKinds) {
  const Model m = make_procedural_model();
  ASSERT_EQ(m.instances.size(), 2u);
  EXPECT_EQ(m.meshes[0].triangle_count(), 2u * 160 * 160);
  EXPECT_EQ(m.meshes[1].triangle_count(), 2u * 48 * 24);
  Animator a(m, 0u);
  EXPECT_FALSE(a.rigid(0));
  EXPECT_TRUE(a.rigid(1));
  EXPECT_DOUBLE_EQ(a.duration(), 4.0);
}

TEST(Procedural, RibbonTwistsAndWavesInClosedForm) {
  const ProceduralConfig c;
  const Model m = make_procedural_model(c);
  Animator a(m, 0u);
  const double d = c.duration;
  a.evaluate(d / 4);  // every joint at +twist; wave weight from its spline
  // Wave weight at u = 1/2 of the first segment (td = d/2): 0.5 * 1 + (1/8 - 1/4)
  // * td * (-2/d) = 0.625.
  EXPECT_NEAR(a.morph_weights(0)[0], 0.625, 1e-9);
  const uint32_t n = c.grid;
  const double spacing = 4.0 / (c.joints - 1);
  for (uint32_t k = 0; k < c.joints; ++k) {
    // The grid column at joint k: weight 1 on joint k, rotated k * twist about x.
    const uint32_t ix = k * n / (c.joints - 1);
    const double angle = k * c.twist_deg * std::numbers::pi / 180;
    for (uint32_t iy : {0u, n / 3, n}) {
      const double x = -2 + spacing * k;
      const double y = -1 + 2.0 * iy / n;
      const double z = 0.625 * 0.25 * std::sin(2 * std::numbers::pi * x / 1.3) *
                       std::cos(std::numbers::pi * y / 2);
      const size_t v = size_t{iy} * (n + 1) + ix;
      const auto p = a.positions(0);
      EXPECT_NEAR(p[3 * v], x, 1e-5) << "joint " << k;
      EXPECT_NEAR(p[3 * v + 1], y * std::cos(angle) - z * std::sin(angle), 1e-5)
          << "joint " << k << " iy " << iy;
      EXPECT_NEAR(p[3 * v + 2], y * std::sin(angle) + z * std::cos(angle), 1e-5)
          << "joint " << k << " iy " << iy;
    }
  }
}

TEST(Procedural, TorusOrbitsRigidly) {
  const Model m = make_procedural_model();
  Animator a(m, 0u);
  a.evaluate(0.5);  // orbit 45 degrees about y, spin 90 about x, scale 1
  const pathkd::Transform& t = a.transform(1);
  const double c45 = std::sqrt(0.5);
  // Its center: Ry45 * (2.8, 0.4, 0).
  EXPECT_NEAR(t[3], 2.8 * c45, 1e-5);
  EXPECT_NEAR(t[7], 0.4, 1e-5);
  EXPECT_NEAR(t[11], -2.8 * c45, 1e-5);
  // Spin 90 about x sends local y to local z; then Ry45: (0,0,1) -> (s45, 0, c45).
  EXPECT_NEAR(t[1], c45, 1e-5);
  EXPECT_NEAR(t[5], 0, 1e-5);
  EXPECT_NEAR(t[9], c45, 1e-5);
  a.evaluate(3.0);  // STEP scale 1.3 from t = 2
  const double sx = std::sqrt(t[0] * t[0] + t[4] * t[4] + t[8] * t[8]);
  EXPECT_NEAR(sx, 1.3, 1e-5);
}

TEST(Camera, PrimaryRaysCoverTheBounds) {
  Bounds b;
  b.add({-1, -1, -1});
  b.add({1, 1, 1});
  const Camera cam = frame_bounds(b);
  const auto rays = primary_rays(cam, 64, 32);
  ASSERT_EQ(rays.size(), 64u * 32u);
  // The center ray points at the box center.
  const pathkd::Ray& r = rays[16 * 64 + 32];
  const double to[3] = {-cam.eye.x, -cam.eye.y, -cam.eye.z};
  const double len = std::sqrt(to[0] * to[0] + to[1] * to[1] + to[2] * to[2]);
  EXPECT_GT((r.dir[0] * to[0] + r.dir[1] * to[1] + r.dir[2] * to[2]) / len, 0.999);
  const auto random = random_rays(b, 1000, 7);
  EXPECT_EQ(random.size(), 1000u);
  EXPECT_EQ(random_rays(b, 1000, 7)[999].dir[0], random[999].dir[0]);  // seeded
}
