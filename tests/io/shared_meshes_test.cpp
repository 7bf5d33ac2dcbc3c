// Triangle counts of the third-party meshes in ../shared/data, as counted in
// its README. Skipped, with a message, where that folder is absent; the format
// tests beside this file do not depend on it.
#include <gtest/gtest.h>

#include <filesystem>

#include "pathkd/mesh_io.hpp"

namespace pathkd::test {
namespace {

struct SharedMesh {
  const char* label;
  const char* path;  // relative to PATHKD_SHARED_DATA
  size_t triangles;
  size_t vertices;
};

class SharedMeshes : public testing::TestWithParam<SharedMesh> {};

TEST_P(SharedMeshes, TriangleCountMatchesTheDataReadme) {
  const std::filesystem::path path = std::filesystem::path(PATHKD_SHARED_DATA) / GetParam().path;
  if (!std::filesystem::exists(path)) {
    GTEST_SKIP() << "shared mesh " << path
                 << " is absent (PATHKD_SHARED_DATA=" << PATHKD_SHARED_DATA
                 << "); this test needs ../shared/data";
  }
  const MeshData mesh = load_mesh(path.string());
  EXPECT_EQ(mesh.indices.size() / 3, GetParam().triangles);
  EXPECT_EQ(mesh.positions.size() / 3, GetParam().vertices);
  EXPECT_EQ(mesh.indices.size() % 3, 0u);
  const size_t vertex_count = mesh.positions.size() / 3;
  for (uint32_t index : mesh.indices) ASSERT_LT(index, vertex_count);
}

INSTANTIATE_TEST_SUITE_P(
    Data, SharedMeshes,
    testing::Values(
        SharedMesh{"Bunny", "static/stanford-bunny/stanford-bunny.obj", 69451, 35947},
        SharedMesh{"DragonAsciiGz", "static/stanford-dragon/dragon_vrip.ply.gz", 871414, 437645},
        SharedMesh{"DragonBinaryLe", "static/stanford-dragon/dragon_vrip_binary_le.ply", 871414,
                   437645},
        SharedMesh{"DragonRes4", "static/stanford-dragon/dragon_vrip_res4.ply.gz", 11102, 5205},
        // glTF vertex counts are per primitive instance, not from the README.
        SharedMesh{"BrainStem", "animated/BrainStem/BrainStem.glb", 61666, 34159},
        SharedMesh{"CesiumMilkTruck", "animated/CesiumMilkTruck/CesiumMilkTruck.gltf", 3624, 4823}),
    [](const testing::TestParamInfo<SharedMesh>& param_info) { return param_info.param.label; });

}  // namespace
}  // namespace pathkd::test
