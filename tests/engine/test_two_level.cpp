// Two-level scenes: deforming, rigid and static meshes and instances in one
// scene, judged by the oracle on the same scene flattened into world space
// (every instance a copy of its geometry under its own transform); what a frame
// rebuilds; refused updates leaving the scene as it was; a thousand instances.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "test_util.hpp"

namespace pathkd::test {
namespace {

/// The scene as one flat list of deforming meshes in world space: what hits must equal.
TestScene flatten(const std::string& name, const std::vector<MeshData>& meshes) {
  TestScene flat{name + " flattened", {}};
  for (const MeshData& m : meshes) {
    MeshData copy = m;
    if (m.instance_of != kNotInstance) {
      const MeshData* geometry = &meshes[m.instance_of];
      while (geometry->instance_of != kNotInstance) geometry = &meshes[geometry->instance_of];
      copy.positions = geometry->positions;
      copy.indices = geometry->indices;
    }
    copy.motion = Motion::kDeforming;
    copy.instance_of = kNotInstance;
    flat.meshes.push_back(std::move(copy));
  }
  return flat;
}

/// A rotation about a random axis, a scale per axis (mirrored when `mirror`), then a shift.
Transform random_transform(Rng& rng, float shift, bool mirror) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), s(0.5, 2.0);
  double q[4] = {u(rng), u(rng), u(rng), u(rng)};
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  for (double& x : q) x /= n;
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  const double r[3][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
                          {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
                          {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}};
  const double scale[3] = {s(rng) * (mirror ? -1.0 : 1.0), s(rng), s(rng)};
  Transform t{};
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) t[4 * row + col] = float(r[row][col] * scale[col]);
    t[4 * row + 3] = float(u(rng) * shift);
  }
  return t;
}

MeshData soup_mesh(uint64_t seed, uint32_t triangles, float extent) {
  SoupConfig config;
  config.extent = extent;
  config.shared_vertices = true;
  return random_soup(seed, triangles, config).meshes.at(0);
}

MeshData instance_of(int32_t mesh, const Transform& t, Motion motion = Motion::kRigid) {
  MeshData m;
  m.instance_of = mesh;
  m.transform = t;
  m.motion = motion;
  return m;
}

/// Every kind at once: a deforming soup, a static one (transformed), a rigid mesh with a
/// mirrored and a scaled instance, a deforming mesh with a static instance, an empty static
/// mesh.
std::vector<MeshData> mixed_scene(uint64_t seed) {
  Rng rng(seed);
  std::vector<MeshData> meshes;
  meshes.push_back(soup_mesh(seed, 400, 2.0f));  // 0: deforming
  meshes.push_back(soup_mesh(seed + 1, 300, 2.0f));
  meshes[1].motion = Motion::kStatic;  // 1: static, transformed
  meshes[1].transform = random_transform(rng, 0.5f, false);
  meshes.push_back(soup_mesh(seed + 2, 200, 0.8f));
  meshes[2].motion = Motion::kRigid;  // 2: rigid
  meshes[2].transform = random_transform(rng, 1.0f, false);
  meshes.push_back(instance_of(2, random_transform(rng, 1.5f, true)));   // 3: mirrored
  meshes.push_back(instance_of(2, random_transform(rng, 1.5f, false)));  // 4
  meshes.push_back(soup_mesh(seed + 3, 150, 0.6f));                      // 5: deforming, instanced
  meshes.push_back(instance_of(5, random_transform(rng, 1.5f, false), Motion::kStatic));  // 6
  meshes.push_back(instance_of(3, random_transform(rng, 1.5f, false)));  // 7: of an instance
  MeshData empty;
  empty.motion = Motion::kStatic;
  meshes.push_back(empty);  // 8
  return meshes;
}

std::unique_ptr<Scene> make_scene(const std::vector<MeshData>& meshes) {
  return std::make_unique<Scene>(engine(), meshes, test_config());
}

/// Traces the scene's frame against the oracle of its flattened form.
void expect_matches_flattened(const Frame& frame, const std::vector<MeshData>& meshes,
                              uint64_t seed, const std::string& what, double max_excused = 0.05) {
  const TestScene flat = flatten(what, meshes);
  Oracle oracle(make_oracle_scene(flat.meshes));
  const std::vector<Ray> rays = mixed_rays(seed, 250, flat);
  expect_hits_match_both(frame, oracle, rays, what, max_excused);
  const std::vector<Hit> hits = frame.trace(rays, TraceMode::kClosest);
  expect_hits_match_both(frame, oracle, shorten_to_half(rays, hits), what + " half windows",
                         max_excused);
  // Occlusion agrees with any hit.
  std::vector<uint8_t> occluded(rays.size());
  frame.occluded(rays, occluded);
  const std::vector<Hit> any = frame.trace(rays, TraceMode::kAny);
  for (size_t i = 0; i < rays.size(); ++i) {
    ASSERT_EQ(occluded[i], any[i].prim != kInvalidId ? 1 : 0) << what << " ray " << i;
  }
}

void jitter(std::vector<float>& positions, Rng& rng, float amount) {
  std::uniform_real_distribution<float> u(-amount, amount);
  for (float& p : positions) p += u(rng);
}

bool same_hits(const std::vector<Hit>& a, const std::vector<Hit>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Hit)) == 0;
}

TEST(TwoLevel, MixedMotionsMatchTheFlattenedScene) {
  for (uint64_t seed : {11u, 12u, 13u}) {
    std::vector<MeshData> meshes = mixed_scene(seed);
    auto scene = make_scene(meshes);
    EXPECT_EQ(scene->mesh_count(), meshes.size());
    EXPECT_EQ(scene->instance_count(), 4u);
    EXPECT_EQ(scene->triangle_count(), 400u + 300u + 200u + 150u);  // stored, not instanced
    EXPECT_EQ(scene->vertex_count(3), 0u);
    EXPECT_EQ(scene->motion(2), Motion::kRigid);
    EXPECT_EQ(scene->instance_of(7), 3);
    auto frame = scene->build();
    const std::string what = "mixed seed " + std::to_string(seed);
    EXPECT_EQ(frame->stats().rebuilt_triangles, 1050u) << "the first frame builds every part";
    EXPECT_EQ(frame->stats().instances, 6u) << "meshes 2 to 7, placed through the top level";
    expect_matches_flattened(*frame, meshes, seed, what);

    // A frame that deforms both deforming meshes and moves the rigid one and two instances.
    Rng rng(seed * 7);
    jitter(meshes[0].positions, rng, 0.05f);
    jitter(meshes[5].positions, rng, 0.05f);
    meshes[2].transform = random_transform(rng, 1.0f, false);
    meshes[3].transform = random_transform(rng, 1.5f, true);
    meshes[7].transform = random_transform(rng, 1.5f, false);
    scene->set_positions(0, meshes[0].positions);
    scene->set_positions(5, meshes[5].positions);
    for (uint32_t m : {2u, 3u, 7u}) scene->set_transform(m, meshes[m].transform);
    frame = scene->build();
    EXPECT_EQ(frame->stats().rebuilt_triangles, 400u + 150u) << "the deforming meshes only";
    expect_matches_flattened(*frame, meshes, seed + 100, what + " deformed");

    // Transforms alone rebuild no triangle.
    meshes[4].transform = random_transform(rng, 1.5f, false);
    scene->set_transform(4, meshes[4].transform);
    frame = scene->build();
    EXPECT_EQ(frame->stats().rebuilt_triangles, 0u);
    expect_matches_flattened(*frame, meshes, seed + 200, what + " moved");
  }
}

TEST(TwoLevel, EarlierFramesStayAsTheyWere) {
  std::vector<MeshData> meshes = mixed_scene(21);
  auto scene = make_scene(meshes);
  auto first = scene->build();
  const TestScene flat = flatten("mixed 21", meshes);
  const std::vector<Ray> rays = mixed_rays(21, 200, flat);
  const std::vector<Hit> before = first->trace(rays, TraceMode::kClosest);
  Rng rng(5);
  meshes[2].transform = random_transform(rng, 1.0f, false);
  scene->set_transform(2, meshes[2].transform);
  jitter(meshes[0].positions, rng, 0.1f);
  scene->set_positions(0, meshes[0].positions);
  auto second = scene->build();
  EXPECT_TRUE(same_hits(first->trace(rays, TraceMode::kClosest), before));
  EXPECT_FALSE(same_hits(second->trace(rays, TraceMode::kClosest), before));
}

TEST(TwoLevel, ForbiddenUpdatesAreRefusedAndChangeNothing) {
  const std::vector<MeshData> meshes = mixed_scene(31);
  auto scene = make_scene(meshes);
  auto frame = scene->build();
  const TestScene flat = flatten("mixed 31", meshes);
  const std::vector<Ray> rays = mixed_rays(31, 200, flat);
  const std::vector<Hit> before = frame->trace(rays, TraceMode::kClosest);
  auto expect_refused = [&](auto&& update, uint32_t mesh, const std::string& words) {
    try {
      update();
      ADD_FAILURE() << "mesh " << mesh << ": the update was accepted";
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument) << e.what();
      EXPECT_EQ(e.element(), int64_t(mesh)) << e.what();
      EXPECT_NE(std::string(e.what()).find("mesh " + std::to_string(mesh)), std::string::npos)
          << e.what();
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  };
  expect_refused([&] { scene->set_positions(2, meshes[2].positions); }, 2, "rigid");
  expect_refused([&] { scene->set_positions(1, meshes[1].positions); }, 1, "static");
  expect_refused([&] { scene->set_transform(1, kIdentityTransform); }, 1, "static");
  expect_refused([&] { scene->set_positions(3, {}); }, 3, "instance");
  expect_refused([&] { scene->set_transform(6, kIdentityTransform); }, 6, "static");
  expect_refused([&] { scene->set_positions(8, {}); }, 8, "static");
  // A deforming mesh's positions of the wrong size, and a non-finite transform.
  expect_refused([&] { scene->set_positions(5, std::vector<float>(3, 0.0f)); }, 5, "vertices");
  Transform bad = kIdentityTransform;
  bad[5] = NAN;
  try {
    scene->set_transform(4, bad);
    ADD_FAILURE() << "a NaN transform was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
  }
  frame = scene->build();
  EXPECT_EQ(frame->stats().rebuilt_triangles, 0u);
  EXPECT_TRUE(same_hits(frame->trace(rays, TraceMode::kClosest), before));
}

TEST(TwoLevel, BadLayoutsAreRefused) {
  auto expect_refused = [](std::vector<MeshData> meshes, ErrorCode code, uint32_t mesh,
                           const std::string& words) {
    try {
      Scene scene(engine(), meshes, test_config());
      ADD_FAILURE() << words << ": accepted";
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), code) << e.what();
      EXPECT_EQ(e.element(), int64_t(mesh)) << e.what();
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  };
  const MeshData soup = soup_mesh(41, 20, 1.0f);
  expect_refused({soup, instance_of(1, kIdentityTransform)}, ErrorCode::kInvalidArgument, 1,
                 "earlier mesh");  // itself
  expect_refused({soup, instance_of(5, kIdentityTransform)}, ErrorCode::kInvalidArgument, 1,
                 "earlier mesh");
  expect_refused({instance_of(-2, kIdentityTransform)}, ErrorCode::kInvalidArgument, 0,
                 "earlier mesh");
  MeshData with_geometry = instance_of(0, kIdentityTransform);
  with_geometry.indices = {0, 1, 2};
  expect_refused({soup, with_geometry}, ErrorCode::kInvalidArgument, 1, "no positions");
  MeshData unknown = soup;
  unknown.motion = Motion(7);
  expect_refused({soup, unknown}, ErrorCode::kInvalidArgument, 1, "motion 7");
  MeshData bad_rigid = soup;
  bad_rigid.motion = Motion::kRigid;
  bad_rigid.positions[4] = INFINITY;
  expect_refused({soup, bad_rigid}, ErrorCode::kInvalidArgument, 1, "mesh 1");
}

TEST(TwoLevel, AThousandInstancesOfOneMesh) {
  Rng rng(51);
  std::vector<MeshData> meshes;
  meshes.push_back(soup_mesh(51, 100, 0.3f));
  meshes[0].motion = Motion::kRigid;
  std::uniform_real_distribution<float> where(-8.0f, 8.0f);
  for (int i = 1; i < 1000; ++i) {
    Transform t = random_transform(rng, 0.0f, i % 3 == 0);
    for (int row = 0; row < 3; ++row) t[4 * row + 3] = where(rng);
    meshes.push_back(instance_of(0, t, i % 2 ? Motion::kRigid : Motion::kStatic));
  }
  auto scene = make_scene(meshes);
  auto frame = scene->build();
  EXPECT_EQ(frame->stats().instances, 1000u);
  EXPECT_EQ(frame->stats().triangles, 100u);
  // Tiny triangles (down to 2e-4) placed up to 8 away: the oracle's float-level margin, 1e-6
  // of the transform's magnitude, covers a larger share of each, so more rays are edge cases
  // (5.7% with clang's generated rays, 86 of 1,500; the default limit is 5%).
  const double max_excused = 0.08;
  expect_matches_flattened(*frame, meshes, 51, "1000 instances", max_excused);

  // Memory: one mesh's tree plus the top level (target: 1.2x one mesh's + 128 bytes each).
  MeshData alone = meshes[0];
  alone.motion = Motion::kDeforming;
  BuildConfig bvh = test_config();
  bvh.structure = Structure::kBvh;
  Scene single(engine(), std::vector<MeshData>{alone}, bvh);
  const uint64_t one = single.build()->stats().tree_bytes;
  EXPECT_LE(frame->stats().tree_bytes, uint64_t(1.2 * double(one)) + 128u * 1000u)
      << "one mesh's tree: " << one << " bytes";

  // Moving every rigid instance rebuilds no triangle.
  for (uint32_t m = 1; m < 1000; m += 2) {
    Transform& t = meshes[m].transform;
    t[3] += 0.25f;
    scene->set_transform(m, t);
  }
  frame = scene->build();
  EXPECT_EQ(frame->stats().rebuilt_triangles, 0u);
  expect_matches_flattened(*frame, meshes, 52, "1000 instances moved", max_excused);
}

TEST(TwoLevel, SingularTransforms) {
  std::vector<MeshData> meshes{soup_mesh(61, 50, 1.0f)};
  meshes[0].motion = Motion::kRigid;
  Transform collapsed{};  // scaled to nothing (a common way to hide a prop): never hit
  collapsed[3] = 0.5f;
  meshes.push_back(instance_of(0, collapsed));
  Transform line = collapsed;
  line[0] = 2.0f;  // onto a line: every triangle degenerate
  meshes.push_back(instance_of(0, line));
  auto scene = make_scene(meshes);
  auto frame = scene->build();
  EXPECT_EQ(frame->stats().instances, 1u) << "the collapsed instances are left out";
  expect_matches_flattened(*frame, meshes, 61, "collapsed instances");
  // Onto a plane the triangles keep an area no ray can be carried to: refused, naming the mesh.
  Transform plane = kIdentityTransform;
  plane[10] = 0.0f;
  try {
    scene->set_transform(1, plane);
    ADD_FAILURE() << "a flattening transform was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
    EXPECT_EQ(e.element(), 1);
    EXPECT_NE(std::string(e.what()).find("singular"), std::string::npos) << e.what();
  }
  meshes[2].transform = plane;
  EXPECT_THROW(make_scene(meshes), Error);
  // A deforming mesh in the flat group may take any transform: its vertices are transformed.
  meshes[2] = soup_mesh(62, 20, 1.0f);
  meshes[2].transform = plane;
  EXPECT_NO_THROW(make_scene(meshes)->build());
}

// Every adversarial scene in two levels: its meshes static, plus a rigid instance of each
// mesh under a rotating, scaling and mirroring transform next to it; judged against the
// flattened scene (the same rays the flat tests use, over the flattened scene).
class TwoLevelAdversarial : public ::testing::TestWithParam<NamedScene> {};

TEST_P(TwoLevelAdversarial, MatchesTheFlattenedScene) {
  const TestScene base = GetParam().make();
  if (base.triangles() == 0) GTEST_SKIP() << "no geometry to place";
  Rng rng(77);
  std::vector<MeshData> meshes = base.meshes;
  const Box box = scene_bounds(base);
  const double diag = box.diagonal();
  const uint32_t originals = uint32_t(meshes.size());
  // Far from the origin a float rotation moves every vertex by its rounding at that distance
  // (a scene offset by 1e6 has 0.06 between floats, more than its triangles' size): any float
  // engine's instances would be a different, degenerate scene. There, shift by a multiple of
  // 1/16 instead, which adds without rounding.
  const bool far = std::max(std::fabs(box.lo.x), std::fabs(box.hi.x)) > 1e3 * diag;
  for (uint32_t m = 0; m < originals; ++m) {
    meshes[m].motion = Motion::kStatic;
    Transform t = far ? kIdentityTransform : random_transform(rng, 0.0f, m % 2 == 0);
    // Beside the original, overlapping it in part.
    for (int row = 0; row < 3; ++row) {
      const double shift = 0.5 * diag * (row == 0 ? 1.0 : 0.2);
      t[4 * row + 3] = far ? float(std::round(shift * 16.0) / 16.0) : float(box.lo[row] + shift);
    }
    meshes.push_back(instance_of(int32_t(m), t));
  }
  auto scene = make_scene(meshes);
  auto frame = scene->build();
  const std::string what = base.name + " in two levels";
  const TestScene flat = flatten(what, meshes);
  Oracle oracle(make_oracle_scene(flat.meshes));
  const size_t per_kind = flat.triangles() > 5000 ? 100 : 200;
  const std::vector<Ray> rays = mixed_rays(78, per_kind, flat);
  // The instances are transformed copies: edge cases scale with them, as the flat suite's do.
  // Far out, the oracle allows a transformed mesh 1e-6 of its transform's magnitude of float
  // error (about 1 at 1e6, the size of these triangles): most rays on the instances are then
  // its edge cases, though the shift adds exactly; no definite hit may still be missed.
  // Any hit may name an instance's edge case where the original has a definite hit (counted
  // as excused): the teapot's transformed stadium triangles take 38.6% where the flat suite
  // allows 35%, hence 0.1 more.
  const double excusable = far ? 0.5 : std::max(GetParam().max_excused + 0.1, 0.08);
  expect_hits_match_both(*frame, oracle, rays, what, excusable);
}

INSTANTIATE_TEST_SUITE_P(Scenes, TwoLevelAdversarial, ::testing::ValuesIn(adversarial_scenes()),
                         named_scene_name);

TEST(TwoLevel, AllDeformingScenesKeepOneTree) {
  std::vector<MeshData> meshes{soup_mesh(71, 300, 1.0f), soup_mesh(72, 200, 1.0f)};
  auto scene = make_scene(meshes);
  auto frame = scene->build();
  EXPECT_EQ(frame->stats().rebuilt_triangles, 500u);
  EXPECT_EQ(frame->stats().instances, 0u);
  EXPECT_EQ(scene->instance_count(), 0u);
  frame = scene->build();
  EXPECT_EQ(frame->stats().rebuilt_triangles, 500u) << "a flat scene rebuilds every frame";
}

}  // namespace
}  // namespace pathkd::test
