// glTF 2.0 and GLB written by the test: node transforms, strips and fans,
// skipped line primitives, sparse accessors, and typed errors for broken files.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "pathkd/mesh_io.hpp"
#include "test_files.hpp"

namespace pathkd::test {
namespace {

using nlohmann::json;
using Tri = std::array<uint32_t, 3>;
using Vec = std::array<float, 3>;

constexpr int kFloat = 5126, kUint16 = 5123, kUint8 = 5121;

std::string base64(const std::string& bytes) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const uint32_t n = uint8_t(bytes[i]) << 16 | uint8_t(bytes[i + 1]) << 8 | uint8_t(bytes[i + 2]);
    for (int s = 18; s >= 0; s -= 6) out += kAlphabet[(n >> s) & 63];
  }
  if (i + 1 == bytes.size()) {
    const uint32_t n = uint8_t(bytes[i]) << 16;
    out += kAlphabet[(n >> 18) & 63];
    out += kAlphabet[(n >> 12) & 63];
    out += "==";
  } else if (i + 2 == bytes.size()) {
    const uint32_t n = uint8_t(bytes[i]) << 16 | uint8_t(bytes[i + 1]) << 8;
    out += kAlphabet[(n >> 18) & 63];
    out += kAlphabet[(n >> 12) & 63];
    out += kAlphabet[(n >> 6) & 63];
    out += '=';
  }
  return out;
}

// Assembles one binary buffer and the JSON that describes it.
class GltfBuilder {
 public:
  GltfBuilder() {
    doc_["asset"] = {{"version", "2.0"}};
    doc_["bufferViews"] = json::array();
    doc_["accessors"] = json::array();
  }

  int add_view(const std::string& bytes) {
    while (bin_.size() % 4) bin_.push_back('\0');
    doc_["bufferViews"].push_back(
        {{"buffer", 0}, {"byteOffset", bin_.size()}, {"byteLength", bytes.size()}});
    bin_ += bytes;
    return int(doc_["bufferViews"].size()) - 1;
  }
  int add_accessor(json accessor) {
    doc_["accessors"].push_back(std::move(accessor));
    return int(doc_["accessors"].size()) - 1;
  }
  int add_positions(const std::vector<Vec>& points) {
    std::string bytes;
    for (const Vec& p : points) {
      for (float c : p) append(bytes, c);
    }
    const int view = add_view(bytes);
    return add_accessor({{"bufferView", view},
                         {"componentType", kFloat},
                         {"count", points.size()},
                         {"type", "VEC3"}});
  }
  int add_indices_u16(const std::vector<uint16_t>& indices) {
    std::string bytes;
    for (uint16_t i : indices) append(bytes, i);
    const int view = add_view(bytes);
    return add_accessor({{"bufferView", view},
                         {"componentType", kUint16},
                         {"count", indices.size()},
                         {"type", "SCALAR"}});
  }

  json& doc() { return doc_; }

  /// The .gltf text with the buffer as a data URI.
  std::string gltf_embedded() {
    json d = doc_;
    d["buffers"] = json::array({{{"byteLength", bin_.size()},
                                 {"uri", "data:application/octet-stream;base64," + base64(bin_)}}});
    return d.dump();
  }
  /// The .gltf text naming `bin_name`; the buffer's bytes are bin().
  std::string gltf_external(const std::string& bin_name) {
    json d = doc_;
    d["buffers"] = json::array({{{"byteLength", bin_.size()}, {"uri", bin_name}}});
    return d.dump();
  }
  const std::string& bin() const { return bin_; }
  /// A GLB container: header, JSON chunk, BIN chunk (glTF 2.0, "GLB File Format Specification").
  std::string glb() {
    json d = doc_;
    std::string bin = bin_;
    while (bin.size() % 4) bin.push_back('\0');
    d["buffers"] = json::array({{{"byteLength", bin_.size()}}});
    std::string text = d.dump();
    while (text.size() % 4) text.push_back(' ');
    std::string out;
    append(out, uint32_t(0x46546C67));  // "glTF"
    append(out, uint32_t(2));
    append(out, uint32_t(12 + 8 + text.size() + 8 + bin.size()));
    append(out, uint32_t(text.size()));
    append(out, uint32_t(0x4E4F534A));  // "JSON"
    out += text;
    append(out, uint32_t(bin.size()));
    append(out, uint32_t(0x004E4942));  // "BIN\0"
    out += bin;
    return out;
  }

 private:
  json doc_;
  std::string bin_;
};

// A quad (indexed triangles), a strip of 4, a fan of 5 and a line primitive,
// on a node scaled by 2 under a node translated by (10, 0, 0).
GltfBuilder scene_builder() {
  GltfBuilder b;
  const int quad = b.add_positions({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}});
  const int quad_indices = b.add_indices_u16({0, 1, 2, 0, 2, 3});
  const int strip = b.add_positions({{0, 0, 1}, {1, 0, 1}, {0, 1, 1}, {1, 1, 1}});
  const int fan = b.add_positions({{0, 0, 2}, {1, 0, 2}, {1, 1, 2}, {0, 1, 2}, {-1, 1, 2}});
  b.doc()["meshes"] = json::array(
      {{{"primitives", json::array({
                           {{"attributes", {{"POSITION", quad}}}, {"indices", quad_indices}},
                           {{"attributes", {{"POSITION", strip}}}, {"mode", 5}},
                           {{"attributes", {{"POSITION", fan}}}, {"mode", 6}},
                           {{"attributes", {{"POSITION", quad}}}, {"mode", 1}},
                       })}}});
  b.doc()["nodes"] = json::array(
      {{{"translation", {10, 0, 0}}, {"children", {1}}}, {{"scale", {2, 2, 2}}, {"mesh", 0}}});
  b.doc()["scenes"] = json::array({{{"nodes", {0}}}});
  b.doc()["scene"] = 0;
  return b;
}

void expect_scene(const LoadedMesh& loaded) {
  const MeshData& mesh = loaded.mesh;
  ASSERT_EQ(mesh.positions.size(), 3u * 13);
  ASSERT_EQ(mesh.indices.size(), 3u * 7);
  EXPECT_EQ(triangle(mesh, 0), (Tri{0, 1, 2}));
  EXPECT_EQ(triangle(mesh, 1), (Tri{0, 2, 3}));
  EXPECT_EQ(triangle(mesh, 2), (Tri{4, 5, 6}));
  EXPECT_EQ(triangle(mesh, 3), (Tri{6, 5, 7}));  // odd strip triangle keeps the winding
  EXPECT_EQ(triangle(mesh, 4), (Tri{8, 9, 10}));
  EXPECT_EQ(triangle(mesh, 5), (Tri{8, 10, 11}));
  EXPECT_EQ(triangle(mesh, 6), (Tri{8, 11, 12}));
  EXPECT_EQ(vertex(mesh, 1), (Vec{12, 0, 0}));
  EXPECT_EQ(vertex(mesh, 7), (Vec{12, 2, 2}));
  EXPECT_EQ(vertex(mesh, 12), (Vec{8, 2, 4}));
  EXPECT_EQ(loaded.info.faces, 3u);
  EXPECT_EQ(loaded.info.skipped_primitives, 1u);
  EXPECT_EQ(loaded.info.mesh_instances, 1u);
}

TEST(GltfReader, EmbeddedBufferStripsFansAndNodeTransforms) {
  TempDir dir;
  const std::string path = dir.path("scene.gltf");
  write_file(path, scene_builder().gltf_embedded());
  const LoadedMesh loaded = load_mesh_with_info(path);
  EXPECT_EQ(loaded.info.format, MeshFormat::kGltf);
  expect_scene(loaded);
}

TEST(GltfReader, ExternalBufferNextToTheFile) {
  TempDir dir;
  GltfBuilder b = scene_builder();
  write_file(dir.path("scene.bin"), b.bin());
  write_file(dir.path("scene.gltf"), b.gltf_external("scene.bin"));
  expect_scene(load_mesh_with_info(dir.path("scene.gltf")));
}

TEST(GltfReader, Glb) {
  TempDir dir;
  const std::string path = dir.path("scene.glb");
  write_file(path, scene_builder().glb());
  const LoadedMesh loaded = load_mesh_with_info(path);
  EXPECT_EQ(loaded.info.format, MeshFormat::kGlb);
  expect_scene(loaded);
}

// One indexed quad on one node with the given transform properties.
std::string quad_on_node(json node, json extra = json::object()) {
  GltfBuilder b;
  const int quad = b.add_positions({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}});
  const int indices = b.add_indices_u16({0, 1, 2, 0, 2, 3});
  b.doc()["meshes"] = json::array(
      {{{"primitives",
         json::array({{{"attributes", {{"POSITION", quad}}}, {"indices", indices}}})}}});
  node["mesh"] = 0;
  b.doc()["nodes"] = json::array({node});
  b.doc()["scenes"] = json::array({{{"nodes", {0}}}});
  b.doc().update(extra);
  return b.gltf_embedded();
}

void expect_near(const Vec& got, const Vec& want) {
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(got[i], want[i], 1e-6) << "component " << i;
}

TEST(GltfReader, RotationQuaternionAndMatrix) {
  TempDir dir;
  const double h = std::sqrt(0.5);
  write_file(dir.path("rot.gltf"),
             quad_on_node({{"rotation", {0, 0, h, h}}, {"translation", {0, 0, 3}}}));
  const MeshData rotated = load_mesh(dir.path("rot.gltf"));
  expect_near(vertex(rotated, 1), {0, 1, 3});  // 90 degrees about z, then translated
  expect_near(vertex(rotated, 2), {-1, 1, 3});

  // Column-major: the translation is entries 12..14.
  write_file(dir.path("mat.gltf"),
             quad_on_node({{"matrix", {0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 1, 0, 5, 6, 7, 1}}}));
  const MeshData matrixed = load_mesh(dir.path("mat.gltf"));
  expect_near(vertex(matrixed, 1), {5, 7, 7});
  expect_near(vertex(matrixed, 3), {4, 6, 7});
}

TEST(GltfReader, SkinnedNodeIgnoresItsOwnTransform) {
  TempDir dir;
  GltfBuilder b;
  const int quad = b.add_positions({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}});
  b.doc()["meshes"] = json::array(
      {{{"primitives", json::array({{{"attributes", {{"POSITION", quad}}}, {"mode", 6}}})}}});
  b.doc()["nodes"] = json::array(
      {{{"mesh", 0}, {"skin", 0}, {"translation", {5, 0, 0}}}, {{"translation", {0, 9, 0}}}});
  b.doc()["skins"] = json::array({{{"joints", {1}}}});
  b.doc()["scenes"] = json::array({{{"nodes", {0, 1}}}});
  write_file(dir.path("skin.gltf"), b.gltf_embedded());
  const MeshData mesh = load_mesh(dir.path("skin.gltf"));
  ASSERT_EQ(mesh.indices.size(), 6u);
  EXPECT_EQ(vertex(mesh, 2), (Vec{1, 1, 0}));
}

TEST(GltfReader, SparsePositionsWithoutABufferView) {
  TempDir dir;
  GltfBuilder b;
  std::string index_bytes(1, char(2));
  std::string value_bytes;
  for (float c : {7.0f, 8.0f, 9.0f}) append(value_bytes, c);
  const int index_view = b.add_view(index_bytes);
  const int value_view = b.add_view(value_bytes);
  const int sparse =
      b.add_accessor({{"componentType", kFloat},
                      {"count", 3},
                      {"type", "VEC3"},
                      {"sparse",
                       {{"count", 1},
                        {"indices", {{"bufferView", index_view}, {"componentType", kUint8}}},
                        {"values", {{"bufferView", value_view}}}}}});
  b.doc()["meshes"] =
      json::array({{{"primitives", json::array({{{"attributes", {{"POSITION", sparse}}}}})}}});
  b.doc()["nodes"] = json::array({{{"mesh", 0}}});
  b.doc()["scenes"] = json::array({{{"nodes", {0}}}});
  write_file(dir.path("sparse.gltf"), b.gltf_embedded());
  const MeshData mesh = load_mesh(dir.path("sparse.gltf"));
  ASSERT_EQ(mesh.positions.size(), 9u);
  EXPECT_EQ(vertex(mesh, 0), (Vec{0, 0, 0}));
  EXPECT_EQ(vertex(mesh, 2), (Vec{7, 8, 9}));
  EXPECT_EQ(triangle(mesh, 0), (Tri{0, 1, 2}));
}

void expect_gltf_error(const std::string& text, ErrorCode code,
                       const std::vector<std::string>& needles, const char* name = "bad.gltf") {
  TempDir dir;
  const std::string path = dir.path(name);
  write_file(path, text);
  std::vector<std::string> all = needles;
  all.push_back(path);
  expect_error([&] { load_mesh(path); }, code, all);
}

TEST(GltfMalformed, IndexOutOfRange) {
  GltfBuilder b;
  const int quad = b.add_positions({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}});
  const int indices = b.add_indices_u16({0, 1, 2, 0, 2, 9});
  b.doc()["meshes"] = json::array(
      {{{"primitives",
         json::array({{{"attributes", {{"POSITION", quad}}}, {"indices", indices}}})}}});
  b.doc()["nodes"] = json::array({{{"mesh", 0}}});
  b.doc()["scenes"] = json::array({{{"nodes", {0}}}});
  expect_gltf_error(b.gltf_embedded(), ErrorCode::kParseError,
                    {"mesh 0 primitive 0", "index 9", "out of range"});
}

TEST(GltfMalformed, AccessorBeyondItsBufferView) {
  GltfBuilder b = scene_builder();
  b.doc()["accessors"][0]["count"] = 100;
  expect_gltf_error(b.gltf_embedded(), ErrorCode::kParseError, {"accessor 0", "exceed"});
}

TEST(GltfMalformed, BufferViewBeyondItsBuffer) {
  GltfBuilder b = scene_builder();
  b.doc()["bufferViews"][3]["byteLength"] = 100000;
  expect_gltf_error(b.gltf_embedded(), ErrorCode::kParseError, {"buffer view 3"});
}

TEST(GltfMalformed, NodeCycle) {
  GltfBuilder b = scene_builder();
  b.doc()["nodes"][1]["children"] = {0};
  expect_gltf_error(b.gltf_embedded(), ErrorCode::kParseError, {"node 0", "not a tree"});
}

TEST(GltfMalformed, TrianglesNotAMultipleOfThree) {
  GltfBuilder b = scene_builder();
  b.doc()["accessors"][1]["count"] = 5;
  expect_gltf_error(b.gltf_embedded(), ErrorCode::kParseError, {"not a multiple of 3"});
}

TEST(GltfMalformed, UnsupportedRequiredExtension) {
  GltfBuilder b = scene_builder();
  b.doc()["extensionsUsed"] = {"KHR_draco_mesh_compression"};
  b.doc()["extensionsRequired"] = {"KHR_draco_mesh_compression"};
  expect_gltf_error(b.gltf_embedded(), ErrorCode::kParseError, {"KHR_draco_mesh_compression"});
}

TEST(GltfMalformed, MeshWithoutPrimitives) {
  GltfBuilder b = scene_builder();
  b.doc()["meshes"][0]["primitives"] = json::array();
  expect_gltf_error(b.gltf_embedded(), ErrorCode::kParseError, {"mesh 0", "no primitives"});
  // A mistyped "primitives" (an object) reads as none in tinygltf: still refused.
  b.doc()["meshes"][0]["primitives"] = json::object();
  expect_gltf_error(b.gltf_embedded(), ErrorCode::kParseError, {"mesh 0", "no primitives"});
}

TEST(GltfMalformed, DefaultSceneThatDoesNotExist) {
  GltfBuilder b = scene_builder();
  b.doc()["scene"] = 3;
  expect_gltf_error(b.gltf_embedded(), ErrorCode::kParseError, {"default scene 3"});
  b.doc().erase("scenes");
  b.doc()["scene"] = 0;
  expect_gltf_error(b.gltf_embedded(), ErrorCode::kParseError, {"default scene 0"});
}

TEST(GltfReader, WithoutScenesEveryRootNodeIsDrawn) {
  TempDir dir;
  GltfBuilder b = scene_builder();
  b.doc().erase("scenes");
  b.doc().erase("scene");
  write_file(dir.path("noscene.gltf"), b.gltf_embedded());
  expect_scene(load_mesh_with_info(dir.path("noscene.gltf")));
}

TEST(GltfMalformed, NotJson) {
  expect_gltf_error("{\"asset\": {\"version\": \"2.0\"", ErrorCode::kParseError, {});
  expect_gltf_error("\x01\x02garbage", ErrorCode::kParseError, {});
}

TEST(GltfMalformed, MissingExternalBufferIsAnIoError) {
  expect_gltf_error(scene_builder().gltf_external("nowhere.bin"), ErrorCode::kIoError,
                    {"nowhere.bin"});
}

TEST(GltfMalformed, TruncatedGlb) {
  const std::string glb = scene_builder().glb();
  for (size_t cut : {size_t{5}, size_t{20}, glb.size() / 2, glb.size() - 4}) {
    SCOPED_TRACE("cut at " + std::to_string(cut));
    expect_gltf_error(glb.substr(0, cut), ErrorCode::kParseError, {}, "bad.glb");
  }
}

}  // namespace
}  // namespace pathkd::test
