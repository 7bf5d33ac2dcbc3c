// Traced hits against the double-precision brute-force oracle: seeded random
// soups and the adversarial scenes of issue 2, closest hit and any hit, with
// random, aimed, inside, axis-parallel, windowed, unnormalized rays and rays
// starting on the tree's own split planes.
#include <gtest/gtest.h>

#include <limits>

#include "test_util.hpp"

namespace pathkd::test {
namespace {

/// Rays of every kind plus rays starting on (and parallel to) the planes the frame's structure
/// decides at (split planes, or BVH box faces).
std::vector<Ray> all_rays(uint64_t seed, size_t per_kind, const TestScene& s, const Frame& frame) {
  std::vector<Ray> rays = mixed_rays(seed, per_kind, s);
  std::vector<std::pair<uint32_t, float>> planes;
  if (frame.stats().structure == Structure::kBvh) {
    planes = bvh_planes(download_bvh(frame));
  } else {
    const HostTree tree = download_tree(frame);
    planes = tree_planes(tree);
    for (uint32_t a = 0; a < 3; ++a) {  // the root's faces too
      planes.emplace_back(a, tree.bounds_lo[a]);
      planes.emplace_back(a, tree.bounds_hi[a]);
    }
  }
  Box box = scene_bounds(s);
  if (!box.empty()) {
    std::vector<Ray> on = rays_on_planes(seed + 99, per_kind, planes, box);
    rays.insert(rays.end(), on.begin(), on.end());
  }
  return rays;
}

class SoupHits : public ::testing::TestWithParam<uint64_t> {};

TEST_P(SoupHits, MatchOracle) {
  const uint64_t seed = GetParam();
  const uint32_t sizes[] = {300, 1500, 3000};
  SoupConfig sc;
  sc.shared_vertices = seed % 3 == 0;
  if (seed % 4 == 1) sc.max_size = 0.4f;  // big, heavily straddling triangles
  const TestScene s = random_soup(seed, sizes[seed % 3], sc);
  SCOPED_TRACE(s.name + " seed " + std::to_string(seed));
  Built b = build(s);
  Oracle oracle(make_oracle_scene(s.meshes));
  const std::vector<Ray> rays = all_rays(seed, 400, s, *b.frame);
  expect_hits_match_both(*b.frame, oracle, rays, s.name);
  // Windows cut just before and after each closest hit.
  const std::vector<Hit> hits = b.frame->trace(rays, TraceMode::kClosest);
  const std::vector<Ray> halves = shorten_to_half(rays, hits);
  expect_hits_match_both(*b.frame, oracle, halves, s.name + " half windows");
}

INSTANTIATE_TEST_SUITE_P(Seeds, SoupHits, ::testing::Range<uint64_t>(1, 25));

TEST(Hits, LargeSoup) {
  const TestScene s = random_soup(4242, 100000, {1.0f, 0.0005f, 0.02f});
  SCOPED_TRACE(s.name);
  Built b = build(s);
  Oracle oracle(make_oracle_scene(s.meshes));
  const std::vector<Ray> rays = mixed_rays(4242, 60, s);
  expect_hits_match_both(*b.frame, oracle, rays, s.name);
}

class AdversarialHits : public ::testing::TestWithParam<NamedScene> {};

TEST_P(AdversarialHits, MatchOracle) {
  const TestScene s = GetParam().make();
  SCOPED_TRACE(s.name);
  Built b = build(s);
  Oracle oracle(make_oracle_scene(s.meshes));
  const size_t per_kind = s.triangles() > 5000 ? 150 : 300;
  const std::vector<Ray> rays = all_rays(31, per_kind, s, *b.frame);
  expect_hits_match_both(*b.frame, oracle, rays, s.name, GetParam().max_excused);
  if (s.triangles() == 0) {
    // The empty scene is valid and every ray misses.
    for (const Hit& h : b.frame->trace(rays, TraceMode::kClosest)) {
      ASSERT_EQ(h.prim, kInvalidId);
      ASSERT_EQ(h.mesh, kInvalidId);
      ASSERT_EQ(h.t, INFINITY);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Scenes, AdversarialHits, ::testing::ValuesIn(adversarial_scenes()),
                         named_scene_name);

TEST(Hits, TeapotRaysNearTheTeapot) {
  // Rays placed around the tiny triangles (mesh 1), traced against the whole stadium.
  const TestScene s = teapot_in_stadium(14);
  const TestScene pot{"teapot only", {s.meshes[1]}};
  Built b = build(s);
  Oracle oracle(make_oracle_scene(s.meshes));
  const std::vector<Ray> rays = mixed_rays(14, 300, pot);
  expect_hits_match_both(*b.frame, oracle, rays, s.name + " rays near the teapot", 0.2);
  if (b.frame->stats().structure == Structure::kKd) {
    EXPECT_GT(b.frame->stats().oversized, 0u)
        << "the huge triangle should be on the oversized list";
  }
}

TEST(Hits, PointTrianglesAreNeverHit) {
  // Zero-area triangles whose three vertices coincide have no surface a ray can cross at a
  // definite point; among ordinary triangles, rays far from them must not report them.
  TestScene s = random_soup(51, 200);
  MeshData points;
  Rng rng(52);
  std::uniform_real_distribution<float> u(0, 1);
  for (int k = 0; k < 200; ++k) {
    const float x = u(rng), y = u(rng), z = u(rng);
    points.positions.insert(points.positions.end(), {x, y, z});
    const uint32_t i = uint32_t(k);
    points.indices.insert(points.indices.end(), {i, i, i});
  }
  s.meshes.push_back(points);
  Built b = build(s);
  const std::vector<Ray> rays = make_rays(RayKind::kInside, 53, 3000, s);
  for (TraceMode mode : {TraceMode::kClosest, TraceMode::kAny}) {
    const std::vector<Hit> hits = b.frame->trace(rays, mode);
    size_t point_hits = 0;
    std::string first;
    for (size_t i = 0; i < rays.size(); ++i) {
      if (hits[i].mesh == 1 && point_hits++ == 0) {
        first = describe_ray(rays[i]) + " -> " + describe_hit(hits[i]);
      }
    }
    EXPECT_EQ(point_hits, 0u) << (mode == TraceMode::kClosest ? "closest" : "any") << ": "
                              << point_hits << " rays report a point triangle, e.g. " << first;
  }
  Oracle oracle(make_oracle_scene(s.meshes));
  expect_hits_match_both(*b.frame, oracle, rays, "soup + 200 point triangles");
}

TEST(Hits, DegenerateRays) {
  // Zero directions and inverted windows hit nothing; NaN rays must not crash or hang.
  const TestScene s = random_soup(61, 1000);
  Built b = build(s);
  std::vector<Ray> rays = make_rays(RayKind::kAimed, 62, 200, s);
  for (size_t i = 0; i < rays.size(); ++i) {
    if (i % 2 == 0) {
      rays[i].dir[0] = rays[i].dir[1] = rays[i].dir[2] = (i % 4 == 0) ? 0.0f : -0.0f;
    } else {
      rays[i].tmin = 2.0f;
      rays[i].tmax = 1.0f;
    }
  }
  for (TraceMode mode : {TraceMode::kClosest, TraceMode::kAny}) {
    const std::vector<Hit> hits = b.frame->trace(rays, mode);
    for (size_t i = 0; i < hits.size(); ++i) {
      EXPECT_EQ(hits[i].prim, kInvalidId)
          << "ray " << i << " " << describe_ray(rays[i]) << " -> " << describe_hit(hits[i]);
    }
  }
  std::vector<Ray> nan_rays = make_rays(RayKind::kAimed, 63, 64, s);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (size_t i = 0; i < nan_rays.size(); ++i) {
    float* f = reinterpret_cast<float*>(&nan_rays[i]);
    f[i % 8] = nan;
  }
  EXPECT_NO_THROW(b.frame->trace(nan_rays, TraceMode::kClosest));
  EXPECT_NO_THROW(b.frame->trace(nan_rays, TraceMode::kAny));
}

TEST(Hits, ManyMeshesNameTheirTriangles) {
  // 40 meshes, every third empty, each a small soup moved by its own transform.
  std::vector<MeshData> meshes;
  for (uint32_t k = 0; k < 40; ++k) {
    if (k % 3 == 1) {
      meshes.emplace_back();
      continue;
    }
    MeshData m = random_soup(100 + k, 1 + k % 7, {0.2f, 0.05f, 0.2f}).meshes[0];
    m.transform = kIdentityTransform;
    m.transform[3] = float(k % 5);
    m.transform[7] = float(k / 5) * 0.5f;
    meshes.push_back(std::move(m));
  }
  meshes.emplace_back();  // a trailing empty mesh
  const TestScene s{"40 meshes", meshes};
  Built b = build(s);
  Oracle oracle(make_oracle_scene(s.meshes));
  const std::vector<Ray> rays = mixed_rays(64, 300, s);
  expect_hits_match_both(*b.frame, oracle, rays, s.name);
}

TEST(Hits, TrianglesOnSplitPlanes) {
  // Build the box grid, then add axis-aligned quads lying exactly on its split planes (inside
  // its bounds, so the grid stays the same), rebuild, and trace rays that start on those
  // planes, run parallel to them, and lie in them.
  TestScene s = box_grid(8);
  Built first = build_kd(s);
  const HostTree tree = download_tree(*first.frame);
  std::vector<std::pair<uint32_t, float>> planes = tree_planes(tree);
  if (planes.size() > 24) planes.resize(24);  // the top of the tree: the widest planes
  Box box = scene_bounds(s);
  add_plane_quads(s, planes, box);
  SCOPED_TRACE(s.name);
  Built b = build(s, {});
  const OracleScene os = make_oracle_scene(s.meshes);
  TreeCheckOptions o;
  o.config = b.config;
  expect_tree_ok(*b.frame, os, o, s.name);
  Oracle oracle(os);
  std::vector<Ray> rays = rays_on_planes(77, 1500, planes, box);
  std::vector<Ray> more = all_rays(78, 200, s, *b.frame);
  rays.insert(rays.end(), more.begin(), more.end());
  // Half of the plane rays lie in their plane, and the box grid has faces in those planes: such
  // coplanar pairs are ambiguous by construction, so about half the rays may be excused. (Until
  // tree_planes read real planes in breadth-first order, unused node slots gave NaN planes whose
  // rays missed everything, and a lower cap held.)
  expect_hits_match_both(*b.frame, oracle, rays, s.name, 0.6);
}

TEST(Hits, RaysStartingOnTriangles) {
  // Origins exactly on triangle vertices and on shared edges of a closed mesh, tmin 0.
  const TestScene s = closed_box(6, {0, 0, 0}, {1, 2, 3});
  Built b = build(s);
  Oracle oracle(make_oracle_scene(s.meshes));
  std::vector<Ray> rays;
  Rng rng(5);
  std::uniform_real_distribution<float> u(-1, 1);
  const std::vector<float>& p = s.meshes[0].positions;
  for (size_t v = 0; v + 2 < p.size(); v += 3) {
    for (int k = 0; k < 4; ++k) {
      rays.push_back({{p[v], p[v + 1], p[v + 2]}, 0.0f, {u(rng), u(rng), u(rng)}, INFINITY});
    }
  }
  expect_hits_match_both(*b.frame, oracle, rays, s.name + " origins on vertices", 1.0);
}

}  // namespace
}  // namespace pathkd::test
