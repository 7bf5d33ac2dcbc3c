// Ray reordering (BuildConfig::ray_order, engine/src/ray_order.cpp,
// kernels/ray_order.cl): a batch traced sorted by octant and origin gives
// every ray the hit it gets in the caller's order, written back to the
// caller's position, for both structures, one ray or packets per work-item;
// odd rays (origins outside the scene, NaN origins or windows, zero
// directions) and odd batches (one ray, an empty scene) included.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "test_util.hpp"

namespace pathkd::test {
namespace {

std::unique_ptr<Scene> make_scene(const TestScene& s, Structure structure, uint32_t lanes,
                                  RayOrder order) {
  BuildConfig config;
  config.structure = structure;
  config.rays_per_work_item = lanes;
  config.ray_order = order;
  return std::make_unique<Scene>(engine(), s.meshes, config);
}

/// Random rays of every kind (incoherent: kAuto sorts them too), plus odd ones.
std::vector<Ray> odd_and_random_rays(const TestScene& s) {
  std::vector<Ray> rays = mixed_rays(31, 900, s);
  const Box box = scene_bounds(s);
  const float far = float(10 * std::max(box.diagonal(), 1.0));
  rays.push_back({{far, -far, far}, 0.0f, {-1, 1, -1}, INFINITY});  // outside the bounds
  rays.push_back({{NAN, 0, 0}, 0.0f, {1, 0, 0}, INFINITY});         // NaN origin
  rays.push_back({{0, 0, 0}, NAN, {0, 1, 0}, INFINITY});            // NaN window
  rays.push_back({{0, 0, 0}, 0.0f, {0, 0, 0}, INFINITY});           // zero direction
  rays.push_back({{-far, 0, 0}, 0.0f, {1, 0, 0}, INFINITY});        // axis-parallel
  rays.push_back({{0, 0, 0}, 2.0f, {1, 0, 0}, 1.0f});               // empty window
  return rays;
}

void expect_orders_agree(const TestScene& s, const std::string& what) {
  const std::vector<Ray> rays = odd_and_random_rays(s);
  ASSERT_GE(rays.size(), 4096u) << "kAuto only sorts batches of at least 4,096 rays";
  Oracle oracle(make_oracle_scene(s.meshes));
  for (Structure structure : {Structure::kKd, Structure::kBvh}) {
    for (uint32_t lanes : {1u, 8u}) {
      const std::string name = what + ", " + structure_name(structure) + ", " +
                               std::to_string(lanes) + " rays per work-item";
      auto given = make_scene(s, structure, lanes, RayOrder::kAsGiven);
      auto sorted = make_scene(s, structure, lanes, RayOrder::kSorted);
      auto automatic = make_scene(s, structure, lanes, RayOrder::kAuto);
      auto fg = given->build(), fs = sorted->build(), fa = automatic->build();
      expect_same_answers(*fg, *fs, rays, name + ", sorted");
      expect_same_answers(*fg, *fa, rays, name + ", auto");
      // One ray's any hit does not depend on its neighbours except in a BVH packet.
      if (structure == Structure::kKd || lanes == 1) {
        const std::vector<Hit> ag = fg->trace(rays, TraceMode::kAny);
        const std::vector<Hit> as = fs->trace(rays, TraceMode::kAny);
        size_t differ = 0;
        for (size_t i = 0; i < rays.size(); ++i) {
          differ += std::memcmp(&ag[i], &as[i], sizeof(Hit)) != 0 ? 1 : 0;
        }
        EXPECT_EQ(differ, 0u) << name << ": any hits differ when sorted";
      }
      expect_hits_match_both(*fs, oracle, std::span<const Ray>(rays.data(), rays.size() - 6),
                             name + ", sorted");
    }
  }
}

TEST(RayOrder, SortedBatchesGetTheSameHitsInTheCallersOrder) {
  const TestScene soup = random_soup(77, 3000);
  expect_orders_agree(soup, soup.name);
  const TestScene sphere = icosphere(4, 1.0f);
  expect_orders_agree(sphere, "icosphere");
}

TEST(RayOrder, AdversarialScenes) {
  for (const NamedScene& named : adversarial_scenes()) {
    SCOPED_TRACE(named.name);
    const TestScene s = named.make();
    const std::vector<Ray> rays = odd_and_random_rays(s);
    for (Structure structure : {Structure::kKd, Structure::kBvh}) {
      auto given = make_scene(s, structure, 8, RayOrder::kAsGiven);
      auto sorted = make_scene(s, structure, 8, RayOrder::kSorted);
      expect_same_answers(*given->build(), *sorted->build(), rays,
                          named.name + ", " + structure_name(structure));
    }
  }
}

TEST(RayOrder, OneRayAndEmptyScenes) {
  const TestScene s = icosphere(2, 1.0f);
  const std::vector<Ray> one = {{{0.1f, 0.2f, 3.0f}, 0.0f, {0, 0, -1}, INFINITY}};
  for (Structure structure : {Structure::kKd, Structure::kBvh}) {
    auto sorted = make_scene(s, structure, 8, RayOrder::kSorted);
    const std::vector<Hit> h = sorted->build()->trace(one, TraceMode::kClosest);
    EXPECT_NE(h[0].prim, kInvalidId) << structure_name(structure);
    auto empty = make_scene(empty_scene(), structure, 8, RayOrder::kSorted);
    const std::vector<Ray> rays = mixed_rays(3, 100, s);
    for (const Hit& hit : empty->build()->trace(rays, TraceMode::kClosest)) {
      EXPECT_EQ(hit.prim, kInvalidId);
    }
  }
}

TEST(RayOrder, UnknownOrdersAreRefused) {
  BuildConfig config;
  config.ray_order = static_cast<RayOrder>(7);
  try {
    Scene scene(engine(), one_triangle().meshes, config);
    ADD_FAILURE() << "ray_order 7 was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
    EXPECT_NE(std::string(e.what()).find("ray_order"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace pathkd::test
