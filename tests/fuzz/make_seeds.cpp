// Writes the seed corpora of the fuzz targets (tests/fuzz/corpus/<target>/): small
// valid messages and mesh files made here, none copied from elsewhere. Run once
// after a format changes and commit the output:
//   build/tests/fuzz/pathkd_fuzz_make_seeds tests/fuzz/corpus
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "gltf_writer.hpp"
#include "pathkd/client/requests.hpp"
#include "reply_builder.hpp"

namespace {

namespace fs = std::filesystem;
using namespace pathkd;
using nlohmann::json;
using pathkd::test::A;
using pathkd::test::O;

void write(const fs::path& path, const std::string& bytes) {
  fs::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << bytes;
}

template <class Buffer>
std::string bytes_of(const Buffer& b) {
  return std::string(reinterpret_cast<const char*>(b.data()), b.size());
}

// A unit cube: 8 vertices, 12 triangles.
MeshData cube() {
  MeshData m;
  for (int i = 0; i < 8; ++i) {
    m.positions.insert(m.positions.end(), {float(i & 1), float(i >> 1 & 1), float(i >> 2 & 1)});
  }
  m.indices = {0, 1, 3, 0, 3, 2, 4, 6, 7, 4, 7, 5, 0, 4, 5, 0, 5, 1,
               2, 3, 7, 2, 7, 6, 0, 2, 6, 0, 6, 4, 1, 5, 7, 1, 7, 3};
  return m;
}

void messages(const fs::path& dir) {
  // Each seed: one byte choosing the fuzzer's chunk size, then the stream.
  auto seed = [&](const std::string& name, const std::string& stream) {
    write(dir / (name + ".bin"), std::string(1, char(7)) + stream);
  };
  std::vector<MeshData> meshes = {cube(), cube()};
  meshes[1].transform = {1, 0, 0, 2, 0, 1, 0, 0, 0, 0, 1, 0};
  client::FrameUpdate update;
  std::vector<float> moved = meshes[0].positions;
  for (float& p : moved) p *= 1.5f;
  update.positions.push_back({0, moved});
  update.transforms.push_back({1, {1, 0, 0, 3, 0, 1, 0, 0, 0, 0, 1, 0}});
  std::vector<Ray> rays(4);
  for (int i = 0; i < 4; ++i) rays[i] = {{0.5f, 0.5f, -2}, 0, {0.1f * i, 0, 1}, INFINITY};
  const std::string hello = bytes_of(client::encode_hello(1, "seed", "token"));
  const std::string create = bytes_of(client::encode_create_scene(2, meshes, 0));
  const std::string frame = bytes_of(client::encode_update_frame(3, 1, 1, update));
  const std::string trace = bytes_of(client::encode_trace(4, 1, rays, TraceMode::kClosest, 1));
  const std::string any = bytes_of(client::encode_trace(5, 1, rays, TraceMode::kAny));
  seed("hello", hello);
  seed("create_scene", create);
  seed("update_frame", frame);
  seed("trace_closest", trace);
  seed("trace_any", any);
  seed("stats", bytes_of(client::encode_stats(6)));
  seed("drop_scene", bytes_of(client::encode_drop_scene(7, 1)));
  seed("session", hello + create + frame + trace + any);
  // A two-level scene: a static cube, a rigid one and a rigid instance of it; an update
  // moving the instance, and one the motions refuse (positions for the rigid cube).
  std::vector<MeshData> two_level = {cube(), cube(), MeshData{}};
  two_level[0].motion = Motion::kStatic;
  two_level[1].motion = Motion::kRigid;
  two_level[2].motion = Motion::kRigid;
  two_level[2].instance_of = 1;
  two_level[2].transform = {0, -1, 0, 2, 1, 0, 0, 0, 0, 0, 1, 0};
  client::FrameUpdate moves;
  moves.transforms.push_back({2, {1, 0, 0, 3, 0, 1, 0, 0, 0, 0, 1, 0}});
  client::FrameUpdate refused;
  refused.positions.push_back({1, moved});
  seed("create_scene_two_level", bytes_of(client::encode_create_scene(8, two_level, 0)));
  seed("update_frame_two_level", bytes_of(client::encode_update_frame(9, 1, 1, moves)) +
                                     bytes_of(client::encode_update_frame(10, 1, 2, refused)));
  // Replies, which the client library decodes.
  server::ServiceLimits limits;
  limits.max_memory_bytes = 1ull << 30;
  TreeStats stats;
  stats.triangles = 12;
  stats.code_bits[0] = stats.code_bits[1] = stats.code_bits[2] = 21;
  stats.rebuilt_triangles = 12;
  stats.instances = 1;
  server::StatsSnapshot snapshot;
  snapshot.errors[2] = 3;
  seed("welcome", bytes_of(server::make_welcome(1, "seed device", limits)));
  seed("scene_created", bytes_of(server::make_scene_created(2, 1, 0, stats)));
  seed("frame_built", bytes_of(server::make_frame_built(3, 1, 1, 2.5, 0.5, stats)));
  seed("stats_reply", bytes_of(server::make_stats_reply(6, snapshot)));
  seed("error", bytes_of(server::make_error(4, {wire::ErrorCode::LimitExceeded, "seed", 7})));
}

void obj(const fs::path& dir) {
  write(dir / "cube.obj",
        "# a cube\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
        "vt 0 0\nvn 0 0 1\nf 1 2 3 4\nf 5/1 6/1 7/1 8/1\nf 1//1 2//1 6//1 5//1\n"
        "f -5 -6 -2 -1\no part\ng group\nf 1 4 8\nf 2 3 7 6\n");
  write(dir / "triangle.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
}

void ply(const fs::path& dir) {
  const MeshData m = cube();
  std::string ascii =
      "ply\nformat ascii 1.0\ncomment seed\nelement vertex 8\nproperty float x\n"
      "property float y\nproperty float z\nelement face 12\n"
      "property list uchar int vertex_indices\nend_header\n";
  for (size_t v = 0; v < 8; ++v) {
    ascii += std::to_string(m.positions[3 * v]) + " " + std::to_string(m.positions[3 * v + 1]) +
             " " + std::to_string(m.positions[3 * v + 2]) + "\n";
  }
  for (size_t t = 0; t < 12; ++t) {
    ascii += "3 " + std::to_string(m.indices[3 * t]) + " " + std::to_string(m.indices[3 * t + 1]) +
             " " + std::to_string(m.indices[3 * t + 2]) + "\n";
  }
  write(dir / "cube_ascii.ply", ascii);
  for (bool big : {false, true}) {
    std::string bin = std::string("ply\nformat ") +
                      (big ? "binary_big_endian" : "binary_little_endian") +
                      " 1.0\nelement vertex 8\nproperty float x\nproperty float y\n"
                      "property float z\nproperty uchar red\nelement face 12\n"
                      "property list uchar uint vertex_indices\nend_header\n";
    auto put = [&](const void* p, size_t n) {
      std::string b(static_cast<const char*>(p), n);
      if (big) b = std::string(b.rbegin(), b.rend());
      bin += b;
    };
    for (size_t v = 0; v < 8; ++v) {
      for (int a = 0; a < 3; ++a) put(&m.positions[3 * v + a], 4);
      bin += char(200);
    }
    for (size_t t = 0; t < 12; ++t) {
      bin += char(3);
      for (int k = 0; k < 3; ++k) put(&m.indices[3 * t + k], 4);
    }
    write(dir / (big ? "cube_be.ply" : "cube_le.ply"), bin);
  }
}

void off(const fs::path& dir) {
  write(dir / "cube.off",
        "OFF\n# a cube\n8 6 12\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n"
        "4 0 1 2 3\n4 4 5 6 7\n4 0 1 5 4\n4 2 3 7 6\n4 0 3 7 4\n4 1 2 6 5\n");
  write(dir / "colored.off",
        "COFF\n3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n3 0 1 2\n");
}

// A quad mesh under a translated, animated node, and a two-joint skin.
std::string animated_gltf(const fs::path& path) {
  test::GltfWriter w;
  const int pos = w.add_floats({0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0}, "VEC3");
  const int idx = w.add_uints({0, 1, 2, 0, 2, 3}, "SCALAR", 5123);
  const int joints = w.add_uints({0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0}, "VEC4", 5121);
  const int weights = w.add_floats({1, 0, 0, 0, 1, 0, 0, 0, 0.5, 0.5, 0, 0, 1, 0, 0, 0}, "VEC4");
  const int ibm = w.add_floats({1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0,  0, 1,
                                1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -1, 0, 1},
                               "MAT4");
  const int times = w.add_floats({0, 0.5, 1}, "SCALAR");
  const int moves = w.add_floats({0, 0, 0, 1, 0, 0, 0, 2, 0}, "VEC3");
  const int rots = w.add_floats(
      {0, 0, 0, 1, 0, 0, 0.3826834f, 0.9238795f, 0, 0, 0.7071068f, 0.7071068f}, "VEC4");
  json& d = w.doc();
  const json plain = O({{"attributes", O({{"POSITION", pos}})}, {"indices", idx}});
  const json skinned =
      O({{"attributes", O({{"POSITION", pos}, {"JOINTS_0", joints}, {"WEIGHTS_0", weights}})},
         {"indices", idx}});
  d["meshes"] = A({O({{"primitives", A({plain})}}), O({{"primitives", A({skinned})}})});
  d["nodes"] = A({O({{"mesh", 0}, {"translation", A({2, 0, 0})}}), O({{"mesh", 1}, {"skin", 0}}),
                  O({{"children", A({3})}}), O({{"translation", A({0, 1, 0})}})});
  d["skins"] = A({O({{"joints", A({2, 3})}, {"inverseBindMatrices", ibm}})});
  d["animations"] =
      A({O({{"name", "move"},
            {"samplers", A({O({{"input", times}, {"output", moves}, {"interpolation", "LINEAR"}}),
                            O({{"input", times}, {"output", rots}, {"interpolation", "STEP"}})})},
            {"channels",
             A({O({{"sampler", 0}, {"target", O({{"node", 0}, {"path", "translation"}})}}),
                O({{"sampler", 1}, {"target", O({{"node", 3}, {"path", "rotation"}})}})})}})});
  d["scenes"] = A({O({{"nodes", A({0, 1, 2})}})});
  d["scene"] = 0;
  return w.write(path.string());
}

// The same JSON with its buffer in a GLB binary chunk.
std::string to_glb(const std::string& gltf_path) {
  std::ifstream in(gltf_path);
  json doc = json::parse(in);
  const std::string uri = doc["buffers"][0]["uri"];
  const std::string b64 = uri.substr(uri.find(',') + 1);
  std::string bin;
  uint32_t acc = 0;
  int bits = 0;
  for (char c : b64) {
    const char* table = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    const char* at = std::strchr(table, c);
    if (!at || c == '\0') continue;
    acc = acc << 6 | uint32_t(at - table);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      bin += char(acc >> bits & 0xFF);
    }
  }
  doc["buffers"][0].erase("uri");
  std::string text = doc.dump();
  while (text.size() % 4) text += ' ';
  while (bin.size() % 4) bin += '\0';
  std::string glb;
  auto u32 = [&](uint32_t v) {
    for (int i = 0; i < 4; ++i) glb += char(v >> (8 * i) & 0xFF);
  };
  glb += "glTF";
  u32(2);
  u32(uint32_t(12 + 8 + text.size() + 8 + bin.size()));
  u32(uint32_t(text.size()));
  glb += "JSON";
  glb += text;
  u32(uint32_t(bin.size()));
  glb += std::string("BIN\0", 4);
  glb += bin;
  return glb;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: pathkd_fuzz_make_seeds CORPUS_DIR\n";
    return 2;
  }
  const fs::path root = argv[1];
  messages(root / "message");
  obj(root / "obj");
  ply(root / "ply");
  off(root / "off");
  fs::create_directories(root / "gltf");
  fs::create_directories(root / "anim_gltf");
  const std::string gltf = animated_gltf(root / "gltf" / "animated.gltf");
  write(root / "gltf" / "animated.glb", to_glb(gltf));
  fs::copy_file(gltf, root / "anim_gltf" / "animated.gltf", fs::copy_options::overwrite_existing);
  write(root / "anim_gltf" / "animated.glb", to_glb(gltf));
  std::cout << "seeds written under " << root << "\n";
  return 0;
}
