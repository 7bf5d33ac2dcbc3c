// Two-level scenes over a real socket (issue 12): meshes that declare their motion
// (deforming, rigid, static) and instances of earlier meshes.
//
// TwoLevelRefusals and TwoLevelLimits check the wire's side: every forbidden update is
// refused with InvalidArgument naming the mesh before any of it is applied (the scene
// traces afterwards exactly as before), bad instance_of values and instances with
// geometry of their own are refused, the instance limit, the triangle limit and the
// memory budget count what a scene stores. TwoLevelEndToEnd needs the two-level engine:
// the hits of a scene mixing the three motions and instances equal those of the same
// scene flattened into world space as deforming meshes, frame after frame.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>

#include "memory_budget.hpp"
#include "pathkd/client/requests.hpp"
#include "pathkd/wire/envelope.hpp"
#include "pathkd/wire/values.hpp"
#include "test_support.hpp"
#include "wire_validation.hpp"

namespace pathkd::test {
namespace {

using client::FrameUpdate;
using client::ServerError;
using wire::ErrorCode;

// Expects an InvalidArgument naming mesh `mesh` in both its message and its element.
template <class F>
void expect_refused_naming(F&& call, uint32_t mesh) {
  const ServerError e = expect_error(call, ErrorCode::InvalidArgument);
  EXPECT_EQ(e.element(), int64_t(mesh)) << e.what();
  EXPECT_NE(e.server_message().find("mesh " + std::to_string(mesh)), std::string::npos) << e.what();
}

// A row-major 3x4 transform: rotation by `degrees` about the unit axis (ax, ay, az), then
// the diagonal scale (sx, sy, sz) (a negative entry mirrors), then the translation.
Transform affine(double degrees, const double axis[3], const double scale[3],
                 const double move[3]) {
  const double a = degrees * std::numbers::pi / 180, c = std::cos(a), s = std::sin(a);
  const double x = axis[0], y = axis[1], z = axis[2];
  const double r[3][3] = {{c + x * x * (1 - c), x * y * (1 - c) - z * s, x * z * (1 - c) + y * s},
                          {y * x * (1 - c) + z * s, c + y * y * (1 - c), y * z * (1 - c) - x * s},
                          {z * x * (1 - c) - y * s, z * y * (1 - c) + x * s, c + z * z * (1 - c)}};
  Transform t{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) t[4 * i + j] = float(scale[i] * r[i][j]);
    t[4 * i + 3] = float(move[i]);
  }
  return t;
}

// `positions` moved by `t` on the host, as the device applies a transform.
std::vector<float> transformed(std::span<const float> positions, const Transform& t) {
  std::vector<float> out(positions.size());
  for (size_t v = 0; v + 2 < positions.size(); v += 3) {
    const float x = positions[v], y = positions[v + 1], z = positions[v + 2];
    for (int i = 0; i < 3; ++i) {
      out[v + i] = t[4 * i] * x + t[4 * i + 1] * y + t[4 * i + 2] * z + t[4 * i + 3];
    }
  }
  return out;
}

// The same scene as deforming meshes in world space: each mesh (an instance with its
// source's geometry) with its transform applied, and the identity transform.
std::vector<MeshData> flattened(const std::vector<MeshData>& meshes) {
  std::vector<MeshData> flat;
  for (const MeshData& m : meshes) {
    const MeshData* source = &m;  // an instance of an instance reuses the same geometry
    while (source->instance_of != kNotInstance) source = &meshes[source->instance_of];
    const MeshData& geometry = *source;
    MeshData f;
    f.positions = transformed(geometry.positions, m.transform);
    f.indices = geometry.indices;
    flat.push_back(std::move(f));
  }
  return flat;
}

// Rays of a two-level scene against the flattened scene's: the same ray hits or misses
// both, the same mesh and triangle, at the same t within float rounding of the transform.
// A ray through an edge shared by two triangles may report either; it is counted, not
// failed, and the counts must stay below 1 in 200 rays.
void expect_equivalent_hits(std::span<const Hit> flat, std::span<const Hit> two_level) {
  ASSERT_EQ(flat.size(), two_level.size());
  size_t other_triangle = 0, hit_miss = 0, bad = 0, hits = 0;
  for (size_t i = 0; i < flat.size(); ++i) {
    const Hit& e = flat[i];
    const Hit& a = two_level[i];
    const bool e_hit = e.prim != kInvalidId, a_hit = a.prim != kInvalidId;
    hits += e_hit;
    if (e_hit != a_hit) {
      ++hit_miss;
      continue;
    }
    if (!e_hit) continue;
    const float tolerance = 1e-4f * std::max(1.0f, std::abs(e.t));
    if (std::abs(e.t - a.t) > tolerance || e.mesh != a.mesh) {
      if (++bad <= 10) {
        ADD_FAILURE() << "ray " << i << ": flattened (t " << e.t << ", mesh " << e.mesh << ", prim "
                      << e.prim << "), two-level (t " << a.t << ", mesh " << a.mesh << ", prim "
                      << a.prim << ")";
      }
      continue;
    }
    other_triangle += e.prim != a.prim;
  }
  EXPECT_EQ(bad, 0u);
  EXPECT_LE(200 * (other_triangle + hit_miss), flat.size())
      << other_triangle << " other triangles, " << hit_miss << " hit/miss disagreements";
  EXPECT_GT(hits, flat.size() / 4) << "too few rays hit the scene to compare it";
}

MeshData instance_of(int32_t source, const Transform& t, Motion motion = Motion::kRigid) {
  MeshData m;
  m.transform = t;
  m.motion = motion;
  m.instance_of = source;
  return m;
}

// Mesh 0 a deforming sphere, 1 a static grid, 2 a rigid small sphere, 3 a rigid instance
// of mesh 2 (rotated and scaled), 4 a static instance of mesh 2 (mirrored), 5 a rigid
// instance of the instance 3 (mesh 2's geometry again).
std::vector<MeshData> mixed_scene() {
  std::vector<MeshData> meshes = test_scene(8, 12);
  meshes[1].motion = Motion::kStatic;
  const float center[3] = {0, 0, 0};
  MeshData small = make_sphere(0.4f, center, 6, 10);
  const double y[3] = {0, 1, 0}, z[3] = {0, 0, 1}, one[3] = {1, 1, 1};
  const double at2[3] = {1.3, 0.1, 0.9};
  small.transform = affine(0, y, one, at2);
  small.motion = Motion::kRigid;
  meshes.push_back(std::move(small));
  const double squash[3] = {1.5, 0.6, 1.0}, at3[3] = {-1.2, 0.3, 1.0};
  meshes.push_back(instance_of(2, affine(35, z, squash, at3)));
  const double mirror[3] = {-1, 1, 1}, at4[3] = {0.2, -0.4, -1.4};
  meshes.push_back(instance_of(2, affine(-60, y, mirror, at4), Motion::kStatic));
  const double shrink[3] = {0.5, 0.5, 0.5}, at5[3] = {1.6, -0.6, -0.5};
  meshes.push_back(instance_of(3, affine(80, z, shrink, at5)));
  return meshes;
}

class TwoLevelRefusals : public ServedSceneTest {
 protected:
  std::vector<MeshData> meshes() const override { return mixed_scene(); }
  uint32_t ray_count() const override { return 512; }
  uint32_t ray_seed() const override { return 12; }
};

TEST_F(TwoLevelRefusals, PositionsOfARigidMesh) {
  FrameUpdate update;
  update.positions.push_back({2, meshes_[2].positions});
  expect_refused_naming([&] { conn_.update_frame(scene_, 1, update); }, 2);
  expect_first_frame_serves();
}

TEST_F(TwoLevelRefusals, PositionsOfAStaticMesh) {
  FrameUpdate update;
  update.positions.push_back({1, meshes_[1].positions});
  expect_refused_naming([&] { conn_.update_frame(scene_, 1, update); }, 1);
  expect_first_frame_serves();
}

TEST_F(TwoLevelRefusals, PositionsOfAnInstance) {
  // Refused whatever the count: an instance has no positions of its own (0 vertices).
  FrameUpdate update;
  const std::vector<float> none;
  update.positions.push_back({3, none});
  expect_refused_naming([&] { conn_.update_frame(scene_, 1, update); }, 3);
  update.positions[0].positions = meshes_[2].positions;
  expect_refused_naming([&] { conn_.update_frame(scene_, 1, update); }, 3);
  expect_first_frame_serves();
}

TEST_F(TwoLevelRefusals, TransformOfAStaticMesh) {
  FrameUpdate update;
  update.transforms.push_back({1, slide(1)});
  expect_refused_naming([&] { conn_.update_frame(scene_, 1, update); }, 1);
  expect_first_frame_serves();
}

TEST_F(TwoLevelRefusals, TransformOfAStaticInstance) {
  FrameUpdate update;
  update.transforms.push_back({4, slide(1)});
  expect_refused_naming([&] { conn_.update_frame(scene_, 1, update); }, 4);
  expect_first_frame_serves();
}

TEST_F(TwoLevelRefusals, NothingOfARefusedUpdateIsApplied) {
  // Valid entries before and after the forbidden one: none of them reaches the scene.
  FrameUpdate update;
  const auto rippled = ripple(meshes_[0], 1);
  update.positions.push_back({0, rippled});
  update.transforms.push_back({2, slide(1)});
  update.transforms.push_back({3, slide(2)});
  update.transforms.push_back({1, slide(3)});  // static
  expect_refused_naming([&] { conn_.update_frame(scene_, 1, update); }, 1);
  expect_first_frame_serves();
  // The frame number was not taken, and the same update without the static mesh builds.
  update.transforms.pop_back();
  const auto built = conn_.update_frame(scene_, 1, update);
  EXPECT_EQ(built.frame, 1u);
  const auto moved = conn_.trace(scene_, rays_, TraceMode::kClosest, 1);
  EXPECT_EQ(moved.frame(), 1u);
  size_t changed = 0;
  for (size_t i = 0; i < rays_.size(); ++i) {
    changed += moved.hits()[i].t != baseline_.hits()[i].t;
  }
  EXPECT_GT(changed, 0u) << "the accepted update changed no hit";
}

TEST_F(TwoLevelRefusals, AFlatteningTransformOfAPlacedMesh) {
  // Rigid meshes and instances are traced in their own space: a transform that flattens
  // them onto a plane cannot carry rays there. Refused on the connection like the rest, so
  // the valid transform before it is not applied and the frame number stays free.
  const double y[3] = {0, 1, 0}, flat[3] = {1, 1, 0}, at[3] = {0.5, 0, 0};
  const Transform flattening = affine(30, y, flat, at);
  for (const uint32_t mesh : {2u, 3u}) {
    FrameUpdate update;
    update.transforms.push_back({mesh == 2 ? 3u : 2u, slide(1)});
    update.transforms.push_back({mesh, flattening});
    expect_refused_naming([&] { conn_.update_frame(scene_, 1, update); }, mesh);
  }
  // Rebuilt without changes, the scene traces exactly as before.
  EXPECT_EQ(conn_.update_frame(scene_, 1, {}).frame, 1u);
  expect_same_hits(baseline_.hits(), conn_.trace(scene_, rays_, TraceMode::kClosest, 1).hits());
  // A deforming mesh without instances is flattened in world space: its transform may be
  // singular (as before two-level scenes).
  FrameUpdate squash;
  squash.transforms.push_back({0, flattening});
  EXPECT_EQ(conn_.update_frame(scene_, 2, squash).frame, 2u);
}

TEST_F(TwoLevelRefusals, AllowedUpdatesBuild) {
  FrameUpdate update;
  const auto rippled = ripple(meshes_[0], 1);
  update.positions.push_back({0, rippled});  // deforming: positions and transform
  update.transforms.push_back({0, kIdentityTransform});
  update.transforms.push_back({2, slide(1)});  // rigid
  update.transforms.push_back({3, slide(2)});  // rigid instance
  EXPECT_EQ(conn_.update_frame(scene_, 1, update).frame, 1u);
  EXPECT_EQ(conn_.update_frame(scene_, 2, {}).frame, 2u);  // nothing named: fine
}

TEST_F(TwoLevelRefusals, BadInstanceOfAtCreation) {
  auto refused = [&](std::vector<MeshData> meshes, uint32_t mesh) {
    expect_refused_naming([&] { conn_.create_scene(meshes); }, mesh);
  };
  const auto base = test_scene(4, 6);
  auto meshes = base;
  meshes.push_back(instance_of(7, kIdentityTransform));  // out of range
  refused(meshes, 2);
  meshes = base;
  meshes.push_back(instance_of(-2, kIdentityTransform));  // negative, not -1
  refused(meshes, 2);
  meshes = base;
  meshes.push_back(instance_of(2, kIdentityTransform));  // itself
  refused(meshes, 2);
  meshes = base;
  meshes.insert(meshes.begin(), instance_of(1, kIdentityTransform));  // a forward reference
  refused(meshes, 0);
  meshes = base;
  meshes.push_back(instance_of(0, kIdentityTransform));
  meshes.push_back(instance_of(2, kIdentityTransform));  // an instance of an instance: fine
  EXPECT_NO_THROW(conn_.create_scene(meshes));
  // An instance with geometry of its own: positions, indices, or both.
  meshes = base;
  meshes.push_back(instance_of(0, kIdentityTransform));
  meshes[2].positions = base[0].positions;
  refused(meshes, 2);
  meshes[2].positions.clear();
  meshes[2].indices = {0, 1, 2};
  refused(meshes, 2);
  meshes[2].positions = base[0].positions;
  meshes[2].indices = base[0].indices;
  refused(meshes, 2);
  expect_first_frame_serves();
}

TEST_F(TwoLevelRefusals, UnknownMotion) {
  flatbuffers::FlatBufferBuilder fbb;
  const MeshData& m = meshes_[1];
  auto mesh = wire::CreateMesh(fbb, fbb.CreateVector(m.indices), fbb.CreateVector(m.positions), 0,
                               wire::Motion(3));
  auto msg = wire::CreateCreateScene(fbb, fbb.CreateVector(&mesh, 1));
  wire::FinishSizePrefixedEnvelopeBuffer(
      fbb, wire::CreateEnvelope(fbb, 41, wire::Message::CreateScene, msg.Union()));
  conn_.send_raw({fbb.GetBufferPointer(), fbb.GetSize()});
  auto reply = conn_.read_reply();
  EXPECT_EQ(reply.request_id, 41u);
  ASSERT_TRUE(reply.is_error());
  const auto& e = std::get<client::ErrorReply>(reply.body);
  EXPECT_EQ(e.code, uint32_t(ErrorCode::InvalidArgument));
  EXPECT_EQ(e.element, 0);
  EXPECT_NE(e.message.find("motion 3"), std::string::npos) << e.message;
  expect_first_frame_serves();
}

TEST(TwoLevelLimits, WelcomeCarriesTheInstanceLimit) {
  {
    TestServer server(test_config());
    auto c = server.connect();
    EXPECT_EQ(c.hello("limits").limits.max_instances_per_scene, kMaxInstances);
  }
  auto config = test_config();
  config.limits.max_instances_per_scene = 3;
  TestServer server(config);
  auto c = server.connect();
  EXPECT_EQ(c.hello("limits").limits.max_instances_per_scene, 3u);
}

TEST(TwoLevelLimits, InstancesOverTheLimit) {
  auto config = test_config();
  config.limits.max_instances_per_scene = 2;
  TestServer server(config);
  auto c = server.connect_and_hello();
  auto meshes = test_scene(4, 6);
  meshes.push_back(instance_of(0, slide(1)));
  meshes.push_back(instance_of(0, slide(2)));
  EXPECT_NO_THROW(c.create_scene(meshes));
  meshes.push_back(instance_of(1, slide(3)));
  const auto e = expect_error([&] { c.create_scene(meshes); }, ErrorCode::LimitExceeded);
  EXPECT_EQ(e.element(), 2);  // the limit
  EXPECT_NE(e.server_message().find("mesh 4"), std::string::npos) << e.what();
}

TEST(TwoLevelLimits, TrianglesCountWhatTheSceneStores) {
  auto config = test_config();
  config.limits.max_triangles_per_scene = 300;
  TestServer server(config);
  auto c = server.connect_and_hello();
  const float center[3] = {0, 0, 0};
  std::vector<MeshData> meshes = {make_sphere(0.3f, center, 10, 12)};  // 240 triangles
  ASSERT_LE(meshes[0].indices.size() / 3, 300u);
  for (int k = 0; k < 40; ++k) meshes.push_back(instance_of(0, slide(k)));  // 9,600 instanced
  EXPECT_NO_THROW(c.create_scene(meshes));
  // The same triangles stored twice are over the limit.
  meshes.push_back(meshes[0]);
  expect_error([&] { c.create_scene(meshes); }, ErrorCode::LimitExceeded);
}

TEST(TwoLevelLimits, TheMemoryBudgetChargesStoredTriangles) {
  // 1,000 instances of a 240-triangle sphere: well inside an 8 MiB budget, which the
  // same scene flattened (240,000 triangles stored, about 62 MB estimated; a 4.6 MB
  // message) is not.
  auto config = test_config();
  config.limits.max_memory_bytes = 8u << 20;
  TestServer server(config);
  auto c = server.connect_and_hello();
  const float center[3] = {0, 0, 0};
  std::vector<MeshData> meshes = {make_sphere(0.3f, center, 10, 12)};
  for (int k = 0; k < 1000; ++k) meshes.push_back(instance_of(0, slide(k)));
  EXPECT_NO_THROW(c.create_scene(meshes));
  const auto e = expect_error([&] { c.create_scene(flattened(meshes)); }, ErrorCode::LimitExceeded);
  EXPECT_EQ(e.element(), int64_t(8u << 20));
  EXPECT_NE(e.server_message().find("triangles"), std::string::npos) << e.what();
}

TEST(TwoLevelWire, MotionAndInstanceOfTravelInCreateScene) {
  std::vector<MeshData> meshes = test_scene(2, 3);
  meshes[1].motion = Motion::kStatic;
  meshes.push_back(instance_of(0, slide(1)));
  const auto request = client::encode_create_scene(5, meshes);
  wire::MessageBuffer message(request.size());  // the whole size-prefixed buffer
  std::memcpy(message.data(), request.data(), message.size());
  const wire::Envelope* envelope = wire::verify_envelope(message);
  ASSERT_NE(envelope, nullptr);
  const auto* list = envelope->message_as_CreateScene()->meshes();
  ASSERT_EQ(list->size(), 3u);
  EXPECT_EQ(list->Get(0)->motion(), wire::Motion::Deforming);
  EXPECT_EQ(list->Get(0)->instance_of(), -1);
  EXPECT_EQ(list->Get(1)->motion(), wire::Motion::Static);
  EXPECT_EQ(list->Get(2)->motion(), wire::Motion::Rigid);
  EXPECT_EQ(list->Get(2)->instance_of(), 0);
  EXPECT_EQ(list->Get(2)->positions()->size(), 0u);
}

// The server refuses a placed mesh's transform exactly when the engine would: the same
// transforms, through the server's check and an in-process scene's set_transform.
TEST(TwoLevelWire, FlatteningTransformsAsTheEngineRefusesThem) {
  std::vector<MeshData> meshes = test_scene(4, 6);
  meshes[1].motion = Motion::kRigid;
  Scene scene(engine(), meshes);
  const double y[3] = {0, 1, 0}, d[3] = {0.3, 0.4, 0.866}, at[3] = {0.5, -1, 2};
  struct Case {
    const char* name;
    double degrees, axis_scale[3];
    bool flattens;
  };
  const Case cases[] = {
      {"identity", 0, {1, 1, 1}, false},
      {"mirrored and scaled", 25, {-1, 2, 0.5}, false},
      {"tiny but invertible", 40, {1e-11, 1e-11, 1e-11}, false},
      {"onto a plane", 30, {1, 1, 0}, true},
      {"onto a tilted plane", 30, {0, 3, 1}, true},
      {"nearly a plane", 10, {1, 1, 1e-35}, true},
      {"onto a line", 45, {0, 2, 0}, false},
      {"onto a point", 0, {0, 0, 0}, false},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const Transform t = affine(c.degrees, c.name[0] == 'o' ? y : d, c.axis_scale, at);
    EXPECT_EQ(server::flattening_transform(t), c.flattens);
    bool refused = false;
    try {
      scene.set_transform(1, t);
    } catch (const Error& e) {
      refused = e.code() == pathkd::ErrorCode::kInvalidArgument;
    }
    EXPECT_EQ(refused, c.flattens);
  }
}

TEST(TwoLevelWire, StatsAndLimitsRoundTrip) {
  TreeStats stats;
  stats.triangles = 1000;
  stats.rebuilt_triangles = 123;
  stats.instances = 45;
  flatbuffers::FlatBufferBuilder fbb;
  fbb.Finish(wire::make_tree_stats(fbb, stats));
  const auto* table = flatbuffers::GetRoot<wire::TreeStats>(fbb.GetBufferPointer());
  const TreeStats back = wire::read_tree_stats(table);
  EXPECT_EQ(back.triangles, 1000u);
  EXPECT_EQ(back.rebuilt_triangles, 123u);
  EXPECT_EQ(back.instances, 45u);
  wire::ServiceLimits limits;
  EXPECT_EQ(limits.max_instances_per_scene, kMaxInstances);
  limits.max_instances_per_scene = 77;
  flatbuffers::FlatBufferBuilder lb;
  lb.Finish(wire::make_limits(lb, limits));
  EXPECT_EQ(wire::read_limits(flatbuffers::GetRoot<wire::Limits>(lb.GetBufferPointer()))
                .max_instances_per_scene,
            77u);
  // Absent (an older server): zero, like every other limit.
  EXPECT_EQ(wire::read_limits(nullptr).max_instances_per_scene, 0u);
}

// --- end to end: needs the two-level engine ------------------------------------------

// The estimate charged before the first build covers what a build of a thousand
// instances reports, counting the stored triangles only.
TEST(TwoLevelMemory, EstimateCoversAThousandInstances) {
  const float center[3] = {0, 0, 0};
  std::vector<MeshData> meshes = {make_sphere(0.3f, center, 24, 32)};
  for (int k = 0; k < 1000; ++k) meshes.push_back(instance_of(0, slide(k)));
  Scene scene(engine(), meshes);
  EXPECT_EQ(scene.instance_count(), 1000u);
  const auto frame = scene.build();
  const TreeStats& st = frame->stats();
  const uint64_t stored = meshes[0].indices.size() / 3, vertices = meshes[0].positions.size() / 3;
  const uint64_t actual = st.peak_build_bytes + st.tree_bytes + st.triangle_bytes;
  EXPECT_GE(server::scene_estimate_bytes(stored, vertices, 1000), actual);
  // Far below the flattened scene's.
  EXPECT_LT(server::scene_estimate_bytes(stored, vertices, 1000),
            server::scene_estimate_bytes(1001 * stored, 1001 * vertices) / 50);
}

class TwoLevelEndToEnd : public ::testing::Test {
 protected:
  TestServer server_{test_config()};
  client::Connection conn_ = server_.connect_and_hello("two-level-e2e");
};

TEST_F(TwoLevelEndToEnd, MixedMotionsAndInstancesTraceLikeTheFlattenedScene) {
  for (const Structure structure : {Structure::kKd, Structure::kBvh}) {
    SCOPED_TRACE(structure == Structure::kKd ? "kd" : "bvh");
    client::SceneOptions options;
    options.structure = structure;
    auto meshes = mixed_scene();
    const auto created = conn_.create_scene(meshes, 0, options);
    const uint64_t scene = created.scene_id;
    const uint64_t flat = conn_.create_scene(flattened(meshes), 0, options).scene_id;
    const auto rays = random_rays(4096, 5);
    expect_equivalent_hits(conn_.trace(flat, rays).hits(), conn_.trace(scene, rays).hits());
    EXPECT_EQ(created.stats.structure, structure);
    for (uint64_t f = 1; f <= 4; ++f) {
      SCOPED_TRACE("frame " + std::to_string(f));
      // Deform mesh 0 and move the rigid mesh and its rigid instance (rotation, scale).
      const auto rippled = ripple(meshes[0], f);
      meshes[0].positions = rippled;
      const double axis[3] = {0.6, 0.8, 0}, scale[3] = {1, 1.0 + 0.1 * f, 0.8};
      const double at2[3] = {1.3, 0.1 * f, 0.9}, at3[3] = {-1.2, 0.3, 1.0 - 0.2 * f};
      meshes[2].transform = affine(20.0 * f, axis, scale, at2);
      meshes[3].transform = affine(-15.0 * f, axis, scale, at3);
      meshes[5].transform = affine(10.0 * f, axis, scale, at2);
      FrameUpdate update;
      update.positions.push_back({0, meshes[0].positions});
      update.transforms.push_back({2, meshes[2].transform});
      update.transforms.push_back({3, meshes[3].transform});
      update.transforms.push_back({5, meshes[5].transform});
      conn_.update_frame(scene, f, update);
      const auto world = flattened(meshes);
      FrameUpdate flat_update;
      for (uint32_t m = 0; m < world.size(); ++m)
        flat_update.positions.push_back({m, world[m].positions});
      conn_.update_frame(flat, f, flat_update);
      expect_equivalent_hits(conn_.trace(flat, rays, TraceMode::kClosest, f).hits(),
                             conn_.trace(scene, rays, TraceMode::kClosest, f).hits());
      // Occlusion agrees too (rays through shared edges aside).
      const auto a = conn_.trace(flat, rays, TraceMode::kAny, f);
      const auto b = conn_.trace(scene, rays, TraceMode::kAny, f);
      size_t differ = 0;
      for (size_t i = 0; i < rays.size(); ++i) differ += a.occluded()[i] != b.occluded()[i];
      EXPECT_LE(200 * differ, rays.size());
    }
    conn_.drop_scene(scene);
    conn_.drop_scene(flat);
  }
}

TEST_F(TwoLevelEndToEnd, RebuiltTrianglesAreTheDeformingMeshes) {
  auto meshes = mixed_scene();
  const uint32_t deforming = uint32_t(meshes[0].indices.size() / 3);
  const auto created = conn_.create_scene(meshes);
  EXPECT_GT(created.stats.instances, 0u);
  // Only transforms: nothing is rebuilt but the top level.
  FrameUpdate moves;
  moves.transforms.push_back({2, slide(1)});
  moves.transforms.push_back({3, slide(2)});
  EXPECT_EQ(conn_.update_frame(created.scene_id, 1, moves).stats.rebuilt_triangles, 0u);
  // Positions of the deforming mesh: its triangles, not the scene's.
  FrameUpdate deform;
  const auto rippled = ripple(meshes[0], 2);
  deform.positions.push_back({0, rippled});
  const auto built = conn_.update_frame(created.scene_id, 2, deform);
  EXPECT_EQ(built.stats.rebuilt_triangles, deforming);
  // A scene of deforming meshes only rebuilds all of its triangles every frame.
  const auto flat = conn_.create_scene(test_scene(8, 12));
  const auto again = conn_.update_frame(flat.scene_id, 1, {});
  EXPECT_EQ(again.stats.rebuilt_triangles, again.stats.triangles);
  EXPECT_EQ(again.stats.instances, 0u);
}

TEST_F(TwoLevelEndToEnd, AThousandInstancesOfOneMesh) {
  // A 10 x 10 x 10 lattice of one sphere, each instance rotated, scaled unevenly, and
  // every other one mirrored; moved as a whole in the second frame.
  const float center[3] = {0, 0, 0};
  std::vector<MeshData> meshes = {make_sphere(0.08f, center, 6, 8)};
  meshes[0].motion = Motion::kStatic;
  auto lattice = [&](int k, double shift) {
    const int i = k % 10, j = (k / 10) % 10, l = k / 100;
    const double axis[3] = {0, 0.6, 0.8};
    const double scale[3] = {k % 2 ? -1.0 : 1.0, 0.7 + 0.05 * (k % 7), 1.2};
    const double at[3] = {-0.9 + 0.2 * i + shift, -0.9 + 0.2 * j, -0.9 + 0.2 * l};
    return affine(13.0 * k, axis, scale, at);
  };
  for (int k = 0; k < 1000; ++k) meshes.push_back(instance_of(0, lattice(k, 0)));
  const auto created = conn_.create_scene(meshes);
  EXPECT_GE(created.stats.instances, 1000u);
  const uint64_t flat = conn_.create_scene(flattened(meshes)).scene_id;
  const auto rays = random_rays(8192, 9);
  expect_equivalent_hits(conn_.trace(flat, rays).hits(),
                         conn_.trace(created.scene_id, rays).hits());
  FrameUpdate update;
  for (uint32_t k = 0; k < 1000; ++k) {
    meshes[k + 1].transform = lattice(int(k), 0.05);
    update.transforms.push_back({k + 1, meshes[k + 1].transform});
  }
  const auto built = conn_.update_frame(created.scene_id, 1, update);
  EXPECT_EQ(built.stats.rebuilt_triangles, 0u);
  const auto world = flattened(meshes);
  FrameUpdate flat_update;
  for (uint32_t m = 0; m < world.size(); ++m)
    flat_update.positions.push_back({m, world[m].positions});
  conn_.update_frame(flat, 1, flat_update);
  expect_equivalent_hits(conn_.trace(flat, rays, TraceMode::kClosest, 1).hits(),
                         conn_.trace(created.scene_id, rays, TraceMode::kClosest, 1).hits());
}

}  // namespace
}  // namespace pathkd::test
