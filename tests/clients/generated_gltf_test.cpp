// Scenes the test writes itself, with answers worked out by hand: skins (two
// weight sets, the mesh node's transform ignored), the node hierarchy, morph
// targets (default, node and animated weights, sparse), topology conversion,
// and malformed files refused with a message naming the problem.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <numbers>

#include "gltf_writer.hpp"
#include "pathkd/anim/animator.hpp"
#include "pathkd/anim/gltf_loader.hpp"

using namespace pathkd::anim;
using nlohmann::json;
using pathkd::test::A;
using pathkd::test::GltfWriter;
using pathkd::test::O;

namespace {

json sampler(int input, int output, const char* interpolation) {
  return O({{"input", input}, {"output", output}, {"interpolation", interpolation}});
}
json channel(int sampler_index, int node, const char* path) {
  return O({{"sampler", sampler_index}, {"target", O({{"node", node}, {"path", path}})}});
}

void expect_vertex(const Animator& a, size_t inst, size_t v, double x, double y, double z,
                   double tol = 1e-5) {
  const auto p = a.positions(inst);
  ASSERT_LT(3 * v + 2, p.size());
  EXPECT_NEAR(p[3 * v], x, tol) << "vertex " << v;
  EXPECT_NEAR(p[3 * v + 1], y, tol) << "vertex " << v;
  EXPECT_NEAR(p[3 * v + 2], z, tol) << "vertex " << v;
}

// A two-bone arm: joint 0 at the origin under a node scaled by 2, joint 1 one
// unit up, rotating 0 -> 90 degrees about z over 1 s. The mesh node is moved
// far away: glTF says a skinned mesh ignores its node's transform.
std::string write_arm(bool second_set) {
  GltfWriter w;
  const int pos = w.add_floats({0, 0, 0, /**/ 0, 2, 0, /**/ 0, 2, 0, /**/ 1, 2, 0}, "VEC3");
  const int idx = w.add_uints({0, 1, 3, 0, 2, 3}, "SCALAR", 5123);
  const int j0 = w.add_uints({0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 1, 0, 0, 0}, "VEC4", 5121);
  // Vertex 2: half joint 0, half joint 1 in set 0; or half joint 0 in set 0 and
  // half joint 1 in set 1: the same blend split across two sets.
  const int w0 = second_set
                     ? w.add_floats({1, 0, 0, 0, 1, 0, 0, 0, 0.5, 0, 0, 0, 1, 0, 0, 0}, "VEC4")
                     : w.add_floats({1, 0, 0, 0, 1, 0, 0, 0, 0.5, 0.5, 0, 0, 1, 0, 0, 0}, "VEC4");
  json attributes = {{"POSITION", pos}, {"JOINTS_0", j0}, {"WEIGHTS_0", w0}};
  if (second_set) {
    attributes["JOINTS_1"] =
        w.add_uints({0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0}, "VEC4", 5121);
    attributes["WEIGHTS_1"] =
        w.add_floats({0, 0, 0, 0, 0, 0, 0, 0, 0.5, 0, 0, 0, 0, 0, 0, 0}, "VEC4");
  }
  // Vertex 3 (1, 2, 0) hangs on joint 1 alone; vertex 0 on joint 0.
  const int ibm = w.add_floats({1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0,  0, 1,
                                1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -2, 0, 1},
                               "MAT4");
  const int times = w.add_floats({0, 1}, "SCALAR");
  const float h = float(std::sqrt(0.5));
  const int rots = w.add_floats({0, 0, 0, 1, 0, 0, h, h}, "VEC4");
  json& d = w.doc();
  d["meshes"] = A({O({{"primitives", A({O({{"attributes", attributes}, {"indices", idx}})})}})});
  d["nodes"] = A({
      O({{"mesh", 0}, {"skin", 0}, {"translation", {100, 0, 0}}}),  // 0: ignored transform
      O({{"scale", {2, 2, 2}}, {"children", {2}}}),                 // 1: skeleton parent
      O({{"children", {3}}}),                                       // 2: joint 0
      O({{"translation", {0, 1, 0}}}),                              // 3: joint 1 (world y = 2)
  });
  d["skins"] = A({O({{"joints", {2, 3}}, {"inverseBindMatrices", ibm}})});
  d["animations"] = A({O({{"name", "bend"},
                          {"samplers", A({sampler(times, rots, "LINEAR")})},
                          {"channels", A({channel(0, 3, "rotation")})}})});
  d["scenes"] = A({O({{"nodes", {0, 1}}})});
  d["scene"] = 0;
  return w.write(pathkd::test::temp_path(second_set ? "arm2.gltf" : "arm.gltf"));
}

}  // namespace

TEST(GeneratedSkin, JointMatricesAreWorldTimesInverseBind) {
  for (bool second_set : {false, true}) {
    SCOPED_TRACE(second_set ? "two weight sets" : "one weight set");
    const Model m = load_gltf(write_arm(second_set));
    ASSERT_EQ(m.instances.size(), 1u);
    EXPECT_EQ(m.meshes[0].influences, second_set ? 8u : 4u);
    Animator a(m, find_animation(m, "bend"));
    EXPECT_FALSE(a.rigid(0));
    EXPECT_EQ(a.motion(0), pathkd::Motion::kDeforming);  // skinned
    // Rest: the skeleton parent scales by 2; joint 1 sits at world y = 2, its
    // inverse bind undoes y = 2 in the mesh's bind space.
    // joint0 matrix = S(2) * I, joint1 matrix = S(2) * T(0,1,0) * T(0,-2,0).
    a.evaluate(0);
    expect_vertex(a, 0, 0, 0, 0, 0);
    expect_vertex(a, 0, 1, 0, 2, 0);  // S2 * T(0,-1) * (0,2) = (0, 2)
    expect_vertex(a, 0, 3, 2, 2, 0);  // S2 * (1, 1) = (2, 2)
    expect_vertex(a, 0, 2, 0.5 * 0 + 0.5 * 0, 0.5 * 4 + 0.5 * 2, 0);
    // 90 degrees: joint1 = S2 * T(0,1) * Rz90 * T(0,-2).
    // (0,2) -> T(0,-2): (0,0) -> R: (0,0) -> T: (0,1) -> S: (0,2).
    // (1,2) -> (1,0) -> (0,1) -> (0,2) -> (0,4).
    a.evaluate(1);
    expect_vertex(a, 0, 1, 0, 2, 0);
    expect_vertex(a, 0, 3, 0, 4, 0);
    // Half way (slerp): 45 degrees; (1,2) -> (1,0) -> (c45, s45) -> (c45, 1+s45) * 2.
    a.evaluate(0.5);
    const double r = std::sqrt(0.5);
    expect_vertex(a, 0, 3, 2 * r, 2 * (1 + r), 0);
    // Vertex 2 (0,2): joint0 gives (0,4), joint1 gives (0,2); blended 50/50.
    expect_vertex(a, 0, 2, 0, 3, 0);
  }
}

TEST(GeneratedHierarchy, RigidInstancesCarryTheirWorldTransform) {
  GltfWriter w;
  const int pos = w.add_floats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3");
  const int times = w.add_floats({0, 2}, "SCALAR");
  const int moves = w.add_floats({0, 0, 0, 0, 0, 4}, "VEC3");
  json& d = w.doc();
  d["meshes"] = A({O({{"primitives", A({O({{"attributes", O({{"POSITION", pos}})}})})}})});
  // Node 0: matrix (translation 10 in x, as a column-major matrix); node 1: 90 deg about y,
  // animated translation; node 2: the mesh, offset 1 in x.
  d["nodes"] = A({
      O({{"matrix", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 10, 0, 0, 1}}, {"children", {1}}}),
      O({{"rotation", {0, std::sqrt(0.5), 0, std::sqrt(0.5)}}, {"children", {2}}}),
      O({{"translation", {1, 0, 0}}, {"mesh", 0}}),
  });
  d["animations"] = A({O({{"samplers", A({sampler(times, moves, "LINEAR")})},
                          {"channels", A({channel(0, 1, "translation")})}})});
  d["scenes"] = A({O({{"nodes", {0}}})});
  const Model m = load_gltf(w.write(pathkd::test::temp_path("hierarchy.gltf")));
  Animator a(m, 0u);
  ASSERT_EQ(a.instance_count(), 1u);
  EXPECT_TRUE(a.rigid(0));
  a.evaluate(1);  // node 1 at (0, 0, 2)
  // World = T(10,0,0) * T(0,0,2) * Ry90 * T(1,0,0): point p -> (10 + pz, py, 2 - px) after T.
  // Vertex (1,0,0): + (1,0,0) = (2,0,0); Ry90 (2,0,0) = (0,0,-2); + (10,0,2) = (10, 0, 0).
  const pathkd::Transform& t = a.transform(0);
  auto apply = [&](double x, double y, double z, int row) {
    return t[row * 4] * x + t[row * 4 + 1] * y + t[row * 4 + 2] * z + t[row * 4 + 3];
  };
  EXPECT_NEAR(apply(1, 0, 0, 0), 10, 1e-5);
  EXPECT_NEAR(apply(1, 0, 0, 1), 0, 1e-5);
  EXPECT_NEAR(apply(1, 0, 0, 2), 0, 1e-5);
  EXPECT_NEAR(apply(0, 1, 0, 1), 1, 1e-5);
  // The rigid positions are the mesh's own.
  EXPECT_EQ(a.positions(0)[3], 1.0f);
}

TEST(GeneratedMorph, DefaultNodeAndAnimatedWeights) {
  GltfWriter w;
  const int pos = w.add_floats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3");
  const int t0 = w.add_floats({0, 0, 1, 0, 0, 1, 0, 0, 1}, "VEC3");  // +z for all
  const int t1 = w.add_floats({2, 0, 0, 0, 0, 0, 0, 0, 0}, "VEC3");  // vertex 0 + 2x
  const int times = w.add_floats({0, 1}, "SCALAR");
  const int weights = w.add_floats({0, 0, 1, 0.5f}, "SCALAR");
  json& d = w.doc();
  const json prim = O({{"attributes", O({{"POSITION", pos}})},
                       {"targets", A({O({{"POSITION", t0}}), O({{"POSITION", t1}})})}});
  d["meshes"] = A({O({{"primitives", A({prim})}, {"weights", {0.5, 0}}})});
  d["nodes"] =
      A({O({{"mesh", 0}}), O({{"mesh", 0}, {"weights", {0, 1}}, {"translation", {0, 5, 0}}})});
  d["animations"] = A({O({{"samplers", A({sampler(times, weights, "LINEAR")})},
                          {"channels", A({channel(0, 0, "weights")})}})});
  d["scenes"] = A({O({{"nodes", {0, 1}}})});
  const Model m = load_gltf(w.write(pathkd::test::temp_path("morph.gltf")));
  // The rest pose: mesh default weights (0.5, 0) on node 0, node weights (0, 1) on node 1.
  Animator rest(m, std::nullopt);
  EXPECT_TRUE(rest.rigid(0));
  EXPECT_NEAR(rest.positions(0)[2], 0.5, 1e-6);
  EXPECT_NEAR(rest.positions(1)[0], 2.0, 1e-6);
  EXPECT_NEAR(rest.positions(1)[2], 0.0, 1e-6);
  // The clip animates node 0's weights: deformed; node 1 stays rigid.
  Animator a(m, 0u);
  EXPECT_FALSE(a.rigid(0));
  EXPECT_TRUE(a.rigid(1));
  a.evaluate(0.5);  // weights (0.5, 0.25)
  expect_vertex(a, 0, 0, 0.5, 0, 0.5);
  expect_vertex(a, 0, 1, 1, 0, 0.5);
  a.evaluate(1);  // weights (1, 0.5)
  expect_vertex(a, 0, 0, 1, 0, 1);
  EXPECT_NEAR(a.morph_weights(0)[1], 0.5, 1e-9);
}

// Each instance's motion: deforming when skinned or its morph weights are animated, rigid
// when only node transforms (its own or an ancestor's) move it, static when the clip moves
// nothing of it; mesh_data() carries the motion to the server.
TEST(GeneratedMotion, DeformingRigidAndStaticInstances) {
  GltfWriter w;
  const int pos = w.add_floats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3");
  const int target = w.add_floats({0, 0, 1, 0, 0, 1, 0, 0, 1}, "VEC3");
  const int times = w.add_floats({0, 1}, "SCALAR");
  const int moves = w.add_floats({0, 0, 0, 0, 3, 0}, "VEC3");
  const int weights = w.add_floats({0, 1}, "SCALAR");
  json& d = w.doc();
  const json plain = O({{"attributes", O({{"POSITION", pos}})}});
  const json morphed =
      O({{"attributes", O({{"POSITION", pos}})}, {"targets", A({O({{"POSITION", target}})})}});
  d["meshes"] = A(
      {O({{"primitives", A({plain})}}), O({{"primitives", A({morphed})}, {"weights", A({0.5})}})});
  // 0: mesh 0, nothing animates it (static). 1: animated translation, no mesh; its child
  // 2 draws mesh 0 (rigid through its parent). 3: draws mesh 0 with its own animated
  // translation (rigid). 4: draws the morphed mesh 1, its weights animated (deforming).
  // 5: draws mesh 1, weights never animated (static, the default weights baked in).
  d["nodes"] = A({
      O({{"mesh", 0}, {"translation", {5, 0, 0}}}),
      O({{"children", {2}}}),
      O({{"mesh", 0}}),
      O({{"mesh", 0}}),
      O({{"mesh", 1}}),
      O({{"mesh", 1}, {"translation", {0, 0, -5}}}),
  });
  d["animations"] =
      A({O({{"name", "go"},
            {"samplers", A({sampler(times, moves, "LINEAR"), sampler(times, weights, "LINEAR")})},
            {"channels", A({channel(0, 1, "translation"), channel(0, 3, "translation"),
                            channel(1, 4, "weights")})}})});
  d["scenes"] = A({O({{"nodes", {0, 1, 3, 4, 5}}})});
  const Model m = load_gltf(w.write(pathkd::test::temp_path("motions.gltf")));
  ASSERT_EQ(m.instances.size(), 5u);
  Animator a(m, 0u);
  std::vector<pathkd::Motion> expected;
  for (const Instance& inst : m.instances) {
    switch (inst.node) {
      case 0:
      case 5:
        expected.push_back(pathkd::Motion::kStatic);
        break;
      case 2:
      case 3:
        expected.push_back(pathkd::Motion::kRigid);
        break;
      default:
        expected.push_back(pathkd::Motion::kDeforming);
    }
  }
  const auto meshes = a.mesh_data();
  ASSERT_EQ(meshes.size(), 5u);
  for (size_t i = 0; i < 5; ++i) {
    SCOPED_TRACE("instance " + std::to_string(i) + ", node " + std::to_string(m.instances[i].node));
    EXPECT_EQ(a.motion(i), expected[i]);
    EXPECT_EQ(meshes[i].motion, expected[i]);
    EXPECT_EQ(meshes[i].instance_of, pathkd::kNotInstance);
    // rigid() stays what it was: the vertices never change.
    EXPECT_EQ(a.rigid(i), expected[i] != pathkd::Motion::kDeforming);
  }
  // A static instance's transform is the same at every time; a rigid one's moves.
  for (size_t i = 0; i < 5; ++i) {
    if (expected[i] == pathkd::Motion::kDeforming) continue;
    a.evaluate(0);
    const pathkd::Transform before = a.transform(i);
    a.evaluate(1);
    EXPECT_EQ(before == a.transform(i), expected[i] == pathkd::Motion::kStatic) << "instance " << i;
  }
  // Without a clip nothing moves: every unskinned instance is static.
  Animator rest(m, std::nullopt);
  for (size_t i = 0; i < 5; ++i) EXPECT_EQ(rest.motion(i), pathkd::Motion::kStatic) << i;
}

// Repeated rigid drawings of one mesh become instances of the first (mesh_data(true)), unless
// their baked morph weights differ; a moving node whose scale reaches zero on an axis keeps
// its mesh deforming (it cannot be traced in its own space).
TEST(GeneratedMotion, InstancesOfRepeatedMeshesAndVanishingScales) {
  GltfWriter w;
  const int pos = w.add_floats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3");
  const int target = w.add_floats({0, 0, 1, 0, 0, 1, 0, 0, 1}, "VEC3");
  const int times = w.add_floats({0, 1}, "SCALAR");
  const int moves = w.add_floats({0, 0, 0, 0, 3, 0}, "VEC3");
  const int squash = w.add_floats({1, 1, 1, 1, 0, 1}, "VEC3");
  json& d = w.doc();
  const json plain = O({{"attributes", O({{"POSITION", pos}})}});
  const json morphed =
      O({{"attributes", O({{"POSITION", pos}})}, {"targets", A({O({{"POSITION", target}})})}});
  d["meshes"] = A({O({{"primitives", A({plain})}}), O({{"primitives", A({morphed})}})});
  // 0, 1, 2 draw mesh 0 (1 moved); 3 and 4 draw mesh 1 with other weights, 5 with 3's;
  // 6 draws mesh 0 squashed flat at t = 1.
  d["nodes"] = A({
      O({{"mesh", 0}}),
      O({{"mesh", 0}, {"translation", {2, 0, 0}}}),
      O({{"mesh", 0}, {"translation", {4, 0, 0}}}),
      O({{"mesh", 1}, {"weights", A({0.5})}}),
      O({{"mesh", 1}, {"weights", A({0.25})}}),
      O({{"mesh", 1}, {"weights", A({0.5})}}),
      O({{"mesh", 0}, {"translation", {0, 4, 0}}}),
  });
  d["animations"] =
      A({O({{"samplers", A({sampler(times, moves, "LINEAR"), sampler(times, squash, "LINEAR")})},
            {"channels", A({channel(0, 1, "translation"), channel(1, 6, "scale")})}})});
  d["scenes"] = A({O({{"nodes", {0, 1, 2, 3, 4, 5, 6}}})});
  const Model m = load_gltf(w.write(pathkd::test::temp_path("instances.gltf")));
  ASSERT_EQ(m.instances.size(), 7u);
  for (uint32_t i = 0; i < 7; ++i) ASSERT_EQ(m.instances[i].node, i);
  Animator a(m, 0u);
  EXPECT_EQ(a.motion(1), pathkd::Motion::kRigid);
  EXPECT_EQ(a.motion(6), pathkd::Motion::kDeforming);  // its scale reaches y = 0
  const auto separate = a.mesh_data();
  const auto shared = a.mesh_data(true);
  ASSERT_EQ(shared.size(), 7u);
  const int32_t expected[] = {-1, 0, 0, -1, -1, 3, -1};
  for (size_t i = 0; i < 7; ++i) {
    SCOPED_TRACE("instance " + std::to_string(i));
    EXPECT_EQ(separate[i].instance_of, pathkd::kNotInstance);
    EXPECT_EQ(shared[i].instance_of, expected[i]);
    EXPECT_EQ(shared[i].motion, separate[i].motion);
    EXPECT_EQ(shared[i].transform, separate[i].transform);
    if (expected[i] >= 0) {
      EXPECT_TRUE(shared[i].positions.empty());
      EXPECT_TRUE(shared[i].indices.empty());
      EXPECT_EQ(separate[i].positions, separate[size_t(expected[i])].positions);
    } else {
      EXPECT_EQ(shared[i].positions, separate[i].positions);
    }
  }
}

TEST(GeneratedMorph, SparseTargetsReplaceOnlyTheirElements) {
  GltfWriter w;
  const int pos = w.add_floats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3");
  const int iview = w.add_view({2, 0});  // ushort index 2
  std::vector<uint8_t> vals(12);
  const float v[3] = {0, 0, 3};
  std::memcpy(vals.data(), v, 12);
  const int vview = w.add_view(vals);
  json& d = w.doc();
  d["accessors"].push_back(
      O({{"componentType", 5126},
         {"count", 3},
         {"type", "VEC3"},
         {"sparse", O({{"count", 1},
                       {"indices", O({{"bufferView", iview}, {"componentType", 5123}})},
                       {"values", O({{"bufferView", vview}})}})}}));
  const int target = static_cast<int>(d["accessors"].size()) - 1;
  d["meshes"] = A({O({{"primitives", A({O({{"attributes", O({{"POSITION", pos}})},
                                           {"targets", A({O({{"POSITION", target}})})}})})},
                      {"weights", {1}}})});
  d["nodes"] = A({O({{"mesh", 0}})});
  d["scenes"] = A({O({{"nodes", {0}}})});
  const Model m = load_gltf(w.write(pathkd::test::temp_path("sparse.gltf")));
  Animator a(m, std::nullopt);
  expect_vertex(a, 0, 0, 0, 0, 0);
  expect_vertex(a, 0, 2, 0, 1, 3);
}

TEST(GeneratedTopology, StripsFansListsAndNonIndexed) {
  GltfWriter w;
  const int pos = w.add_floats({0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0, 0, 2, 0}, "VEC3");
  const int order = w.add_uints({0, 1, 2, 3, 4}, "SCALAR", 5125);
  json& d = w.doc();
  const json attributes = O({{"POSITION", pos}});
  d["meshes"] =
      A({O({{"primitives",
             A({
                 O({{"attributes", attributes}, {"indices", order}, {"mode", 5}}),  // strip
                 O({{"attributes", attributes}, {"mode", 6}}),  // fan, no indices
                 O({{"attributes", attributes}, {"mode", 1}}),  // lines: skipped
                 O({{"attributes", attributes}, {"indices", order}, {"mode", 4}}),  // 5: bad
             })}})});
  d["nodes"] = A({O({{"mesh", 0}})});
  d["scenes"] = A({O({{"nodes", {0}}})});
  // A TRIANGLES primitive whose count is not a multiple of 3 is refused.
  try {
    load_gltf(w.write(pathkd::test::temp_path("topology_bad.gltf")));
    FAIL() << "5 TRIANGLES indices were accepted";
  } catch (const pathkd::Error& e) {
    EXPECT_NE(std::string(e.what()).find("not a multiple of 3"), std::string::npos) << e.what();
  }
  d["meshes"][0]["primitives"].erase(3);
  const Model m = load_gltf(w.write(pathkd::test::temp_path("topology.gltf")));
  ASSERT_EQ(m.meshes.size(), 1u);
  // Strip 0..4: (0,1,2) (1,3,2) (2,3,4); fan: (1,2,0) (2,3,0) (3,4,0), offset by 5 vertices.
  const std::vector<uint32_t> expected = {0, 1, 2, 1, 3, 2, 2, 3, 4, 6, 7, 5, 7, 8, 5, 8, 9, 5};
  EXPECT_EQ(m.meshes[0].indices, expected);
  EXPECT_EQ(m.meshes[0].vertex_count(), 10u);
  ASSERT_EQ(m.warnings.size(), 1u);
  EXPECT_NE(m.warnings[0].find("lines"), std::string::npos) << m.warnings[0];
}

namespace {

// A valid one-triangle file, then `edit` breaks it; loading must throw an
// Error whose message contains `expected`.
void expect_refused(const std::string& name, const std::function<void(GltfWriter&)>& edit,
                    const std::string& expected) {
  GltfWriter w;
  const int pos = w.add_floats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3");
  const int idx = w.add_uints({0, 1, 2}, "SCALAR", 5125);
  const int times = w.add_floats({0, 1}, "SCALAR");
  const int moves = w.add_floats({0, 0, 0, 1, 0, 0}, "VEC3");
  json& d = w.doc();
  d["meshes"] =
      A({O({{"primitives", A({O({{"attributes", O({{"POSITION", pos}})}, {"indices", idx}})})}})});
  d["nodes"] = A({O({{"mesh", 0}})});
  d["scenes"] = A({O({{"nodes", {0}}})});
  d["animations"] = A({O({{"samplers", A({sampler(times, moves, "LINEAR")})},
                          {"channels", A({channel(0, 0, "translation")})}})});
  edit(w);
  const std::string path = w.write(pathkd::test::temp_path(name + ".gltf"));
  try {
    load_gltf(path);
    ADD_FAILURE() << name << ": loaded";
  } catch (const pathkd::Error& e) {
    EXPECT_NE(std::string(e.what()).find(expected), std::string::npos)
        << name << ": message \"" << e.what() << "\" lacks \"" << expected << "\"";
  }
}

}  // namespace

TEST(GeneratedErrors, MalformedFilesAreRefusedWithTheirProblemNamed) {
  expect_refused(
      "index",
      [](GltfWriter& w) {
        w.doc()["meshes"][0]["primitives"][0]["indices"] = w.add_uints({0, 1, 7}, "SCALAR", 5125);
      },
      "index 2 = 7 is out of range");
  expect_refused(
      "cycle",
      [](GltfWriter& w) {
        w.doc()["nodes"] = A({O({{"mesh", 0}}), O({{"children", {2}}}), O({{"children", {1}}})});
      },
      "cycle");
  expect_refused(
      "two_parents",
      [](GltfWriter& w) {
        w.doc()["nodes"] =
            A({O({{"mesh", 0}, {"children", {2}}}), O({{"children", {2}}}), json::object()});
        w.doc()["scenes"][0]["nodes"] = {0, 1};
      },
      "two parents");
  expect_refused(
      "nan",
      [](GltfWriter& w) {
        w.doc()["meshes"][0]["primitives"][0]["attributes"]["POSITION"] =
            w.add_floats({0, 0, 0, NAN, 0, 0, 0, 1, 0}, "VEC3");
      },
      "element 1 component 0 is not finite");
  expect_refused(
      "times",
      [](GltfWriter& w) {
        w.doc()["animations"][0]["samplers"][0]["input"] = w.add_floats({1, 0}, "SCALAR");
      },
      "keyframe times decrease");
  expect_refused(
      "outputs",
      [](GltfWriter& w) {
        w.doc()["animations"][0]["samplers"][0]["output"] = w.add_floats({0, 0, 0}, "VEC3");
      },
      "output values do not fit");
  expect_refused(
      "interpolation",
      [](GltfWriter& w) { w.doc()["animations"][0]["samplers"][0]["interpolation"] = "BEZIER"; },
      "\"BEZIER\" is not STEP, LINEAR or CUBICSPLINE");
  expect_refused(
      "range", [](GltfWriter& w) { w.doc()["accessors"][0]["count"] = 4; },
      "need 48 bytes but bufferView 0 has 36");
  expect_refused(
      "view", [](GltfWriter& w) { w.doc()["accessors"][0]["bufferView"] = 99; }, "bufferView 99");
  expect_refused(
      "mesh", [](GltfWriter& w) { w.doc()["nodes"][0]["mesh"] = 3; },
      "mesh 3, which does not exist");
  expect_refused(
      "matrix_animated",
      [](GltfWriter& w) {
        w.doc()["nodes"][0]["matrix"] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
      },
      "which has a matrix");
  expect_refused(
      "weights",
      [](GltfWriter& w) {
        w.doc()["animations"][0]["channels"][0]["target"]["path"] = "weights";
        w.doc()["animations"][0]["samplers"][0]["output"] = w.add_floats({0, 1}, "SCALAR");
      },
      "no morph targets");
  expect_refused(
      "joint",
      [](GltfWriter& w) {
        auto& prim = w.doc()["meshes"][0]["primitives"][0];
        prim["attributes"]["JOINTS_0"] =
            w.add_uints({0, 0, 0, 0, 5, 0, 0, 0, 0, 0, 0, 0}, "VEC4", 5121);
        prim["attributes"]["WEIGHTS_0"] =
            w.add_floats({1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0}, "VEC4");
        w.doc()["nodes"].push_back(json::object());
        w.doc()["nodes"][0]["skin"] = 0;
        w.doc()["skins"] = A({O({{"joints", {1}}})});
        w.doc()["scenes"][0]["nodes"] = {0, 1};
      },
      "vertex 1 names joint 5 but skin 0 has 1");
  expect_refused(
      "draco",
      [](GltfWriter& w) { w.doc()["extensionsRequired"] = A({"KHR_draco_mesh_compression"}); },
      "KHR_draco_mesh_compression");
  expect_refused(
      "unknown_extension",
      [](GltfWriter& w) { w.doc()["extensionsRequired"] = A({"EXT_future_geometry"}); },
      "requires extension EXT_future_geometry");
  expect_refused(
      "type", [](GltfWriter& w) { w.doc()["accessors"][0]["type"] = "VEC2"; },
      "type is VEC2, expected VEC3");
}

TEST(GeneratedErrors, AppearanceExtensionsMayBeRequired) {
  // Required extensions that change only materials or textures are ignored, as
  // textures are; the triangles load.
  GltfWriter w;
  const int pos = w.add_floats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3");
  json& d = w.doc();
  d["meshes"] = A({O({{"primitives", A({O({{"attributes", O({{"POSITION", pos}})}})})}})});
  d["nodes"] = A({O({{"mesh", 0}})});
  d["scenes"] = A({O({{"nodes", {0}}})});
  d["extensionsUsed"] = A({"KHR_materials_clearcoat", "KHR_texture_transform"});
  d["extensionsRequired"] = A({"KHR_materials_clearcoat", "KHR_texture_transform"});
  EXPECT_EQ(load_gltf(w.write(pathkd::test::temp_path("appearance.gltf"))).triangle_count(), 1u);
}

TEST(GeneratedErrors, UnreadableFilesAreIoErrors) {
  try {
    load_gltf("/nonexistent/pathkd/file.gltf");
    FAIL();
  } catch (const pathkd::Error& e) {
    EXPECT_EQ(e.code(), pathkd::ErrorCode::kIoError);
  }
  const std::string garbage = pathkd::test::temp_path("garbage.glb");
  const std::string bytes("glTF\x02\0\0\0 garbage", 16);
  std::ofstream(garbage, std::ios::binary)
      .write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  try {
    load_gltf(garbage);
    FAIL();
  } catch (const pathkd::Error& e) {
    EXPECT_EQ(e.code(), pathkd::ErrorCode::kParseError);
    EXPECT_NE(std::string(e.what()).find("binary (.glb)"), std::string::npos) << e.what();
  }
}

TEST(GeneratedLimits, DeepHierarchiesLoadInLinearTime) {
  // A chain of 200,000 nodes: a cycle check that walks up from every node would
  // take 2e10 steps.
  GltfWriter w;
  const int pos = w.add_floats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3");
  json& d = w.doc();
  d["meshes"] = A({O({{"primitives", A({O({{"attributes", O({{"POSITION", pos}})}})})}})});
  json nodes = json::array();
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    json node = O({{"translation", {0, 0.001, 0}}});
    if (i + 1 < n)
      node["children"] = A({i + 1});
    else
      node["mesh"] = 0;
    nodes.push_back(node);
  }
  d["nodes"] = nodes;
  d["scenes"] = A({O({{"nodes", {0}}})});
  const auto start = std::chrono::steady_clock::now();
  const Model m = load_gltf(w.write(pathkd::test::temp_path("chain.gltf")));
  Animator a(m, std::nullopt);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 20.0);
  ASSERT_EQ(a.instance_count(), 1u);
  EXPECT_NEAR(a.transform(0)[7], 0.001 * n, 1e-2);  // translations add up the chain
}

TEST(GeneratedLimits, AliasedMorphTargetsCannotExhaustMemory) {
  // 2,000 targets all naming one accessor: small file, huge expansion.
  GltfWriter w;
  std::vector<float> big(3 * 100000, 0.0f);
  const int pos = w.add_floats(big, "VEC3");
  json& d = w.doc();
  json targets = json::array();
  for (int t = 0; t < 2000; ++t) targets.push_back(O({{"POSITION", pos}}));
  d["meshes"] = A({O(
      {{"primitives", A({O({{"attributes", O({{"POSITION", pos}})}, {"targets", targets}})})}})});
  d["nodes"] = A({O({{"mesh", 0}})});
  d["scenes"] = A({O({{"nodes", {0}}})});
  try {
    load_gltf(w.write(pathkd::test::temp_path("aliased.gltf")));
    FAIL() << "2,000 aliased targets were accepted";
  } catch (const pathkd::Error& e) {
    EXPECT_NE(std::string(e.what()).find("limit"), std::string::npos) << e.what();
  }
}
