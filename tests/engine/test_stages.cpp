// Stage checks of the build pipeline against host recomputations: the Morton
// grid and keys, the sort, the tree's shape and planes, the radix tree over the
// sorted codes, and exhaustive leaf references (tree_check.hpp).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <set>

#include "test_util.hpp"

namespace pathkd::test {
namespace {

TreeCheckOptions options_for(const BuildConfig& config, uint32_t triangles) {
  TreeCheckOptions o;
  o.config = config;
  o.exhaustive_refs = triangles <= 12000;
  return o;
}

class SoupStages : public ::testing::TestWithParam<std::tuple<uint64_t, uint32_t>> {};

TEST_P(SoupStages, KeysSortTreeAndReferences) {
  const auto [seed, n] = GetParam();
  SoupConfig sc;
  sc.shared_vertices = seed % 2 == 0;
  const TestScene s = random_soup(seed, n, sc);
  SCOPED_TRACE(s.name);
  const BuildConfig cfg;
  Built b = build_kd(s, cfg);
  EXPECT_EQ(b.frame->stats().triangles, n);
  HostTree tree =
      expect_kd_tree_ok(*b.frame, make_oracle_scene(s.meshes), options_for(cfg, n), s.name);
  EXPECT_FALSE(tree.sorted_keys.empty());
}

INSTANTIATE_TEST_SUITE_P(Seeds, SoupStages,
                         ::testing::Combine(::testing::Values<uint64_t>(1, 2, 3, 4, 5),
                                            ::testing::Values<uint32_t>(1, 2, 64, 1000, 2000)),
                         [](const auto& param_info) {
                           return "seed" + std::to_string(std::get<0>(param_info.param)) + "_n" +
                                  std::to_string(std::get<1>(param_info.param));
                         });

TEST(Stages, LargeSoupKeysAndTree) {
  const TestScene s = random_soup(101, 100000, {1.0f, 0.0005f, 0.02f});
  SCOPED_TRACE(s.name);
  const BuildConfig cfg;
  Built b = build_kd(s, cfg);
  TreeCheckOptions o = options_for(cfg, s.triangles());
  expect_kd_tree_ok(*b.frame, make_oracle_scene(s.meshes), o, s.name);
}

class AdversarialStages : public ::testing::TestWithParam<NamedScene> {};

TEST_P(AdversarialStages, KeysSortTreeAndReferences) {
  const TestScene s = GetParam().make();
  SCOPED_TRACE(s.name);
  const BuildConfig cfg;
  Built b = build_kd(s, cfg);
  EXPECT_EQ(b.frame->stats().triangles, s.triangles());
  expect_kd_tree_ok(*b.frame, make_oracle_scene(s.meshes), options_for(cfg, s.triangles()), s.name);
}

INSTANTIATE_TEST_SUITE_P(Scenes, AdversarialStages, ::testing::ValuesIn(adversarial_scenes()),
                         named_scene_name);

TEST(Stages, FlatAxisGetsNoCodeBits) {
  // BuildConfig: "fewer [bits] are used when ... an axis is flat". A scene of zero z extent
  // cannot use z bits.
  TestScene s = random_soup(5, 500);
  for (size_t i = 2; i < s.meshes[0].positions.size(); i += 3) s.meshes[0].positions[i] = 3.0f;
  Built b = build_kd(s, BuildConfig{});
  const HostTree tree = download_tree(*b.frame);
  EXPECT_EQ(tree.grid.bits[2], 0u)
      << "bits x/y/z " << tree.grid.bits[0] << "/" << tree.grid.bits[1] << "/" << tree.grid.bits[2];
  EXPECT_GT(tree.grid.bits[0] + tree.grid.bits[1], 0u);
}

TEST(Stages, LongThinSceneGivesMoreBitsToTheLongAxis) {
  // DESIGN "The grid": bits per axis follow the scene's extents.
  SoupConfig sc;
  TestScene s = random_soup(6, 2000, sc);
  for (size_t i = 0; i < s.meshes[0].positions.size(); i += 3) s.meshes[0].positions[i] *= 1000.0f;
  Built b = build_kd(s, BuildConfig{});
  const HostTree tree = download_tree(*b.frame);
  EXPECT_GT(tree.grid.bits[0], tree.grid.bits[1]);
  EXPECT_GT(tree.grid.bits[0], tree.grid.bits[2]);
  TreeCheckOptions o = options_for(BuildConfig{}, 2000);
  const TreeReport r = check_tree(tree, b.frame->stats(), make_oracle_scene(s.meshes), o);
  EXPECT_TRUE(r.ok()) << r.text();
}

TEST(Stages, FewCodeBitsForceEqualCodes) {
  // 9 code bits: 512 cells for 2000 triangles, so many triangles share codes.
  const TestScene s = random_soup(7, 2000);
  BuildConfig cfg;
  cfg.max_code_bits = 9;
  Built b = build_kd(s, cfg);
  const HostTree tree = expect_kd_tree_ok(*b.frame, make_oracle_scene(s.meshes),
                                          options_for(cfg, 2000), s.name + " max_code_bits 9");
  EXPECT_LE(tree.grid.code_bits, 9u);
  EXPECT_LT(b.frame->stats().leaves, 2000u);
  Oracle oracle(make_oracle_scene(s.meshes));
  const std::vector<Ray> rays = mixed_rays(7, 150, s);
  expect_hits_match_both(*b.frame, oracle, rays, s.name + " max_code_bits 9");
}

// Two kd builds of one scene with its sorted keys kept, the first checked (expect_kd_tree_ok)
// and downloaded.
struct TwoBuilds {
  std::shared_ptr<const Frame> first, second;
  OracleScene oracle_scene;
  HostTree tree;
  std::unique_ptr<Scene> scene;
  TwoBuilds(const TestScene& s, const BuildConfig& cfg)
      : scene(std::make_unique<Scene>(engine(), s.meshes, cfg)) {
    keep_sorted_keys(*scene, true);
    first = scene->build();
    second = scene->build();
    oracle_scene = make_oracle_scene(s.meshes);
    tree = expect_kd_tree_ok(*first, oracle_scene, options_for(cfg, s.triangles()), s.name);
  }
};

TEST(Stages, ClusterTooDenseForTheTopBitsSortsEveryBit) {
  // A build sorts the codes' top bits (id bits + 12, rounded up to the digit width: 24 of the
  // 53 code bits here, a 256^3 grid) and orders each run of equal top bits alone, up to 64
  // keys. 200 triangles clustered inside one cell of that grid, with distinct codes at the
  // full 53 bits, make a longer run: the build must sort every bit instead, and the scene
  // keeps doing so. Both builds (the first falls back, the second sorts every bit at once)
  // must give the exact sorted order and the same frame.
  TestScene s = random_soup(31, 1000);
  const TestScene cluster = random_soup(32, 200, {1e-3f, 0.2f, 0.5f});
  s.meshes.insert(s.meshes.end(), cluster.meshes.begin(), cluster.meshes.end());
  s.name += " with a cluster of 200";
  const BuildConfig cfg;  // kd
  const TwoBuilds b(s, cfg);
  const auto& [first, second, oracle_scene, tree, scene] = b;
  expect_kd_tree_ok(*second, oracle_scene, options_for(cfg, s.triangles()), s.name + " again");
  ASSERT_EQ(tree.grid.code_bits, 53u);  // the run below is measured at these bits
  // The precondition: some run of equal top 24 code bits is longer than 64 keys.
  const uint32_t shift = tree.grid.id_bits + tree.grid.code_bits - 24;
  EXPECT_GT(longest_run(tree.sorted_keys, shift), 64u)
      << "the cluster no longer makes a long run: the test proves nothing";
  EXPECT_TRUE(frame_bytes(*first) == frame_bytes(*second)) << "the two builds differ";
  Oracle oracle(oracle_scene);
  const std::vector<Ray> rays = mixed_rays(31, 150, s);
  expect_hits_match_both(*second, oracle, rays, s.name);
}

TEST(Stages, KdTreeSplitsTrianglesSharingACode) {
  // soup_with_dense_cluster at 9 code bits: 12,000 triangles share one cell. The run is ordered
  // by sub codes on that cell and the tree splits it at their planes (tree.cl), so no leaf holds
  // the whole cluster and the cluster's leaves are small; the tree checks recompute the sub codes
  // and every plane. Without the sub codes the cluster was one leaf of 12,000 references.
  const TestScene s = soup_with_dense_cluster();
  BuildConfig cfg;  // kd
  cfg.max_code_bits = 9;
  const TwoBuilds b(s, cfg);
  const auto& [first, second, oracle_scene, tree, scene] = b;
  ASSERT_GE(longest_run(tree.sorted_keys, tree.grid.id_bits), 12000u)
      << "no long run of equal codes: the test proves nothing";
  const std::set<uint32_t> subs(tree.sorted_subs.begin(), tree.sorted_subs.end());
  EXPECT_GT(subs.size(), 6000u) << "the cluster's sub codes do not tell its triangles apart";
  uint32_t largest = 0;
  double diagonal_sum = 0.0;
  int cluster_leaves = 0;
  for (size_t k = 0; k + 1 < tree.leaf_first.size(); ++k) {
    largest = std::max(largest, tree.leaf_first[k + 1] - tree.leaf_first[k]);
    bool in_cluster = tree.leaf_first[k + 1] > tree.leaf_first[k];
    for (uint32_t slot = tree.leaf_first[k]; slot < tree.leaf_first[k + 1]; ++slot)
      in_cluster = in_cluster && tree.refs[slot] >= 1000;  // the cluster's global ids
    if (!in_cluster) continue;
    const float* box = &tree.leaf_boxes[6 * k];
    diagonal_sum +=
        std::hypot(double(box[3] - box[0]), double(box[4] - box[1]), double(box[5] - box[2]));
    ++cluster_leaves;
  }
  // Leaves hold their runs plus the triangles reaching in from beside them (at most 25 here).
  EXPECT_LE(largest, 2 * leaf_size_of(cfg));
  ASSERT_GT(cluster_leaves, 400);
  // The contents of a cluster leaf span a small part of the cluster's diagonal (0.0089 of 0.087
  // here; with planes one sub level too coarse, 0.028).
  EXPECT_LT(diagonal_sum / cluster_leaves, 0.2 * 0.05 * std::sqrt(3.0))
      << diagonal_sum / cluster_leaves;
  EXPECT_TRUE(frame_bytes(*first) == frame_bytes(*second)) << "two builds differ";
  Oracle oracle(oracle_scene);
  expect_hits_match_both(*second, oracle, rays_at_dense_cluster(s), s.name);
}

TEST(Stages, ShortRunOfEqualCodesIsSplitToo) {
  // A run of equal codes a little longer than a leaf (40 triangles, leaf 16) fits the sort's
  // runs of equal top bits (at most 64 keys), so no fallback sorts every bit: the sort itself
  // says that such a run may exist (sort_buckets), and only then does mark_long_runs give it
  // sub codes (tree.cl). 27 code bits (9 an axis, cells of about 1/512) and a cluster 5e-4
  // across: one cell. Without the sort's flag the cluster stays one leaf of 40.
  TestScene s = random_soup(41, 1000);
  const TestScene cluster = random_soup(42, 40, {5e-4f, 0.2f, 0.5f});
  s.meshes.insert(s.meshes.end(), cluster.meshes.begin(), cluster.meshes.end());
  s.name += " with a cluster of 40 in one cell";
  BuildConfig cfg;  // kd, leaf 16
  cfg.max_code_bits = 27;
  const TwoBuilds b(s, cfg);
  const auto& [first, second, oracle_scene, tree, scene] = b;
  ASSERT_EQ(tree.grid.code_bits, 27u);
  ASSERT_GE(longest_run(tree.sorted_keys, tree.grid.id_bits), 40u)
      << "the cluster does not share one code: the test proves nothing";
  // The top bits the sort orders (id bits + 12, rounded up to 8: 24 of the 27 here) leave the
  // run to sort_buckets, whose runs it may reorder alone up to 64 keys.
  ASSERT_LE(longest_run(tree.sorted_keys, tree.grid.id_bits + 3), 64u);
  const std::set<uint32_t> subs(tree.sorted_subs.begin(), tree.sorted_subs.end());
  EXPECT_GT(subs.size(), 20u) << "the cluster got no sub codes";
  uint32_t largest_cluster_leaf = 0;
  for (size_t k = 0; k + 1 < tree.leaf_first.size(); ++k) {
    uint32_t in_cluster = 0;
    for (uint32_t slot = tree.leaf_first[k]; slot < tree.leaf_first[k + 1]; ++slot)
      in_cluster += tree.refs[slot] >= 1000 ? 1u : 0u;  // the cluster's global ids
    largest_cluster_leaf = std::max(largest_cluster_leaf, in_cluster);
  }
  // Its leaves hold their runs and the cluster's triangles reaching in from beside them (23).
  EXPECT_LE(largest_cluster_leaf, 2 * leaf_size_of(cfg));
  EXPECT_TRUE(frame_bytes(*first) == frame_bytes(*second)) << "two builds differ";
  Oracle oracle(oracle_scene);
  std::vector<Ray> rays = mixed_rays(41, 100, s);
  const std::vector<Ray> at = rays_between(43, 200, -0.05, 0.05, 0.0, 5e-4);
  rays.insert(rays.end(), at.begin(), at.end());
  expect_hits_match_both(*second, oracle, rays, s.name);
}

TEST(Stages, EveryRunLongerThanALeafGetsSubCodes) {
  // mark_long_runs looks for runs longer than a leaf of L only at positions that are multiples
  // of L (tree.cl). Runs of every length from L + 1 to 4 L at scattered places (so that their
  // starts fall at every offset from a multiple, and some cross a work-item's block of keys),
  // with leaves of 1, 5 and 16: the tree checks recompute every key's sub code (0 outside the
  // long runs) and would name a run the pass missed or a short one it gave sub codes.
  for (const uint32_t leaf : {1u, 5u, 16u}) {
    const TestScene soup = random_soup(51, 1000);
    TestScene s = soup;
    std::mt19937_64 rng(52 + leaf);
    std::uniform_real_distribution<float> at(0.05f, 0.95f);
    for (uint32_t k = 0; k < 3 * leaf + 12; ++k) {
      const uint32_t length = leaf + 1 + k % (3 * leaf);
      TestScene cluster = random_soup(100 + k, length, {2e-4f, 0.2f, 0.5f});
      const float offset[3] = {at(rng), at(rng), at(rng)};
      for (MeshData& m : cluster.meshes) {
        for (size_t i = 0; i < m.positions.size(); ++i) m.positions[i] += offset[i % 3];
      }
      s.meshes.insert(s.meshes.end(), cluster.meshes.begin(), cluster.meshes.end());
    }
    s.name += " with runs of " + std::to_string(leaf + 1) + " to " + std::to_string(4 * leaf) +
              " equal codes, leaf " + std::to_string(leaf);
    BuildConfig cfg;  // kd
    cfg.max_code_bits = 27;
    cfg.max_leaf_size = leaf;
    const TwoBuilds b(s, cfg);
    const auto& [first, second, oracle_scene, tree, scene] = b;
    ASSERT_GE(longest_run(tree.sorted_keys, tree.grid.id_bits), 2 * leaf + 1)
        << s.name << ": no long runs of equal codes: the test proves nothing";
    const std::set<uint32_t> subs(tree.sorted_subs.begin(), tree.sorted_subs.end());
    EXPECT_GT(subs.size(), size_t(leaf) + 1) << s.name << ": the runs got no sub codes";
    EXPECT_TRUE(frame_bytes(*first) == frame_bytes(*second)) << s.name << ": two builds differ";
    Oracle oracle(oracle_scene);
    // Rays aimed at the soup (a ray aimed inside a triangle 1e-5 across grazes its edges).
    expect_hits_match_both(*second, oracle, mixed_rays(53, 200, soup), s.name);
  }
}

TEST(Stages, KdLeavesAreTheLargestSubtreesOfAtMostALeafOfTriangles) {
  // The build merges the runs into the leaves before linking any node (tree.cl, kd_leaf_starts:
  // a split's node reaches out to the nearest higher split either side, searched 8 bits at a
  // time; leaves above kLeafSearch climb from every run instead). A split the search misses
  // merges leaves past max_leaf_size and the hits would still be exact (an extra one is undone
  // by the climb's collapse), so the leaves' own triangles are compared with the tree's
  // definition: on distinct codes, on coarse codes (runs of several triangles), a long run
  // ordered by sub codes, exact duplicates (one oversized run) and sizes around the search's
  // reach.
  struct Case {
    TestScene scene;
    uint32_t code_bits;
  };
  std::vector<Case> cases = {{random_soup(82, 20000), 63},
                             {random_soup(83, 20000), 12},
                             {one_finest_cell(84, 3000), 63},
                             {copies_of_one_triangle(3000), 63}};
  for (uint32_t t : {1u, 2u, 9u, 17u, 18u, 33u, 40u}) cases.push_back({random_soup(85 + t, t), 63});
  for (const Case& c : cases) {
    for (uint32_t leaf : {1u, 2u, 5u, 8u, 16u, 17u, 32u, 33u}) {
      SCOPED_TRACE(c.scene.name + ", " + std::to_string(c.code_bits) + " code bits, leaves of " +
                   std::to_string(leaf));
      BuildConfig cfg;  // kd
      cfg.max_code_bits = c.code_bits;
      cfg.max_leaf_size = leaf;
      Scene scene(engine(), c.scene.meshes, cfg);
      keep_sorted_keys(scene, true);
      const auto frame = scene.build();
      const HostTree tree = download_tree(*frame);
      ASSERT_EQ(tree.sorted_keys.size(), c.scene.triangles());
      EXPECT_EQ(tree.leaf_home, reference_leaf_starts(tree.sorted_keys, tree.sorted_subs,
                                                      tree.grid.id_bits, leaf, Structure::kKd));
    }
  }
}

TEST(Stages, KdNodesClipToTheirContents) {
  // Around an object in a far larger scene the kd regions reach far past what they hold; nodes
  // whose contents fill under half their region on every axis clip a ray's interval to their
  // content box (references.cl, node_content_boxes). The tree checks verify every content box and
  // flag; hits must equal the oracle's with one ray per work-item and with packets of 8 and 16.
  const TestScene s = soup_with_far_corners();
  const OracleScene oracle_scene = make_oracle_scene(s.meshes);
  Oracle oracle(oracle_scene);
  std::vector<Ray> rays = mixed_rays(91, 150, s);
  // Rays from far out at the object: they cross the empty regions first.
  const std::vector<Ray> at = rays_between(92, 600, -3.5, 3.5, 0.0, 1.0);
  rays.insert(rays.end(), at.begin(), at.end());
  for (uint32_t lanes : {1u, 8u, 16u}) {
    BuildConfig cfg;  // kd
    cfg.rays_per_work_item = lanes;
    const std::string what = s.name + ", " + std::to_string(lanes) + " rays per work-item";
    Built b = build_kd(s, cfg);
    const TreeReport r = check_frame(*b.frame, oracle_scene, options_for(cfg, s.triangles()));
    EXPECT_TRUE(r.ok()) << what << ": " << r.text();
    EXPECT_GT(r.clipping_nodes, 0u) << what << ": no node clips";
    expect_hits_match_both(*b.frame, oracle, rays, what);
  }
}

TEST(Stages, ReferenceBoundIsHonoured) {
  // With at most 1 leaf per triangle, every straddling triangle keeps its home leaf only and goes
  // on a node list. 18 is above the leaves the count pass keeps during a walk (16): there a walk
  // counts as it goes and one that stops past the bound walks again to take its counts back.
  const TestScene s = random_soup(8, 1500, {1.0f, 0.05f, 0.6f});
  for (uint32_t bound : {1u, 18u}) {
    BuildConfig cfg;
    cfg.max_leaves_per_triangle = bound;
    const std::string what = s.name + " max_leaves_per_triangle " + std::to_string(bound);
    Built b = build_kd(s, cfg);
    expect_kd_tree_ok(*b.frame, make_oracle_scene(s.meshes), options_for(cfg, 1500), what);
    EXPECT_GT(b.frame->stats().oversized, 0u) << what;
    Oracle oracle(make_oracle_scene(s.meshes));
    const std::vector<Ray> rays = mixed_rays(8, 150, s);
    expect_hits_match_both(*b.frame, oracle, rays, what);
  }
}

TEST(Stages, LongSliversGoToNodeListsByTheirTouchCount) {
  // Long slivers across the scene touch more leaves than the bound along their longest edge
  // alone, which the count pass walks instead of descending (edge_leaves); those from inside
  // the cluster have small home leaves too but cross few of the large leaves beyond it, and must
  // keep their leaf references. Every triangle on a node list touches more leaves than the
  // bound, every leaf a triangle touches references it or has it on its path's lists, and the
  // hits are the oracle's, for two bounds (the walk's cap is the bound plus one).
  const TestScene s = long_slivers_over_cluster(5);
  const OracleScene oracle_scene = make_oracle_scene(s.meshes);
  Oracle oracle(oracle_scene);
  const std::vector<Ray> rays = mixed_rays(9, 150, s);
  for (uint32_t bound : {4u, 16u}) {
    BuildConfig cfg;
    cfg.max_leaves_per_triangle = bound;
    const std::string what = s.name + " max_leaves_per_triangle " + std::to_string(bound);
    Built b = build_kd(s, cfg);
    TreeCheckOptions o = options_for(cfg, s.triangles());
    o.check_oversized_rule = true;
    expect_kd_tree_ok(*b.frame, oracle_scene, o, what);
    EXPECT_GT(b.frame->stats().oversized, 0u) << what;
    expect_hits_match_both(*b.frame, oracle, rays, what);
  }
}

TEST(Stages, LeafSizeDefaultsPerStructure) {
  // max_leaf_size 0 is the structure's default: 16 for the kd-tree, 8 for the BVH; a build
  // with the default is the build with that size given explicitly.
  BuildConfig kd;
  EXPECT_EQ(kd.max_leaf_size, 0u);
  EXPECT_EQ(leaf_size_of(kd), 16u);
  BuildConfig bvh;
  bvh.structure = Structure::kBvh;
  EXPECT_EQ(leaf_size_of(bvh), 8u);
  BuildConfig given;
  given.max_leaf_size = 5;
  EXPECT_EQ(leaf_size_of(given), 5u);
  given.structure = Structure::kBvh;
  EXPECT_EQ(leaf_size_of(given), 5u);

  const TestScene s = random_soup(9, 3000, {1.0f, 0.005f, 0.2f});
  BuildConfig sixteen;
  sixteen.max_leaf_size = 16;
  Built a = build_kd(s, kd), b = build_kd(s, sixteen);
  BuildConfig eight;
  eight.max_leaf_size = 8;
  Built c = build_kd(s, eight);
  EXPECT_EQ(a.frame->stats().leaves, b.frame->stats().leaves);
  EXPECT_EQ(a.frame->stats().references, b.frame->stats().references);
  EXPECT_LT(a.frame->stats().leaves, c.frame->stats().leaves);
  expect_kd_tree_ok(*a.frame, make_oracle_scene(s.meshes), options_for(kd, 3000),
                    s.name + " default leaf size");
}

struct ConfigCase {
  const char* name;
  BuildConfig config;
};

class ConfigVariants : public ::testing::TestWithParam<ConfigCase> {};

TEST_P(ConfigVariants, TreeAndHitsStayCorrect) {
  // Every knob at its extremes: either the Scene refuses the config with kInvalidArgument, or
  // the tree passes every check and the hits match the oracle.
  const TestScene s = random_soup(12, 1500, {1.0f, 0.005f, 0.2f});
  BuildConfig cfg = GetParam().config;
  SCOPED_TRACE(std::string(GetParam().name) + " on " + s.name);
  std::unique_ptr<Scene> scene;
  try {
    scene = std::make_unique<Scene>(engine(), s.meshes, cfg);
    keep_sorted_keys(*scene, true);
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument) << e.what();
    std::printf("[ info ] %s refused: %s\n", GetParam().name, e.what());
    return;
  }
  std::shared_ptr<const Frame> frame = scene->build();
  expect_kd_tree_ok(*frame, make_oracle_scene(s.meshes), options_for(cfg, 1500), GetParam().name);
  Oracle oracle(make_oracle_scene(s.meshes));
  expect_hits_match_both(*frame, oracle, mixed_rays(12, 150, s), GetParam().name);
}

BuildConfig with(uint32_t BuildConfig::*field, uint32_t value) {
  BuildConfig c;
  c.*field = value;
  return c;
}

INSTANTIATE_TEST_SUITE_P(
    Extremes, ConfigVariants,
    ::testing::Values(ConfigCase{"max_leaf_size_1", with(&BuildConfig::max_leaf_size, 1)},
                      ConfigCase{"max_leaf_size_8", with(&BuildConfig::max_leaf_size, 8)},
                      ConfigCase{"max_leaf_size_64", with(&BuildConfig::max_leaf_size, 64)},
                      ConfigCase{"max_leaf_size_5000", with(&BuildConfig::max_leaf_size, 5000)},
                      ConfigCase{"max_leaves_per_triangle_0",
                                 with(&BuildConfig::max_leaves_per_triangle, 0)},
                      ConfigCase{"max_leaves_per_triangle_100000",
                                 with(&BuildConfig::max_leaves_per_triangle, 100000)},
                      ConfigCase{"max_code_bits_0", with(&BuildConfig::max_code_bits, 0)},
                      ConfigCase{"max_code_bits_1", with(&BuildConfig::max_code_bits, 1)},
                      ConfigCase{"max_code_bits_4", with(&BuildConfig::max_code_bits, 4)},
                      ConfigCase{"max_code_bits_64", with(&BuildConfig::max_code_bits, 64)},
                      ConfigCase{"radix_bits_4", with(&BuildConfig::radix_bits, 4)},
                      ConfigCase{"radix_bits_11", with(&BuildConfig::radix_bits, 11)},
                      ConfigCase{"radix_bits_0", with(&BuildConfig::radix_bits, 0)}),
    [](const auto& param_info) { return std::string(param_info.param.name); });

TEST(Stages, SortIndependentOfRadixDigitWidth) {
  const TestScene s = random_soup(9, 5000);
  BuildConfig c8, c11;
  c8.radix_bits = 8;
  c11.radix_bits = 11;
  Built b8 = build_kd(s, c8), b11 = build(s, c11);
  const HostTree t8 = download_tree(*b8.frame), t11 = download_tree(*b11.frame);
  ASSERT_EQ(t8.sorted_keys.size(), 5000u);
  EXPECT_TRUE(t8.sorted_keys == t11.sorted_keys) << "radix_bits 8 and 11 sort differently";
  EXPECT_TRUE(std::is_sorted(t11.sorted_keys.begin(), t11.sorted_keys.end()));
}

TEST(Stages, StatsAreConsistent) {
  const TestScene s = random_soup(10, 3000);
  Built b = build_kd(s, BuildConfig{});
  const TreeStats& st = b.frame->stats();
  const HostTree tree = download_tree(*b.frame);
  EXPECT_EQ(st.triangles, 3000u);
  uint32_t nodes = 0, leaves = 0;
  count_reachable(tree, &nodes, &leaves);
  EXPECT_EQ(st.nodes, nodes);
  EXPECT_EQ(st.leaves, leaves);
  EXPECT_EQ(st.references, tree.refs.size());
  EXPECT_EQ(st.oversized, tree.node_lists.size());
  EXPECT_DOUBLE_EQ(st.refs_per_triangle(), double(st.references + st.oversized) / 3000.0);
  EXPECT_GE(st.refs_per_triangle(), 1.0);
  EXPECT_GT(st.tree_bytes, 0u);
  EXPECT_GE(st.peak_build_bytes, st.tree_bytes);
  EXPECT_GT(st.build_ms, 0.0);
  EXPECT_EQ(b.scene->triangle_count(), 3000u);
}

}  // namespace
}  // namespace pathkd::test
