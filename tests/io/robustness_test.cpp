// Inputs no format reader expects: missing files, unknown extensions, empty
// files, random garbage, and valid files truncated or with flipped bytes. Each
// must load or raise pathkd::Error; nothing may crash or throw anything else.
#include <gtest/gtest.h>

#include <random>

#include "pathkd/mesh_io.hpp"
#include "test_files.hpp"

namespace pathkd::test {
namespace {

TEST(MeshIo, MissingFileIsAnIoError) {
  TempDir dir;
  for (const char* name :
       {"absent.obj", "absent.ply", "absent.ply.gz", "absent.off", "absent.gltf", "absent.glb"}) {
    const std::string path = dir.path(name);
    expect_error([&] { load_mesh(path); }, ErrorCode::kIoError, {path, "cannot open"});
  }
}

TEST(MeshIo, DirectoryIsAnIoError) {
  TempDir dir;
  const std::string path = dir.path("folder.obj");
  std::filesystem::create_directory(path);
  expect_error([&] { load_mesh(path); }, ErrorCode::kIoError, {path});
}

TEST(MeshIo, UnknownExtensionIsAParseError) {
  expect_error([] { load_mesh("mesh.stl"); }, ErrorCode::kParseError,
               {"mesh.stl", "unknown mesh format"});
  EXPECT_EQ(mesh_format_from_path("A/B.PLY.GZ"), MeshFormat::kPly);
  EXPECT_EQ(mesh_format_from_path("x.GLB"), MeshFormat::kGlb);
}

TEST(MeshIo, EmptyFiles) {
  TempDir dir;
  // An empty OBJ is an empty mesh (OBJ has no header to miss); the others need one.
  write_file(dir.path("empty.obj"), "");
  EXPECT_TRUE(load_mesh(dir.path("empty.obj")).indices.empty());
  for (const char* name : {"empty.ply", "empty.off", "empty.gltf", "empty.glb"}) {
    write_file(dir.path(name), "");
    expect_error([&] { load_mesh(dir.path(name)); }, ErrorCode::kParseError, {name});
  }
}

// Seeds are printed on failure so that a crash-free but wrong case reproduces.
std::string mutate(const std::string& bytes, std::mt19937& rng) {
  std::string out = bytes;
  switch (rng() % 3) {
    case 0:
      out.resize(rng() % (out.size() + 1));
      break;
    case 1:
      for (int k = 0; k < 4 && !out.empty(); ++k) out[rng() % out.size()] ^= char(1 + rng() % 255);
      break;
    default:
      for (int k = 0; k < 16; ++k) out.insert(out.begin() + rng() % (out.size() + 1), char(rng()));
  }
  return out;
}

TEST(MeshIo, MutatedFilesLoadOrRaiseTypedErrors) {
  const std::string ply_header =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\n"
      "end_header\n";
  std::string ply = ply_header;
  for (float c : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) append(ply, c);
  append(ply, uint8_t(3));
  for (int32_t i : {0, 1, 2}) append(ply, i);
  const std::vector<std::pair<std::string, std::string>> seeds = {
      {"m.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3 4\nf -1 -2 -3\n"},
      {"m.ply", ply},
      {"m.ply.gz", gzip(ply)},
      {"m.off", "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n"},
      {"m.gltf",
       R"({"asset":{"version":"2.0"},"buffers":[{"byteLength":12,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAIA/"}],)"
       R"("bufferViews":[{"buffer":0,"byteLength":12}],"accessors":[{"bufferView":0,"componentType":5126,"count":1,"type":"VEC3"}],)"
       R"("meshes":[{"primitives":[{"attributes":{"POSITION":0},"mode":6}]}],"nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}]})"},
  };
  TempDir dir;
  const uint32_t base_seed = 20261214;
  for (uint32_t round = 0; round < 300; ++round) {
    const uint32_t seed = base_seed + round;
    std::mt19937 rng(seed);
    for (const auto& [name, bytes] : seeds) {
      const std::string path = dir.path(name);
      write_file(path, mutate(bytes, rng));
      try {
        const MeshData mesh = load_mesh(path);
        const size_t vertex_count = mesh.positions.size() / 3;
        ASSERT_EQ(mesh.indices.size() % 3, 0u) << "seed " << seed << " " << name;
        for (uint32_t index : mesh.indices) {
          ASSERT_LT(index, vertex_count) << "seed " << seed << " " << name;
        }
      } catch (const Error& e) {
        const auto code = e.code();
        EXPECT_TRUE(code == ErrorCode::kParseError || code == ErrorCode::kIoError)
            << "seed " << seed << " " << name << ": " << e.what();
      } catch (const std::exception& e) {
        ADD_FAILURE() << "seed " << seed << " " << name << ": untyped exception " << e.what();
      }
    }
  }
}

}  // namespace
}  // namespace pathkd::test
