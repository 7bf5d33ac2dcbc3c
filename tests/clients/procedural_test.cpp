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
  // Ribbon, torus, ground, three props drawing one box mesh.
  ASSERT_EQ(m.instances.size(), 6u);
  ASSERT_EQ(m.meshes.size(), 4u);
  EXPECT_EQ(m.meshes[0].triangle_count(), 2u * 160 * 160);
  EXPECT_EQ(m.meshes[1].triangle_count(), 2u * 48 * 24);
  EXPECT_EQ(m.meshes[2].triangle_count(), 2u * 32 * 32);
  EXPECT_EQ(m.meshes[3].triangle_count(), 12u * 4 * 4);
  for (uint32_t k = 3; k < 6; ++k) EXPECT_EQ(m.instances[k].mesh, 3u);
  Animator a(m, 0u);
  EXPECT_FALSE(a.rigid(0));
  EXPECT_TRUE(a.rigid(1));
  // All three motions.
  const pathkd::Motion expected[] = {pathkd::Motion::kDeforming, pathkd::Motion::kRigid,
                                     pathkd::Motion::kStatic,    pathkd::Motion::kRigid,
                                     pathkd::Motion::kRigid,     pathkd::Motion::kRigid};
  for (size_t i = 0; i < 6; ++i) EXPECT_EQ(a.motion(i), expected[i]) << "instance " << i;
  // The props draw one mesh: with instances, the second and third are the first's.
  const auto meshes = a.mesh_data(true);
  const int32_t instance_of[] = {-1, -1, -1, -1, 3, 3};
  for (size_t i = 0; i < 6; ++i) EXPECT_EQ(meshes[i].instance_of, instance_of[i]) << i;
  for (const auto& mesh : a.mesh_data()) EXPECT_EQ(mesh.instance_of, pathkd::kNotInstance);
  EXPECT_DOUBLE_EQ(a.duration(), 4.0);
}

TEST(Procedural, WithoutGroundAndPropsIsTheRibbonAndTorus) {
  ProceduralConfig c;
  c.ground_grid = 0;
  c.props = 0;
  const Model m = make_procedural_model(c);
  ASSERT_EQ(m.instances.size(), 2u);
  EXPECT_EQ(m.triangle_count(), 2u * 160 * 160 + 2u * 48 * 24);
}

TEST(Procedural, GroundIsStillAndPropsCircleOnIt) {
  const ProceduralConfig c;
  const Model m = make_procedural_model(c);
  Animator a(m, 0u);
  const Bounds rest = [&] {
    a.evaluate(0);
    return a.bounds();
  }();
  // The ground spans 7.2 x 7.2 at y = -1.6, under everything.
  EXPECT_NEAR(rest.lo.y, -1.6, 1e-6);
  EXPECT_NEAR(rest.lo.x, -3.6, 1e-6);
  EXPECT_NEAR(rest.hi.z, 3.6, 1e-6);
  const pathkd::Transform ground = a.transform(2);
  for (double t : {0.0, 0.7, 1.9, 3.3}) {
    a.evaluate(t);
    EXPECT_EQ(a.transform(2), ground) << "t " << t;  // static
    for (size_t k = 3; k < 6; ++k) {
      const pathkd::Transform& p = a.transform(k);
      // Each prop's center stays 3 from the y axis, resting on the ground or hopping.
      EXPECT_GT(std::hypot(p[3], p[11]), 2.9) << "t " << t << " prop " << k;
      EXPECT_GE(p[7], -1.6 + 0.25 - 1e-5);
      EXPECT_LE(p[7], -1.6 + 0.25 + 0.3 + 1e-5);
    }
  }
  // The props move from frame to frame.
  a.evaluate(0.5);
  const pathkd::Transform before = a.transform(3);
  a.evaluate(0.75);
  EXPECT_NE(a.transform(3), before);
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
