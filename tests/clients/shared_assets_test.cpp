// The animated glTF samples of ../shared/data/animated against the reference
// evaluator, at known times; skipped when the shared folder is absent.
#include <gtest/gtest.h>

#include <filesystem>

#include "pathkd/anim/animator.hpp"
#include "pathkd/anim/gltf_loader.hpp"
#include "reference_evaluator.hpp"

using namespace pathkd::anim;
using pathkd::test::ReferenceEvaluator;

namespace {

std::string asset(const std::string& relative) {
  return std::string(PATHKD_SHARED_DATA) + "/animated/" + relative;
}

#define REQUIRE_ASSET(path)                           \
  if (!std::filesystem::exists(path))                 \
  GTEST_SKIP() << "shared data not found: " << (path) \
               << " (set -DPATHKD_SHARED_DATA=<folder of ../shared/data>)"

double scene_size(const std::vector<double>& p) {
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
  for (size_t i = 0; i < p.size(); ++i) {
    lo[i % 3] = std::min(lo[i % 3], p[i]);
    hi[i % 3] = std::max(hi[i % 3], p[i]);
  }
  return std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
}

// The skinned instance's positions match the reference at several times.
void compare_skinned(const std::string& path) {
  const Model model = load_gltf(path);
  const ReferenceEvaluator ref(path);
  ASSERT_EQ(model.instances.size(), 1u);
  ASSERT_FALSE(model.animations.empty());
  const int node = ref.first_mesh_node();
  ASSERT_EQ(model.instances[0].node, static_cast<uint32_t>(node));
  Animator a(model, 0u);
  ASSERT_FALSE(a.rigid(0));
  const double d = a.duration();
  ASSERT_GT(d, 0);
  for (double f : {0.0, 0.13, 0.5, 0.77, 1.0}) {
    const double t = f * d;
    a.evaluate(t);
    const std::vector<double> expected = ref.positions(node, 0, t);
    const auto got = a.positions(0);
    ASSERT_EQ(got.size(), expected.size());
    const double tol = 1e-5 * scene_size(expected) + 1e-6;
    double worst = 0;
    size_t worst_v = 0;
    for (size_t i = 0; i < expected.size(); ++i) {
      const double e = std::abs(got[i] - expected[i]);
      if (e > worst) {
        worst = e;
        worst_v = i / 3;
      }
    }
    EXPECT_LE(worst, tol) << path << " t=" << t << ": vertex " << worst_v << " off by " << worst;
  }
  // The pose moves: the positions a fifth into the clip differ from its start.
  a.evaluate(0.2 * d);
  const std::vector<float> mid(a.positions(0).begin(), a.positions(0).end());
  a.evaluate(0);
  double moved = 0;
  for (size_t i = 0; i < mid.size(); ++i)
    moved = std::max(moved, double(std::abs(mid[i] - a.positions(0)[i])));
  EXPECT_GT(moved, 0) << path << " does not move";
}

}  // namespace

TEST(SharedAssets, SimpleSkin) {
  const std::string path = asset("SimpleSkin/SimpleSkin.gltf");
  REQUIRE_ASSET(path);
  compare_skinned(path);
  // Worked by hand: keyframe 2 (t = 1 s) rotates joint 1 (node 2) by
  // (0, 0, 0.707, 0.707), 90 degrees about z; vertex 9 (1, 2, 0) is fully on
  // joint 1, whose matrix is T(0,1,0) * Rz90 * IBM with IBM = T(-0.5, -1, 0):
  // (1,2) -> (0.5, 1) -> (-1, 0.5) -> (-1, 1.5).
  const Model model = load_gltf(path);
  Animator a(model, 0u);
  a.evaluate(1.0);
  const auto p = a.positions(0);
  const auto& mesh = model.meshes[0];
  ASSERT_EQ(mesh.vertex_count(), 10u);
  EXPECT_FLOAT_EQ(mesh.weights[9 * 4 + 1], 1.0f);  // assumption of the hand calculation
  EXPECT_NEAR(p[27], -1.0, 1e-5);
  EXPECT_NEAR(p[28], 1.5, 1e-5);
}

TEST(SharedAssets, RiggedFigure) {
  const std::string path = asset("RiggedFigure/RiggedFigure.gltf");
  REQUIRE_ASSET(path);
  compare_skinned(path);
}

TEST(SharedAssets, CesiumMan) {
  const std::string path = asset("CesiumMan/CesiumMan.glb");
  REQUIRE_ASSET(path);
  compare_skinned(path);
}

TEST(SharedAssets, BrainStemMovesAndKeepsItsTriangles) {
  const std::string path = asset("BrainStem/BrainStem.glb");
  REQUIRE_ASSET(path);
  compare_skinned(path);
  EXPECT_EQ(load_gltf(path).triangle_count(), 61666u);
}

TEST(SharedAssets, InterpolationTestClips) {
  const std::string path = asset("InterpolationTest/InterpolationTest.gltf");
  REQUIRE_ASSET(path);
  const Model model = load_gltf(path);
  const ReferenceEvaluator ref(path);
  ASSERT_EQ(model.animations.size(), 9u);
  bool seen[3] = {false, false, false};
  for (uint32_t anim = 0; anim < model.animations.size(); ++anim) {
    const Animation& clip = model.animations[anim];
    for (const Sampler& s : clip.samplers) seen[static_cast<int>(s.interpolation)] = true;
    Animator a(model, anim);
    for (int step = 0; step <= 40; ++step) {
      const double t = clip.duration * step / 40.0;
      a.evaluate(t);
      for (size_t i = 0; i < a.instance_count(); ++i) {
        EXPECT_TRUE(a.rigid(i));
        const uint32_t node = model.instances[i].node;
        const auto w = ref.world(static_cast<int>(node), static_cast<int>(anim), t);
        const pathkd::Transform& got = a.transform(i);
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 4; ++c)
            ASSERT_NEAR(got[r * 4 + c], w[r * 4 + c], 1e-4)
                << clip.name << " t=" << t << " node " << node << " [" << r << "," << c << "]";
      }
    }
  }
  EXPECT_TRUE(seen[0] && seen[1] && seen[2]) << "STEP, LINEAR and CUBICSPLINE all present";
}

TEST(SharedAssets, MorphStressTestWeights) {
  const std::string path = asset("MorphStressTest/MorphStressTest.gltf");
  REQUIRE_ASSET(path);
  const Model model = load_gltf(path);
  const ReferenceEvaluator ref(path);
  ASSERT_EQ(model.instances.size(), 1u);
  ASSERT_EQ(model.meshes[model.instances[0].mesh].targets.size(), 8u);
  const int node = static_cast<int>(model.instances[0].node);
  for (uint32_t anim = 0; anim < model.animations.size(); ++anim) {
    Animator a(model, anim);
    const double d = a.duration();
    double max_weight = 0;
    for (int step = 0; step <= 30; ++step) {
      const double t = d * step / 30.0 + 0.011;
      a.evaluate(t);
      const std::vector<double> w = ref.weights(node, static_cast<int>(anim), t);
      ASSERT_EQ(a.morph_weights(0).size(), w.size());
      for (size_t k = 0; k < w.size(); ++k) {
        EXPECT_NEAR(a.morph_weights(0)[k], w[k], 1e-6) << model.animations[anim].name << " t=" << t;
        max_weight = std::max(max_weight, std::abs(w[k]));
      }
      const std::vector<double> p = ref.positions(node, static_cast<int>(anim), t);
      ASSERT_EQ(a.positions(0).size(), p.size());
      for (size_t i = 0; i < p.size(); ++i)
        ASSERT_NEAR(a.positions(0)[i], p[i], 1e-4) << "t=" << t << " i=" << i;
    }
    EXPECT_GT(max_weight, 0.5) << model.animations[anim].name << " never drives its targets";
  }
}
