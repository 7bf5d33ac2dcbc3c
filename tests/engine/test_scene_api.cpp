// Scene and Frame behaviour: rebuild determinism, several meshes with device
// transforms (hits name mesh and triangle), per-frame updates, immutable frames,
// concurrent tracing.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <thread>

#include "test_util.hpp"

namespace pathkd::test {
namespace {

bool same_hits(const std::vector<Hit>& a, const std::vector<Hit>& b, std::string* first) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    const bool same =
        a[i].prim == b[i].prim && a[i].mesh == b[i].mesh && std::memcmp(&a[i].t, &b[i].t, 4) == 0 &&
        std::memcmp(&a[i].u, &b[i].u, 4) == 0 && std::memcmp(&a[i].v, &b[i].v, 4) == 0;
    if (!same) {
      *first = "ray " + std::to_string(i) + ": " + describe_hit(a[i]) + " vs " + describe_hit(b[i]);
      return false;
    }
  }
  return true;
}

/// The tree as met by an in-order walk from the root: planes and sorted leaf references.
std::string canonical_tree(const HostTree& t) {
  std::string out;
  std::vector<std::pair<uint32_t, int>> stack{{t.root, 0}};
  while (!stack.empty()) {
    auto [ref, state] = stack.back();
    stack.pop_back();
    if (child_is_leaf(ref)) {
      const uint32_t k = child_index(ref);
      std::vector<uint32_t> ids(t.refs.begin() + t.leaf_first[k],
                                t.refs.begin() + t.leaf_first[k + 1]);
      std::sort(ids.begin(), ids.end());
      out += "L";
      for (uint32_t id : ids) {
        out += ' ';
        out += std::to_string(id);
      }
      out += ";";
      continue;
    }
    const HostTree::Node& n = t.nodes[child_index(ref)];
    if (state == 0) {
      stack.push_back({ref, 1});
      stack.push_back({n.left, 0});
    } else {
      char buf[64];
      std::snprintf(buf, sizeof buf, "N%u:%a;", n.axis, double(n.plane));
      out += buf;
      stack.push_back({n.right, 0});
    }
  }
  return out;
}

TEST(SceneApi, Counts) {
  std::vector<MeshData> m = {random_soup(1, 10).meshes[0], MeshData{}, random_soup(2, 7).meshes[0]};
  Scene s(engine(), m);
  EXPECT_EQ(s.mesh_count(), 3u);
  EXPECT_EQ(s.triangle_count(), 17u);
  EXPECT_EQ(s.vertex_count(0), 30u);
  EXPECT_EQ(s.vertex_count(1), 0u);
  EXPECT_EQ(s.vertex_count(2), 21u);
}

TEST(SceneApi, RebuildDeterminism) {
  const TestScene s = random_soup(77, 20000, {1.0f, 0.001f, 0.05f});
  BuildConfig cfg;
  cfg.structure = test_structure();
  Scene a(engine(), s.meshes, cfg), b(engine(), s.meshes, cfg);
  keep_sorted_keys(a, true);
  keep_sorted_keys(b, true);
  auto f1 = a.build(), f2 = a.build(), f3 = b.build();
  const std::vector<Ray> rays = mixed_rays(77, 500, s);
  for (TraceMode mode : {TraceMode::kClosest, TraceMode::kAny}) {
    const std::vector<Hit> h1 = f1->trace(rays, mode), h2 = f2->trace(rays, mode),
                           h3 = f3->trace(rays, mode);
    std::string first;
    EXPECT_TRUE(same_hits(h1, h2, &first)) << "two builds of one scene differ: " << first;
    EXPECT_TRUE(same_hits(h1, h3, &first)) << "builds of two equal scenes differ: " << first;
    EXPECT_TRUE(same_hits(h1, f1->trace(rays, mode), &first)) << "tracing twice differs: " << first;
  }
  EXPECT_EQ(f1->stats().references, f2->stats().references);
  EXPECT_TRUE(frame_bytes(*f1) == frame_bytes(*f3)) << "builds of two equal scenes differ";
  if (cfg.structure != Structure::kKd) return;
  // The trees are the same: same keys, and the same nodes and leaf references in the order a
  // walk from the root meets them.
  const HostTree t1 = download_tree(*f1), t2 = download_tree(*f2);
  EXPECT_TRUE(t1.sorted_keys == t2.sorted_keys);
  std::string d1 = canonical_tree(t1), d2 = canonical_tree(t2);
  EXPECT_TRUE(d1 == d2) << "two builds give different trees";
}

TEST(SceneApi, FiftyRebuildsAreByteIdentical) {
  // A build is a pure function of its input: on the default PoCL device (one thread per core,
  // work-groups in a different order every run) fifty builds of one scene give the same nodes,
  // leaf tables, references in the same order, always-tested list and leaf boxes, and the same
  // hits in both modes. The scene has straddling triangles (foreign references), big ones (the
  // always-tested list) and flat extents (equal codes on one axis).
  TestScene s = random_soup(77, 20000, {1.0f, 0.001f, 0.05f});
  const TestScene big = random_soup(78, 40, {1.0f, 1.0f, 1.0f});
  MeshData& m = s.meshes[0];
  const uint32_t base = uint32_t(m.positions.size() / 3);
  m.positions.insert(m.positions.end(), big.meshes[0].positions.begin(),
                     big.meshes[0].positions.end());
  for (uint32_t i : big.meshes[0].indices) m.indices.push_back(base + i);
  BuildConfig cfg;
  cfg.structure = test_structure();
  cfg.max_leaves_per_triangle = 6;  // so that the big triangles overflow onto the list
  Scene scene(engine(), s.meshes, cfg);
  keep_sorted_keys(scene, true);
  const std::vector<Ray> rays = mixed_rays(79, 400, s);
  std::shared_ptr<const Frame> first = scene.build();
  if (cfg.structure == Structure::kKd) {
    ASSERT_GT(first->stats().oversized, 0u) << "the scene should exercise the always-tested list";
    ASSERT_GT(first->stats().references, first->stats().triangles) << "and foreign references";
  }
  const std::string bytes = frame_bytes(*first);
  const std::vector<Hit> closest = first->trace(rays, TraceMode::kClosest);
  const std::vector<Hit> any = first->trace(rays, TraceMode::kAny);
  for (int build = 1; build < 50; ++build) {
    std::shared_ptr<const Frame> f = scene.build();
    ASSERT_TRUE(frame_bytes(*f) == bytes) << "build " << build << " differs";
    std::string where;
    ASSERT_TRUE(same_hits(closest, f->trace(rays, TraceMode::kClosest), &where))
        << "build " << build << ", closest hit: " << where;
    ASSERT_TRUE(same_hits(any, f->trace(rays, TraceMode::kAny), &where))
        << "build " << build << ", any hit: " << where;
  }
}

TEST(SceneApi, MultipleMeshesWithTransforms) {
  // Four meshes: identity, translated, rotated + scaled, and an empty one in between; the
  // oracle applies the transforms in double and maps global ids back to (mesh, prim).
  std::vector<MeshData> m;
  m.push_back(random_soup(11, 800).meshes[0]);
  m.push_back(random_soup(12, 600).meshes[0]);
  m[1].transform = rotation_z(0.0, 1.0, {1.5, 0.0, 0.0});
  m.push_back(MeshData{});
  m.push_back(random_soup(13, 700).meshes[0]);
  m[3].transform = rotation_z(0.6, 2.0, {0.5, 1.0, -0.5});
  const TestScene s{"four meshes with transforms", m};
  BuildConfig cfg;
  Built b = build(s, cfg);
  const OracleScene os = make_oracle_scene(s.meshes);
  TreeCheckOptions o;
  o.config = cfg;
  expect_tree_ok(*b.frame, os, o, s.name);
  Oracle oracle(os);
  const std::vector<Ray> rays = mixed_rays(14, 300, s);
  expect_hits_match_both(*b.frame, oracle, rays, s.name);
  // Every mesh with triangles is hit somewhere, and names its own triangles.
  const std::vector<Hit> hits = b.frame->trace(rays, TraceMode::kClosest);
  uint32_t per_mesh[4] = {0, 0, 0, 0};
  for (const Hit& h : hits) {
    if (h.prim != kInvalidId && h.mesh < 4) ++per_mesh[h.mesh];
  }
  EXPECT_GT(per_mesh[0], 0u);
  EXPECT_GT(per_mesh[1], 0u);
  EXPECT_EQ(per_mesh[2], 0u);
  EXPECT_GT(per_mesh[3], 0u);
}

TEST(SceneApi, UpdatesRebuildAndOldFramesStay) {
  std::vector<MeshData> m = {random_soup(21, 1000).meshes[0], random_soup(22, 1000).meshes[0]};
  Scene scene(engine(), m, test_config());
  auto frame0 = scene.build();
  const TestScene s0{"frame 0", m};
  const Oracle oracle0(make_oracle_scene(m));
  const std::vector<Ray> rays = mixed_rays(23, 200, s0);
  // Animate: move mesh 1's vertices and transform mesh 0, several frames.
  Rng rng(24);
  std::vector<MeshData> cur = m;
  for (int frame = 1; frame <= 4; ++frame) {
    SCOPED_TRACE("frame " + std::to_string(frame));
    for (float& p : cur[1].positions)
      p += float(std::uniform_real_distribution<double>(-0.02, 0.02)(rng));
    scene.set_positions(1, cur[1].positions);
    cur[0].transform = rotation_z(0.1 * frame, 1.0, {0.05 * frame, 0, 0});
    scene.set_transform(0, cur[0].transform);
    auto f = scene.build();
    const TestScene sf{"frame " + std::to_string(frame), cur};
    const Oracle oracle(make_oracle_scene(cur));
    expect_hits_match_both(*f, oracle, rays, sf.name);
  }
  // Frame 0 still traces frame 0's geometry.
  expect_hits_match_both(*frame0, oracle0, rays, "frame 0 after four rebuilds");
}

namespace {
std::vector<uintptr_t> all_buffers(const Frame& f) {
  FrameBuffers b = frame_buffers(f);
  b.topology.insert(b.topology.end(), b.contents.begin(), b.contents.end());
  return b.topology;
}
size_t shared_count(const std::vector<uintptr_t>& a, const std::vector<uintptr_t>& b) {
  size_t n = 0;
  for (uintptr_t x : a) n += size_t(std::count(b.begin(), b.end(), x));
  return n;
}
}  // namespace

TEST(SceneApi, BuildsRecycleOnlyReleasedFramesBuffers) {
  // Builds take their buffers from the scene's pool: a frame someone still holds keeps its
  // own, a released frame's are written by the next build (engine/src/buffer_pool.hpp).
  std::vector<MeshData> m = {random_soup(61, 3000).meshes[0]};
  Scene scene(engine(), m, test_config());
  const std::shared_ptr<const Frame> kept = scene.build();
  const std::vector<uintptr_t> kept_buffers = all_buffers(*kept);
  ASSERT_GE(kept_buffers.size(), 4u);
  const std::vector<Ray> rays = mixed_rays(62, 300, {"soup", m});
  const std::vector<Hit> kept_hits = kept->trace(rays, TraceMode::kClosest);
  std::vector<uintptr_t> released;
  std::vector<MeshData> cur = m;
  Rng rng(63);
  uint64_t frame_bytes = 0;
  for (int k = 1; k <= 4; ++k) {
    SCOPED_TRACE("build " + std::to_string(k));
    for (float& p : cur[0].positions)
      p += float(std::uniform_real_distribution<double>(-0.01, 0.01)(rng));
    scene.set_positions(0, cur[0].positions);
    std::shared_ptr<const Frame> f = scene.build();
    const std::vector<uintptr_t> mine = all_buffers(*f);
    EXPECT_EQ(shared_count(mine, kept_buffers), 0u) << "a build wrote a held frame's buffer";
    if (k > 1) {
      EXPECT_GT(shared_count(mine, released), 0u) << "nothing of the released frame reused";
    }
    expect_hits_match_both(*f, Oracle(make_oracle_scene(cur)), rays,
                           "soup build " + std::to_string(k));
    frame_bytes = std::max(frame_bytes, f->stats().peak_build_bytes);
    released = mine;
  }
  // The held frame still answers for its own geometry, and the pool keeps at most about one
  // frame's buffers once the frames are gone.
  std::string first;
  EXPECT_TRUE(same_hits(kept_hits, kept->trace(rays, TraceMode::kClosest), &first)) << first;
  EXPECT_GT(pooled_free_bytes(scene), 0u);
  for (int k = 0; k < 2; ++k) scene.build();
  EXPECT_LE(pooled_free_bytes(scene), frame_bytes);
}

TEST(SceneApi, DegenerateFramesBuildAndRecover) {
  // Animation can collapse a mesh: every vertex at one point, then flat, then back to normal.
  // Each frame must build, and trace what it holds.
  std::vector<MeshData> m = {random_soup(51, 1500).meshes[0]};
  Scene scene(engine(), m, test_config());
  keep_sorted_keys(scene, true);
  const std::vector<Ray> rays = mixed_rays(52, 200, {"soup", m});
  std::vector<MeshData> cur = m;
  for (int frame = 0; frame < 4; ++frame) {
    SCOPED_TRACE("frame " + std::to_string(frame));
    std::vector<float>& p = cur[0].positions;
    p = m[0].positions;
    for (size_t i = 0; i < p.size(); ++i) {
      if (frame == 0) p[i] = 0.25f;                // one point
      if (frame == 1 && i % 3 == 1) p[i] = 0.5f;   // flat in y
      if (frame == 2) p[i] = p[i] * 1e-3f + 7.0f;  // tiny and offset
    }
    scene.set_positions(0, p);
    std::shared_ptr<const Frame> f;
    ASSERT_NO_THROW(f = scene.build());
    const Oracle oracle(make_oracle_scene(cur));
    expect_hits_match_both(*f, oracle, rays, "frame " + std::to_string(frame), 1.0);
    TreeCheckOptions o;
    const TreeReport r = check_frame(*f, make_oracle_scene(cur), o);
    EXPECT_TRUE(r.ok()) << r.text();
  }
}

class ExtremeScales : public ::testing::TestWithParam<double> {};

TEST_P(ExtremeScales, WorkOrAreRefused) {
  // Finite coordinates far from 1: a float Woop test forms products of three coordinates
  // (T = U * Az), which overflow above about 1e12 and lose precision below about 1e-11. The
  // engine refuses coordinates beyond kMaxCoordinate with kInvalidArgument (validate.cpp;
  // engine/README.md, "Limits and validation"); every other scene must give the oracle's hits.
  const double scale = GetParam();
  TestScene s = random_soup(53, 500);
  float largest = 0;
  for (float& x : s.meshes[0].positions) {
    x = float(std::clamp((double(x) - 0.5) * scale, -3.4e38, 3.4e38));
    largest = std::max(largest, std::fabs(x));
  }
  std::unique_ptr<Scene> scene;
  try {
    scene = std::make_unique<Scene>(engine(), s.meshes, test_config());
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument) << e.what();
    EXPECT_GT(largest, kMaxCoordinate) << "refused within the supported range: " << e.what();
    return;
  }
  EXPECT_LE(largest, kMaxCoordinate) << "coordinates beyond the supported range were accepted";
  auto frame = scene->build();
  const Oracle oracle(make_oracle_scene(s.meshes));
  const std::vector<Ray> rays = mixed_rays(54, 100, s);
  char what[64];
  std::snprintf(what, sizeof what, "soup of extent %g", scale);
  expect_hits_match_both(*frame, oracle, rays, what, 1.0);
}

INSTANTIATE_TEST_SUITE_P(Scales, ExtremeScales, ::testing::Values(1e-12, 1e13, 1e20, 6e38),
                         [](const auto& param_info) {
                           char buf[32];
                           std::snprintf(buf, sizeof buf, "%g", param_info.param);
                           std::string n = buf;
                           for (char& ch : n)
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           return n;
                         });

TEST(SceneApi, ConcurrentTraceMatchesSerial) {
  const TestScene s = random_soup(31, 5000);
  Built b = build(s);
  const std::vector<Ray> rays = mixed_rays(32, 1000, s);
  const std::vector<Hit> serial = b.frame->trace(rays, TraceMode::kClosest);
  std::vector<Hit> h1, h2;
  std::thread t1([&] { h1 = b.frame->trace(rays, TraceMode::kClosest); });
  std::thread t2([&] { h2 = b.frame->trace(rays, TraceMode::kClosest); });
  t1.join();
  t2.join();
  std::string first;
  EXPECT_TRUE(same_hits(serial, h1, &first)) << first;
  EXPECT_TRUE(same_hits(serial, h2, &first)) << first;
}

TEST(SceneApi, TraceWhileRebuilding) {
  // A frame is immutable: tracing it while the scene rebuilds (in another thread) is unaffected.
  std::vector<MeshData> m = {random_soup(41, 3000).meshes[0]};
  Scene scene(engine(), m, test_config());
  auto frame = scene.build();
  const std::vector<Ray> rays = mixed_rays(42, 500, {"soup", m});
  const std::vector<Hit> before = frame->trace(rays, TraceMode::kClosest);
  std::thread builder([&] {
    std::vector<float> p = m[0].positions;
    for (int k = 0; k < 5; ++k) {
      for (float& x : p) x += 0.01f;
      scene.set_positions(0, p);
      scene.build();
    }
  });
  std::vector<Hit> during;
  for (int k = 0; k < 5; ++k) during = frame->trace(rays, TraceMode::kClosest);
  builder.join();
  std::string first;
  EXPECT_TRUE(same_hits(before, during, &first)) << first;
}

TEST(SceneApi, OccludedBytesAgreeWithAnyHit) {
  // Frame::occluded writes one byte per ray; it must say "hit" exactly where any-hit finds a
  // triangle, and the oracle decides those (expect_hits_match_both covers any-hit itself).
  const TestScene s = random_soup(31, 3000);
  Built b = build(s);
  const std::vector<Ray> rays = mixed_rays(32, 800, s);
  const std::vector<Hit> any = b.frame->trace(rays, TraceMode::kAny);
  std::vector<uint8_t> occluded(rays.size(), 7);
  b.frame->occluded(rays, occluded);
  size_t hits = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    ASSERT_EQ(occluded[i], any[i].prim != kInvalidId ? 1 : 0) << "ray " << i;
    hits += occluded[i];
  }
  EXPECT_GT(hits, rays.size() / 10) << "too few hits for the test to mean much";
  EXPECT_LT(hits, rays.size()) << "every ray hit: the test cannot see a miss";
  std::vector<uint8_t> wrong_size(rays.size() - 1);
  EXPECT_THROW(b.frame->occluded(rays, wrong_size), Error);
}

}  // namespace
}  // namespace pathkd::test
