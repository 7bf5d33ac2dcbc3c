// The seed corpora are what they claim: every mesh seed loads with triangles, every
// glTF seed animates, every message seed is a stream of verified messages.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "pathkd/anim/animator.hpp"
#include "pathkd/anim/gltf_loader.hpp"
#include "pathkd/mesh_io.hpp"
#include "pathkd/wire/envelope.hpp"

#ifndef PATHKD_FUZZ_CORPUS
#error "PATHKD_FUZZ_CORPUS must name tests/fuzz/corpus"
#endif

namespace {

namespace fs = std::filesystem;

std::vector<fs::path> files(const std::string& target) {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(fs::path(PATHKD_FUZZ_CORPUS) / target)) {
    out.push_back(e.path());
  }
  return out;
}

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(FuzzSeeds, MeshSeedsLoad) {
  for (const char* target : {"obj", "ply", "off", "gltf"}) {
    const auto seeds = files(target);
    EXPECT_FALSE(seeds.empty()) << target;
    for (const auto& path : seeds) {
      const pathkd::MeshData mesh = pathkd::load_mesh(path.string());
      EXPECT_GT(mesh.indices.size(), 0u) << path;
    }
  }
}

TEST(FuzzSeeds, GltfSeedsAnimate) {
  for (const auto& path : files("anim_gltf")) {
    const auto model = pathkd::anim::load_gltf(path.string());
    ASSERT_EQ(model.animations.size(), 1u) << path;
    pathkd::anim::Animator animator(model, 0);
    EXPECT_GT(animator.duration(), 0) << path;
    EXPECT_EQ(animator.instance_count(), 2u) << path;
  }
}

TEST(FuzzSeeds, MessageSeedsAreVerifiedStreams) {
  const auto seeds = files("message");
  EXPECT_GE(seeds.size(), 10u);
  for (const auto& path : seeds) {
    const std::string bytes = read(path);
    ASSERT_GT(bytes.size(), 1u);
    pathkd::wire::FrameDecoder decoder;
    std::vector<pathkd::wire::MessageBuffer> messages;
    ASSERT_TRUE(decoder.feed({reinterpret_cast<const uint8_t*>(bytes.data()) + 1, bytes.size() - 1},
                             messages))
        << path;
    ASSERT_FALSE(messages.empty()) << path;
    for (const auto& m : messages) EXPECT_NE(pathkd::wire::verify_envelope(m), nullptr) << path;
  }
}

}  // namespace
