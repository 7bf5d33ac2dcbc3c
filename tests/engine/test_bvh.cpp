// The BVH built from the same construction: refits against fresh rebuilds on deformed meshes,
// the rebuild policy, its leaves against the tree's definition, and configuration refusals.
// (The oracle scenes, adversarial scenes and watertightness tests run for the BVH as
// engine.*.bvh.)
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "test_util.hpp"

namespace pathkd::test {
namespace {

/// The mesh's positions moved by a smooth wave (a skinned character's kind of motion).
std::vector<float> wave(const std::vector<float>& p, float phase, float amplitude) {
  std::vector<float> out(p);
  for (size_t i = 0; i + 2 < p.size(); i += 3) {
    out[i + 1] += amplitude * std::sin(4.0f * p[i] + phase);
    out[i + 2] += amplitude * std::cos(3.0f * p[i + 1] + phase);
  }
  return out;
}

/// A BVH that refits every frame after the first (no rebuild by frame count or area growth).
BuildConfig refit_every_frame() {
  BuildConfig cfg;
  cfg.structure = Structure::kBvh;
  cfg.refit = true;
  cfg.refit_max_frames = 100;
  cfg.refit_max_area_growth = 100.0f;
  return cfg;
}

TEST(Bvh, RefitMatchesAFreshRebuildOnDeformedMeshes) {
  const TestScene base = icosphere(5, 1.0f);  // 20,480 triangles, shared vertices
  const BuildConfig refit_cfg = refit_every_frame();
  BuildConfig fresh_cfg;
  fresh_cfg.structure = Structure::kBvh;
  Scene refitted(engine(), base.meshes, refit_cfg);
  ASSERT_FALSE(refitted.build()->stats().refitted) << "the first frame is always a build";
  for (int frame = 1; frame <= 4; ++frame) {
    const std::vector<float> p = wave(base.meshes[0].positions, 0.7f * frame, 0.05f * frame);
    refitted.set_positions(0, p);
    std::shared_ptr<const Frame> r = refitted.build();
    EXPECT_TRUE(r->stats().refitted) << "frame " << frame;
    std::vector<MeshData> now = base.meshes;
    now[0].positions = p;
    Scene fresh(engine(), now, fresh_cfg);
    std::shared_ptr<const Frame> f = fresh.build();
    EXPECT_FALSE(f->stats().refitted);
    const TestScene moved{base.name + " frame " + std::to_string(frame), now};
    const OracleScene os = make_oracle_scene(now);
    const TreeReport report = check_frame(*r, os, {});
    EXPECT_TRUE(report.ok()) << moved.name << ": " << report.text();
    const std::vector<Ray> rays = mixed_rays(40 + frame, 300, moved);
    expect_same_answers(*r, *f, rays, moved.name + ": refit against rebuild");
    expect_hits_match_both(*r, Oracle(os), rays, moved.name + " (refitted)");
  }
}

// A refit climbs the wide nodes themselves (bvh.cl, climb_from): with the positions unchanged
// it must reproduce the rebuild's wide nodes byte for byte (boxes, children, empty slots), on a
// deep tree, on copies of one triangle (sub codes and id splits), and on a tree of one leaf
// (in no slot). Then moved, its hits are the oracle's.
TEST(Bvh, RefitOfUnchangedPositionsReproducesTheRebuild) {
  for (const TestScene& scene :
       {icosphere(5, 1.0f), copies_of_one_triangle(3000), random_soup(7, 5)}) {
    Scene s(engine(), scene.meshes, refit_every_frame());
    std::shared_ptr<const Frame> built = s.build();
    ASSERT_FALSE(built->stats().refitted) << scene.name;
    s.set_positions(0, scene.meshes[0].positions);
    std::shared_ptr<const Frame> refitted = s.build();
    ASSERT_TRUE(refitted->stats().refitted) << scene.name;
    const HostBvh a = download_bvh(*built), b = download_bvh(*refitted);
    ASSERT_EQ(a.nodes.size(), b.nodes.size()) << scene.name;
    EXPECT_EQ(a.root, b.root) << scene.name;
    // A tree of one leaf has no wide nodes (and memcmp may not be given their null data).
    EXPECT_TRUE(a.nodes.empty() || std::memcmp(a.nodes.data(), b.nodes.data(),
                                               a.nodes.size() * sizeof(HostBvh::Node)) == 0)
        << scene.name << ": the refit's wide nodes differ from the rebuild's";
    EXPECT_EQ(a.triangles, b.triangles) << scene.name;

    std::vector<MeshData> now = scene.meshes;
    now[0].positions = wave(scene.meshes[0].positions, 0.3f, 0.02f);
    s.set_positions(0, now[0].positions);
    std::shared_ptr<const Frame> moved = s.build();
    ASSERT_TRUE(moved->stats().refitted) << scene.name;
    const TestScene moved_scene{scene.name + " moved", now};
    const OracleScene os = make_oracle_scene(now);
    const TreeReport report = check_frame(*moved, os, {});
    EXPECT_TRUE(report.ok()) << moved_scene.name << ": " << report.text();
    expect_hits_match_both(*moved, Oracle(os), mixed_rays(11, 300, moved_scene),
                           moved_scene.name + " (refitted)");
  }
}

TEST(Bvh, RefitFollowsEveryMeshsPositionsAndTransform) {
  // Two meshes: one deformed, one moved by its transform; the refit reads each triangle's
  // vertex ids in the rebuild's order and its own mesh's transform.
  std::vector<MeshData> m = {icosphere(3, 1.0f).meshes[0], random_soup(81, 2000).meshes[0]};
  const BuildConfig cfg = refit_every_frame();
  BuildConfig fresh_cfg;
  fresh_cfg.structure = Structure::kBvh;
  Scene scene(engine(), m, cfg);
  ASSERT_FALSE(scene.build()->stats().refitted);
  std::vector<MeshData> cur = m;
  for (int frame = 1; frame <= 3; ++frame) {
    cur[0].positions = wave(m[0].positions, 0.5f * frame, 0.04f * frame);
    scene.set_positions(0, cur[0].positions);
    cur[1].transform = rotation_z(0.2 * frame, 1.0, {0.1 * frame, -0.05 * frame, 0});
    scene.set_transform(1, cur[1].transform);
    std::shared_ptr<const Frame> r = scene.build();
    ASSERT_TRUE(r->stats().refitted) << "frame " << frame;
    Scene fresh(engine(), cur, fresh_cfg);
    const TestScene now{"sphere and soup, frame " + std::to_string(frame), cur};
    const OracleScene os = make_oracle_scene(cur);
    EXPECT_TRUE(check_frame(*r, os, {}).ok()) << now.name;
    const std::vector<Ray> rays = mixed_rays(90 + frame, 300, now);
    expect_same_answers(*r, *fresh.build(), rays, now.name + ": refit against rebuild");
    expect_hits_match_both(*r, Oracle(os), rays, now.name + " (refitted)");
  }
}

TEST(Bvh, HeldRefitFramesKeepTheirBoxes) {
  // Refit frames share the rebuild's topology (nodes, leaf table, order) and write new
  // triangles and boxes into recycled buffers: a refit frame still held keeps its own.
  const TestScene base = icosphere(4, 1.0f);
  const BuildConfig cfg = refit_every_frame();
  Scene scene(engine(), base.meshes, cfg);
  const std::shared_ptr<const Frame> rebuilt = scene.build();
  std::vector<MeshData> held_meshes = base.meshes;
  held_meshes[0].positions = wave(base.meshes[0].positions, 0.3f, 0.05f);
  scene.set_positions(0, held_meshes[0].positions);
  const std::shared_ptr<const Frame> held = scene.build();
  ASSERT_TRUE(held->stats().refitted);
  const FrameBuffers held_buffers = frame_buffers(*held);
  EXPECT_EQ(held_buffers.topology, frame_buffers(*rebuilt).topology);
  for (int frame = 2; frame <= 5; ++frame) {
    scene.set_positions(0, wave(base.meshes[0].positions, 0.3f * frame, 0.05f * frame));
    std::shared_ptr<const Frame> r = scene.build();
    ASSERT_TRUE(r->stats().refitted);
    for (uintptr_t b : frame_buffers(*r).contents) {
      EXPECT_EQ(std::count(held_buffers.contents.begin(), held_buffers.contents.end(), b), 0)
          << "refit " << frame << " wrote the held frame's triangles or boxes";
    }
  }
  const TestScene held_scene{base.name + " refit 1", held_meshes};
  const OracleScene os = make_oracle_scene(held_meshes);
  EXPECT_TRUE(check_frame(*held, os, {}).ok());
  expect_hits_match_both(*held, Oracle(os), mixed_rays(71, 300, held_scene),
                         held_scene.name + " after four more refits");
}

TEST(Bvh, RebuildPolicy) {
  const TestScene base = icosphere(4, 1.0f);
  BuildConfig cfg;
  cfg.structure = Structure::kBvh;
  cfg.refit = true;
  cfg.refit_max_frames = 3;
  cfg.refit_max_area_growth = 1.5f;
  Scene scene(engine(), base.meshes, cfg);
  std::vector<bool> refitted;
  for (int frame = 0; frame < 9; ++frame) {
    scene.set_positions(0, wave(base.meshes[0].positions, 0.1f * frame, 0.01f));
    refitted.push_back(scene.build()->stats().refitted);
  }
  // Build, three refits, a rebuild, three refits, a rebuild.
  const std::vector<bool> expected = {false, true, true, true, false, true, true, true, false};
  EXPECT_EQ(refitted, expected);
  // Grow the boxes' area past 1.5 times the last rebuild's: that frame still refits, the next
  // one rebuilds.
  std::vector<float> big = base.meshes[0].positions;
  for (float& x : big) x *= 1.5f;  // area x 2.25
  scene.set_positions(0, big);
  EXPECT_TRUE(scene.build()->stats().refitted);
  EXPECT_FALSE(scene.build()->stats().refitted);
}

TEST(Bvh, SameHitsAsTheKdTree) {
  // Both structures answer the same contract: the same closest triangle and t on every ray.
  for (uint64_t seed : {61u, 62u, 63u}) {
    const TestScene s = random_soup(seed, 4000);
    Built kd = build_kd(s);
    BuildConfig c;
    c.structure = Structure::kBvh;
    Scene bvh(engine(), s.meshes, c);
    const std::vector<Ray> rays = mixed_rays(seed, 400, s);
    expect_same_answers(*kd.frame, *bvh.build(), rays, s.name + ": BVH against kd");
  }
}

TEST(Bvh, TrianglesSharingACodeAreSplitIntoLeaves) {
  // With 9 code bits (an 8^3 grid over the unit scene) 12,000 triangles clustered within 0.05
  // of the origin share one cell, as a detailed object does in a scene far larger than it at
  // the full code bits; their run crosses the build's blocks of keys (8,192 triangles each at
  // most), so the passes that find and reorder it meet it from two work-items. Both structures
  // order such a run by sub codes on its cell and split it below the code (the kd-tree's case is
  // Stages.KdTreeSplitsTrianglesSharingACode); the BVH's leaves stay within max_leaf_size and
  // compact (the cluster's ids are in random places: split by id alone, a leaf's box would span
  // most of the cluster).
  const TestScene s = soup_with_dense_cluster();
  BuildConfig kd_cfg;
  kd_cfg.max_code_bits = 9;
  BuildConfig cfg = kd_cfg;
  cfg.structure = Structure::kBvh;
  // The precondition, from the kd-tree's sorted keys: a run of equal codes longer than a leaf.
  Scene kd(engine(), s.meshes, kd_cfg);
  keep_sorted_keys(kd, true);
  const HostTree tree = download_tree(*kd.build());
  ASSERT_GE(longest_run(tree.sorted_keys, tree.grid.id_bits), 12000u)
      << "no long run of equal codes: the test proves nothing";

  Scene bvh(engine(), s.meshes, cfg);
  const auto frame = bvh.build();
  const OracleScene oracle_scene = make_oracle_scene(s.meshes);
  const HostBvh b = download_bvh(*frame);
  const TreeReport r = check_bvh(b, frame->stats(), oracle_scene);
  EXPECT_TRUE(r.ok()) << r.text();
  uint32_t largest = 0;
  double diagonal_sum = 0.0;
  int cluster_leaves = 0;
  for (size_t k = 0; k + 1 < b.leaf_first.size(); ++k) {
    largest = std::max(largest, b.leaf_first[k + 1] - b.leaf_first[k]);
    // The box of a leaf of the cluster's triangles (global ids from 1000 on).
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    bool in_cluster = true;
    for (uint32_t slot = b.leaf_first[k]; slot < b.leaf_first[k + 1]; ++slot) {
      const uint32_t id = b.sorted_ids[slot];
      in_cluster = in_cluster && id >= 1000;
      for (int v = 0; v < 9; ++v) {
        const double x = b.triangles[size_t(id) * 9 + size_t(v)];
        lo[v % 3] = std::min(lo[v % 3], x);
        hi[v % 3] = std::max(hi[v % 3], x);
      }
    }
    if (!in_cluster) continue;
    diagonal_sum +=
        std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                  (hi[2] - lo[2]) * (hi[2] - lo[2]));
    ++cluster_leaves;
  }
  EXPECT_LE(largest, leaf_size_of(cfg));
  ASSERT_GT(cluster_leaves, 40);
  // Leaves of the cluster in Morton order on its own grid span a small part of its diagonal
  // on average (0.006 of 0.087 here); split by id alone, 8 triangles in random places span
  // most of it (0.069).
  EXPECT_LT(diagonal_sum / cluster_leaves, 0.4 * 0.05 * std::sqrt(3.0));
  EXPECT_TRUE(frame_bytes(*frame) == frame_bytes(*bvh.build())) << "two builds differ";

  Oracle oracle(oracle_scene);
  const std::vector<Ray> rays = rays_at_dense_cluster(s);
  expect_hits_match_both(*frame, oracle, rays, s.name + " [bvh]");
}

TEST(Bvh, LeavesAreTheLargestSubtreesOfAtMostALeafOfTriangles) {
  // The build finds the leaves from the split bits before linking any node (tree.cl,
  // bvh_leaf_starts: 8 bits compared at once either side, a byte loop near the ends, every
  // triangle its own run above kLeafSearch). A split the search misses merges leaves past
  // max_leaf_size, and the hits would still be exact (an extra one is undone by the climb,
  // which collapses runs of at most a leaf), so the leaves are compared with the tree's
  // definition, on scenes with distinct codes, a long run of equal codes (sub codes), exact
  // duplicates (split by id) and sizes around the search's reach.
  std::vector<TestScene> scenes = {random_soup(80, 20000), one_finest_cell(81, 3000),
                                   copies_of_one_triangle(3000), soup_with_dense_cluster()};
  for (uint32_t t : {1u, 2u, 8u, 9u, 10u, 11u, 17u, 40u}) scenes.push_back(random_soup(90 + t, t));
  for (const TestScene& s : scenes) {
    for (uint32_t leaf : {1u, 2u, 5u, 8u, 9u, 16u, 33u}) {
      SCOPED_TRACE(s.name + ", " + std::to_string(s.triangles()) + " triangles, leaves of " +
                   std::to_string(leaf));
      BuildConfig cfg;
      cfg.structure = Structure::kBvh;
      cfg.max_leaf_size = leaf;
      Scene scene(engine(), s.meshes, cfg);
      keep_sorted_keys(scene, true);
      const auto frame = scene.build();
      const HostBvh b = download_bvh(*frame);
      ASSERT_EQ(b.sorted_keys.size(), s.triangles());
      const std::vector<uint32_t> want =
          reference_leaf_starts(b.sorted_keys, b.sorted_subs, b.id_bits, leaf, Structure::kBvh);
      EXPECT_EQ(b.leaf_first, want);
      EXPECT_EQ(frame->stats().leaves + 1, want.size());
    }
  }
}

TEST(Bvh, ConfigurationsRefused) {
  const TestScene s = random_soup(70, 100);
  BuildConfig refit_kd;
  refit_kd.refit = true;  // structure kd
  try {
    Scene scene(engine(), s.meshes, refit_kd);
    FAIL() << "refit with the kd-tree was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument) << e.what();
    EXPECT_NE(std::string(e.what()).find("refit"), std::string::npos) << e.what();
  }
  BuildConfig growth;
  growth.structure = Structure::kBvh;
  growth.refit = true;
  growth.refit_max_area_growth = 0.5f;
  EXPECT_THROW(Scene(engine(), s.meshes, growth), Error);
  BuildConfig unknown;
  unknown.structure = Structure(7);
  EXPECT_THROW(Scene(engine(), s.meshes, unknown), Error);
}

}  // namespace
}  // namespace pathkd::test
