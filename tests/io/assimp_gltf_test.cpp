// The valid and deliberately broken glTF files of Debian's assimp-testmodels
// package, where installed (skipped otherwise; the glTF tests beside this file
// cover the same cases with files they write themselves).
#include <gtest/gtest.h>

#include <filesystem>

#include "pathkd/mesh_io.hpp"
#include "test_files.hpp"

namespace pathkd::test {
namespace {

const std::filesystem::path kModels = "/usr/share/assimp/models/glTF2";

std::string model(const char* relative) {
  const std::filesystem::path path = kModels / relative;
  return std::filesystem::exists(path) ? path.string() : std::string();
}

#define REQUIRE_MODEL(var, relative)                                                         \
  const std::string var = model(relative);                                                   \
  if (var.empty()) {                                                                         \
    GTEST_SKIP() << (kModels / relative) << " is absent (Debian package assimp-testmodels)"; \
  }

struct BrokenModel {
  const char* label;
  const char* path;
  ErrorCode code;
  const char* needle;
};

class AssimpBrokenGltf : public testing::TestWithParam<BrokenModel> {};

TEST_P(AssimpBrokenGltf, RaisesATypedError) {
  REQUIRE_MODEL(path, GetParam().path);
  expect_error([&] { load_mesh(path); }, GetParam().code, {path, GetParam().needle});
}

INSTANTIATE_TEST_SUITE_P(
    Files, AssimpBrokenGltf,
    testing::Values(
        BrokenModel{"IndexOutOfRange", "IndexOutOfRange/IndexOutOfRange.gltf",
                    ErrorCode::kParseError, "out of range"},
        BrokenModel{"AllIndicesOutOfRange", "IndexOutOfRange/AllIndicesOutOfRange.gltf",
                    ErrorCode::kParseError, "out of range"},
        BrokenModel{"BoxWithInfinites", "BoxWithInfinites-glTF-Binary/BoxWithInfinites.glb",
                    ErrorCode::kParseError, "infinite"},
        BrokenModel{"IncorrectVertexArrays", "IncorrectVertexArrays/Cube.gltf",
                    ErrorCode::kParseError, "multiple of 3"},
        BrokenModel{"RecursiveNodes", "RecursiveNodes/RecursiveNodes.gltf", ErrorCode::kParseError,
                    "not a tree"},
        BrokenModel{"MissingBin", "MissingBin/BoxTextured.gltf", ErrorCode::kIoError, ".bin"},
        BrokenModel{"BadArray", "wrongTypes/badArray.gltf", ErrorCode::kParseError,
                    "no primitives"},
        BrokenModel{"NoScene", "TestNoRootNode/NoScene.gltf", ErrorCode::kParseError,
                    "default scene 0"},
        BrokenModel{"Draco", "draco/2CylinderEngine.gltf", ErrorCode::kParseError, ""}),
    [](const testing::TestParamInfo<BrokenModel>& param_info) { return param_info.param.label; });

TEST(AssimpGltf, ValidModelsLoad) {
  REQUIRE_MODEL(engine, "2CylinderEngine-glTF-Binary/2CylinderEngine.glb");
  EXPECT_EQ(load_mesh(engine).indices.size() / 3, 121496u);  // 67 instances of 115 primitives
  REQUIRE_MODEL(box, "BoxTextured-glTF-Embedded/BoxTextured.gltf");
  EXPECT_EQ(load_mesh(box).indices.size() / 3, 12u);
  REQUIRE_MODEL(points, "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_00.gltf");
  const LoadedMesh loaded = load_mesh_with_info(points);
  EXPECT_TRUE(loaded.mesh.indices.empty());
  EXPECT_EQ(loaded.info.skipped_primitives, 1u);
}

}  // namespace
}  // namespace pathkd::test
