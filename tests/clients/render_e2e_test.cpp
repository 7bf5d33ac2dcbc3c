// pathkd-render end to end: images of a mesh file and of animation frames,
// traced through a spawned pathkd-server, decoded back and inspected.
#include <gtest/gtest.h>
#include <stb_image.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <vector>

#include "gltf_writer.hpp"

namespace {

int run(const std::string& command, std::string* output = nullptr) {
  std::string out;
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return -1;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, pipe)) > 0) out.append(buf, n);
  const int status = pclose(pipe);
  if (output) *output = out;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;
  const uint8_t* at(int x, int y) const { return &rgb[3 * (size_t(y) * width + x)]; }
  bool background(int x, int y) const {
    return at(x, y)[0] == 40 && at(x, y)[1] == 40 && at(x, y)[2] == 40;
  }
};

Image load(const std::string& path) {
  Image img;
  int channels = 0;
  uint8_t* data = stbi_load(path.c_str(), &img.width, &img.height, &channels, 3);
  if (data) {
    img.rgb.assign(data, data + size_t(img.width) * img.height * 3);
    stbi_image_free(data);
  }
  return img;
}

const std::string kRender = std::string(PATHKD_RENDER_EXE) + " --spawn-server " + PATHKD_SERVER_EXE;

}  // namespace

TEST(RenderEndToEnd, MeshFileFacingTheCameraFillsTheCenter) {
  // A unit square in z = 0, seen head-on: the center pixel hits it, the corners
  // miss; its normal (0, 0, 1) shades as (0.5, 0.5, 1) * 255 at full light.
  const std::string obj = pathkd::test::temp_path("square.obj");
  std::ofstream(obj) << "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nf 1 2 3\nf 1 3 4\n";
  const std::string png = pathkd::test::temp_path("square.png");
  std::string out;
  ASSERT_EQ(
      run(kRender + " " + obj + " --out " + png + " --width 64 --height 64 --view 0 0 1", &out), 0)
      << out;
  const Image img = load(png);
  ASSERT_EQ(img.width, 64);
  EXPECT_FALSE(img.background(32, 32));
  EXPECT_NEAR(img.at(32, 32)[0], 128, 3);
  EXPECT_NEAR(img.at(32, 32)[2], 255, 3);
  EXPECT_TRUE(img.background(0, 0));
  // Depth: a plane facing the camera is nearest at its center.
  const std::string depth = pathkd::test::temp_path("square_depth.png");
  ASSERT_EQ(run(kRender + " " + obj + " --out " + depth +
                    " --width 64 --height 64 --view 0 0 1 --shade depth",
                &out),
            0)
      << out;
  const Image d = load(depth);
  EXPECT_GT(d.at(32, 32)[0], d.at(22, 22)[0]);
}

TEST(RenderEndToEnd, AnimationSequenceWritesOneImagePerFrameAndMoves) {
  // A square sliding 3 units in x over 1 s: frame images differ.
  pathkd::test::GltfWriter w;
  const int pos = w.add_floats({-1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0}, "VEC3");
  const int idx = w.add_uints({0, 1, 2, 0, 2, 3}, "SCALAR", 5123);
  const int times = w.add_floats({0, 1}, "SCALAR");
  const int moves = w.add_floats({0, 0, 0, 0, 3, 0}, "VEC3");
  auto& d = w.doc();
  d["meshes"] =
      nlohmann::json::parse(R"([{"primitives":[{"attributes":{"POSITION":)" + std::to_string(pos) +
                            R"(},"indices":)" + std::to_string(idx) + "}]}]");
  d["nodes"] = nlohmann::json::parse(R"([{"mesh":0}])");
  d["scenes"] = nlohmann::json::parse(R"([{"nodes":[0]}])");
  d["animations"] = nlohmann::json::parse(
      R"([{"samplers":[{"input":)" + std::to_string(times) + R"(,"output":)" +
      std::to_string(moves) +
      R"(}],"channels":[{"sampler":0,"target":{"node":0,"path":"translation"}}]}])");
  const std::string file = w.write(pathkd::test::temp_path("slide_render.gltf"));
  const std::string png = pathkd::test::temp_path("slide.png");
  std::string out;
  ASSERT_EQ(run(kRender + " " + file + " --out " + png +
                    " --width 48 --height 48 --frames 3 --time 0 --view 0 0 1",
                &out),
            0)
      << out;
  std::vector<Image> frames;
  for (int k = 0; k < 3; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "slide_%04d.png", k);
    frames.push_back(load(pathkd::test::temp_path(name)));
    ASSERT_EQ(frames.back().width, 48) << name;
  }
  EXPECT_NE(frames[0].rgb, frames[1].rgb);
  EXPECT_NE(frames[1].rgb, frames[2].rgb);
}
