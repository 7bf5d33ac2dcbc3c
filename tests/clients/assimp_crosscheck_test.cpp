// Triangle counts and bind-pose bounds of the shared glTF samples compared with
// assimp, an independent glTF loader.
#include <gtest/gtest.h>

#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <assimp/Importer.hpp>
#include <filesystem>

#include "pathkd/anim/gltf_loader.hpp"

TEST(AssimpCrossCheck, TriangleCountsAndBindPoseBounds) {
  const std::string root = std::string(PATHKD_SHARED_DATA) + "/animated";
  if (!std::filesystem::is_directory(root)) GTEST_SKIP() << "shared data not found: " << root;
  int compared = 0;
  for (const char* rel : {"BrainStem/BrainStem.glb", "CesiumMan/CesiumMan.glb", "Fox/Fox.glb",
                          "MorphStressTest/MorphStressTest.gltf", "RiggedFigure/RiggedFigure.gltf",
                          "SimpleSkin/SimpleSkin.gltf", "AnimatedMorphCube/AnimatedMorphCube.gltf",
                          "InterpolationTest/InterpolationTest.gltf"}) {
    const std::string path = root + "/" + rel;
    SCOPED_TRACE(path);
    Assimp::Importer importer;
    const aiScene* scene = importer.ReadFile(path, aiProcess_Triangulate);
    ASSERT_NE(scene, nullptr) << importer.GetErrorString();
    uint64_t ai_triangles = 0;
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
      const aiMesh* mesh = scene->mMeshes[m];
      for (unsigned f = 0; f < mesh->mNumFaces; ++f)
        ai_triangles += mesh->mFaces[f].mNumIndices == 3;
      for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
        const aiVector3D& p = mesh->mVertices[v];
        const double c[3] = {p.x, p.y, p.z};
        for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], c[k]), hi[k] = std::max(hi[k], c[k]);
      }
    }
    const pathkd::anim::Model model = pathkd::anim::load_gltf(path);
    uint64_t triangles = 0;
    double mlo[3] = {1e300, 1e300, 1e300}, mhi[3] = {-1e300, -1e300, -1e300};
    for (const auto& mesh : model.meshes) {
      triangles += mesh.triangle_count();
      for (size_t i = 0; i < mesh.positions.size(); ++i) {
        mlo[i % 3] = std::min(mlo[i % 3], double(mesh.positions[i]));
        mhi[i % 3] = std::max(mhi[i % 3], double(mesh.positions[i]));
      }
    }
    EXPECT_EQ(triangles, ai_triangles);
    const double size = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(mlo[k], lo[k], 1e-5 * size) << "axis " << k;
      EXPECT_NEAR(mhi[k], hi[k], 1e-5 * size) << "axis " << k;
    }
    ++compared;
  }
  EXPECT_EQ(compared, 8);
}
